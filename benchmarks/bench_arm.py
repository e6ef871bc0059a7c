"""Speed of the simulation core on the arm paper's comparison study (20 s, 1 kHz RK4).

Prints, measured in one run on this machine:
  * one trial as a jitted lax.scan (after compile), and the compile time;
  * 1000 trials batched with vmap (per-trial time), L perturbed per trial;
  * the same closed loop stepped from a Python loop, one jitted RK4 step per call
    (the baseline: what a step-by-step simulator pays in dispatch).

    .venv/bin/python benchmarks/bench_arm.py [--trials 1000] [--controller nsft]
        [--results DIR]

Writes benchmarks/results/arm.json (see benchrecord.py).
"""

from __future__ import annotations

import argparse
import time

import jax
import numpy as np
from benchrecord import Record, add_results_option

import fixedtime  # noqa: F401
from fixedtime.core.pytree import stack
from fixedtime.core.seeding import trial_generators
from fixedtime.scenarios.registry import get_scenario, prepare
from fixedtime.sim.loop import _continuous_step, initial_state, simulate, simulate_batch


def timed(fn, repeat: int = 3) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=1000)
    ap.add_argument("--controller", default="nsft")
    ap.add_argument("--t-final", type=float, default=20.0)
    add_results_option(ap)
    args = ap.parse_args()
    rec = Record("arm", "Arm paper, one closed loop and a batch (`benchmarks/bench_arm.py`)")
    sid = "arm-admittance/fig2"
    over = {"t_final": args.t_final, "output_dt": 0.01}
    _, _, _, exp = prepare(sid, args.controller, over)
    cfg = exp.config
    t0 = time.perf_counter()
    jax.block_until_ready(simulate(exp.loop, exp.x0, cfg))
    first = time.perf_counter() - t0
    one = timed(lambda: simulate(exp.loop, exp.x0, cfg))

    sample = get_scenario(sid).sample
    loops, x0s = [], []
    for g in trial_generators(0, args.trials):
        _, _, _, e = prepare(sid, args.controller, {**over, **sample({}, g)})
        loops.append(e.loop)
        x0s.append(e.x0)
    batch, x0s = stack(loops), np.stack(x0s)
    t0 = time.perf_counter()
    jax.block_until_ready(simulate_batch(batch, x0s, cfg))
    first_b = time.perf_counter() - t0
    many = timed(lambda: simulate_batch(batch, x0s, cfg), repeat=1)

    # a step returns (state, the law's signals at t): the baseline carries the state
    step = jax.jit(lambda s, t: _continuous_step(exp.loop, cfg, t, t + cfg.dt, s)[0])
    state = initial_state(exp.loop, exp.x0)
    n = round(cfg.t_final / cfg.dt)
    jax.block_until_ready(step(state, 0.0))
    t0 = time.perf_counter()
    for k in range(n):
        state = step(state, k * cfg.dt)
    jax.block_until_ready(state)
    loop_time = time.perf_counter() - t0

    print(
        f"arm-admittance/fig2, controller {args.controller}, {args.t_final:g} s at dt = "
        f"{cfg.dt:g} s (RK4), {jax.device_count()} CPU device(s)"
    )
    print(f"{'one trial, lax.scan (after compile)':<48}{one * 1e3:10.1f} ms")
    print(f"{'  first call incl. compile':<48}{first:10.2f} s")
    print(
        f"{f'{args.trials} trials, vmap (per trial)':<48}{many / args.trials * 1e3:10.2f} ms"
        f"   (total {many:.2f} s, first call {first_b:.2f} s)"
    )
    print(
        f"{'baseline: Python loop of jitted RK4 steps':<48}{loop_time * 1e3:10.1f} ms"
        f"   ({loop_time / one:.0f}x the scan)"
    )
    t = f"arm-admittance/fig2, {args.controller}, {args.t_final:g} s at {cfg.dt:g} s (RK4)"
    rec.figure("one_trial", "one trial, `lax.scan`, after compile", one * 1e3, "ms", table=t)
    rec.figure("first_call", "one trial, first call (compile included)", first, "s", table=t)
    rec.figure(
        "batch_per_trial",
        f"{args.trials} trials (L perturbed), `vmap`, per trial",
        many / args.trials * 1e3,
        "ms",
        table=t,
        vs="one_trial",
    )
    rec.figure("batch_first_call", f"{args.trials} trials, first call", first_b, "s", table=t)
    rec.figure(
        "python_loop",
        "Python loop calling a jitted RK4 step",
        loop_time * 1e3,
        "ms",
        table=t,
        vs="one_trial",
    )
    rec.write(
        args.results,
        {"controller": args.controller, "trials": args.trials, "t_final": args.t_final,
         "devices": jax.device_count()},
    )  # fmt: skip


if __name__ == "__main__":
    main()
