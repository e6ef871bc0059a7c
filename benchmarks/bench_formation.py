"""Speed of the formation paper's closed loop: four followers and the leader on SE(3),
150 s at a 10 ms control step (plant RK4 at 10 ms), the adaptive fuzzy NFTSM law with its
delay ring buffer.

Prints, measured in one run on this machine:
  * one 150 s trial as a jitted lax.scan: compile + first run, then the best of 3;
  * where a step's time goes (the plant measurement, the plant's RK4 stages, the law),
    each piece jitted alone inside a scan of 15000 steps;
  * a batch of ``--trials`` Monte Carlo trials (formation/montecarlo's sampler) vmapped,
    time per trial, extrapolated to 256 trials on this machine's devices.

    .venv/bin/python benchmarks/bench_formation.py [--trials 16] [--t-final 150]
        [--results DIR]

Writes benchmarks/results/formation.json (see benchrecord.py).
"""

from __future__ import annotations

import argparse
import time
import warnings

import jax
import jax.numpy as jnp
import numpy as np
from benchrecord import Record, add_results_option

import fixedtime  # noqa: F401
from fixedtime.core.pytree import stack
from fixedtime.scenarios.registry import get_scenario, prepare
from fixedtime.sim.loop import simulate, simulate_batch

warnings.filterwarnings("ignore", message="VirtualLeader.chi0")


def timed(fn, repeat: int = 3) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        best = min(best, time.perf_counter() - t0)
    return best


def per_step(f, n: int = 15000) -> float:
    """Microseconds per call of f(k) inside a jitted scan of n steps."""
    g = jax.jit(lambda: jax.lax.scan(lambda c, k: (c + f(k), None), 0.0, jnp.arange(n))[0])
    jax.block_until_ready(g())
    return timed(g) / n * 1e6


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=16)
    ap.add_argument("--t-final", type=float, default=150.0)
    add_results_option(ap)
    args = ap.parse_args()
    rec = Record(
        "formation", "Formation paper, 150 s at a 10 ms step (`benchmarks/bench_formation.py`)"
    )
    over = {"t_final": args.t_final, "output_dt": 0.5}
    _, _, values, exp = prepare("formation/figs3-6", None, over)
    cfg = exp.config
    t0 = time.perf_counter()
    jax.block_until_ready(simulate(exp.loop, exp.x0, cfg))
    first = time.perf_counter() - t0
    one = timed(lambda: simulate(exp.loop, exp.x0, cfg))
    steps = round(args.t_final / cfg.step)
    print(f"one trial, {args.t_final:g} s, {steps} control steps: compile + run {first:.1f} s")
    print(f"  run after compile {one:.3f} s ({one / steps * 1e6:.0f} us/step, "
          f"real-time factor {args.t_final / one:.0f})")  # fmt: skip

    p, c = exp.loop.plant, exp.loop.controller
    x0 = jnp.asarray(exp.x0)
    y = p.measure(0.0, x0, None)
    z = c.init(0.0, y, None)
    u0, w0 = jnp.zeros(6 * p.n), jnp.zeros((p.n, 6))
    eps = 1e-9
    meas = per_step(lambda k: jnp.sum(p.measure(0.0, x0 + eps * k, None).eta))
    dyn = per_step(lambda k: jnp.sum(p.dynamics(0.0, x0 + eps * k, u0, w0)))

    def law(k):
        yk = y._replace(eta=y.eta + eps * k, V_rel=y.V_rel + eps * k)
        u, _, nxt = c.output_and_update(k * 0.01, z, yk, None)
        z1 = nxt(u)
        return jnp.sum(u) + jnp.sum(z1.W) + jnp.sum(z1.history.buffer[0])

    ctl = per_step(law)
    print(f"  per step: plant measure {meas:.1f} us, plant dynamics {dyn:.1f} us (x4 RK4 "
          f"stages), law + update {ctl:.1f} us")  # fmt: skip

    sc = get_scenario("formation/montecarlo")
    rng = np.random.default_rng(0)
    exps = [
        prepare("formation/montecarlo", None, {**over, **sc.sample(values, rng)})[3]
        for _ in range(args.trials)
    ]
    loops = stack([e.loop for e in exps])
    x0s = np.stack([e.x0 for e in exps])
    t0 = time.perf_counter()
    jax.block_until_ready(simulate_batch(loops, x0s, exps[0].config))
    first_b = time.perf_counter() - t0
    batch = timed(lambda: simulate_batch(loops, x0s, exps[0].config), repeat=2)
    dev = len(jax.local_devices())
    print(f"{args.trials} Monte Carlo trials vmapped on {dev} device(s): compile + run "
          f"{first_b:.1f} s, run {batch:.2f} s ({batch / args.trials:.3f} s a trial); "
          f"256 trials ~ {256 * batch / args.trials:.0f} s")  # fmt: skip
    t = f"formation/figs3-6 and formation/montecarlo, {args.t_final:g} s, {steps} control steps"
    rec.figure("one_trial_s", "one trial, after compile (best of 3)", one, "s", table=t)
    rec.figure("per_step_us", "  per control step", one / steps * 1e6, "us", table=t)
    rec.figure("real_time_factor", "  real-time factor", args.t_final / one, "", table=t)
    rec.figure("first_call_s", "one trial, first call (compile included)", first, "s", table=t)
    rec.figure("measure_us", "per step: the plant measurement, alone in a scan", meas, "us",
               table=t, vs="per_step_us")  # fmt: skip
    rec.figure("dynamics_us", "per step: the plant dynamics (one RK4 stage), alone", dyn,
               "us", table=t, vs="per_step_us")  # fmt: skip
    rec.figure("law_us", "per step: the law and its update, alone", ctl, "us", table=t,
               vs="per_step_us")  # fmt: skip
    rec.figure("batch_per_trial_s", f"{args.trials} Monte Carlo trials, `vmap` on {dev} "
               "device(s), per trial", batch / args.trials, "s", table=t,
               vs="one_trial_s")  # fmt: skip
    rec.figure("batch_first_call_s", f"{args.trials} trials, first call (compile included)",
               first_b, "s", table=t)  # fmt: skip
    rec.figure("trials_256_s", "256 trials, extrapolated from the batch", 256 * batch /
               args.trials, "s", table=t, note="target < 60 s")  # fmt: skip
    rec.write(args.results, {"trials": args.trials, "t_final": args.t_final, "devices": dev})


if __name__ == "__main__":
    main()
