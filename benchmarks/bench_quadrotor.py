"""Benchmark: Monte Carlo of quadrotor/table3 (FTDOB-NFTBS, 20 s, 200 Hz sampled-data).

N trials (mass and J of the plant x U(0.9, 1.1), random disturbance phases, one seed)
batched with jax.vmap in one compiled call (split over one XLA host device per core),
beside a one-trajectory-at-a-time loop over the same trials (a subset timed and
extrapolated when it is long: said so in the output).

    python benchmarks/bench_quadrotor.py [--trials 1000] [--loop-trials 20] [--results DIR]
    FIXEDTIME_JAX_CACHE= python benchmarks/bench_quadrotor.py   # cold: no compile cache

Writes benchmarks/results/quadrotor.json (see benchrecord.py). Target: 1000 trials
under 30 s on two cores, compile included.
"""

from __future__ import annotations

import argparse
import os
import time

import jax
import numpy as np
from benchrecord import Record, add_results_option

from fixedtime.batch import trial_sample
from fixedtime.core.pytree import stack
from fixedtime.scenarios.registry import get_scenario, prepare, resolve
from fixedtime.sim.loop import simulate, simulate_batch

SID, CTRL, SEED = "quadrotor/table3", "ftdob-nftbs", 2025
OVERRIDES = {"output_dt": 0.1}  # log at 10 Hz: the timing is the simulation, not the I/O


def experiments(n: int) -> tuple[list, float]:
    sc = get_scenario(SID)
    nominal = resolve(sc, CTRL, OVERRIDES)
    t0 = time.perf_counter()
    exps = [
        prepare(SID, CTRL, {**OVERRIDES, **trial_sample(sc, nominal, SEED, k)})[3] for k in range(n)
    ]
    return exps, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=1000)
    ap.add_argument("--loop-trials", type=int, default=20)
    add_results_option(ap)
    a = ap.parse_args()
    rec = Record("quadrotor", f"Quadrotor, {a.trials} Monte Carlo trials of {SID} "
                 "(`benchmarks/bench_quadrotor.py`)")  # fmt: skip
    print(f"devices {jax.devices()}, cpus {os.cpu_count()}, trials {a.trials}")
    exps, t_prep = experiments(a.trials)
    cfg = exps[0].config
    print(f"prepare {a.trials} trials (Python, validation): {t_prep:.2f} s")

    t0 = time.perf_counter()
    loops = stack([e.loop for e in exps])
    x0s = np.stack([e.x0 for e in exps])
    out = simulate_batch(loops, x0s, cfg)
    jax.block_until_ready(out.signals["e"])
    t_batch = time.perf_counter() - t0
    ok = int(np.sum(np.asarray(out.status) == 0))
    print(f"vmap batch, compile included: {t_batch:.2f} s ({ok}/{a.trials} completed)")
    t0 = time.perf_counter()
    jax.block_until_ready(simulate_batch(loops, x0s, cfg).signals["e"])
    t_compiled = time.perf_counter() - t0
    print(f"vmap batch, compiled: {t_compiled:.2f} s")

    m = min(a.loop_trials, a.trials)
    t0 = time.perf_counter()
    jax.block_until_ready(simulate(exps[0].loop, exps[0].x0, cfg).signals["e"])
    t_first = time.perf_counter() - t0
    t0 = time.perf_counter()
    for e in exps[1:m]:
        jax.block_until_ready(simulate(e.loop, e.x0, cfg).signals["e"])
    per = (time.perf_counter() - t0) / max(m - 1, 1)
    total = t_first + per * (a.trials - 1)
    note = "measured" if m == a.trials else f"extrapolated from {m} trials"
    print(f"one at a time: first (compile) {t_first:.2f} s, then {per * 1e3:.1f} ms/trial")
    print(f"one at a time, {a.trials} trials: {total:.1f} s ({note})")
    print(f"speed-up of the vmap batch: {total / t_batch:.1f}x (compile included both)")
    t = f"{CTRL}, 20 s at 200 Hz, {jax.device_count()} XLA device(s)"
    rec.figure("prepare_s", f"prepare {a.trials} trials (Python, validation)", t_prep, "s",
               table=t)  # fmt: skip
    rec.figure("batch_s", f"{a.trials} trials, `vmap` batch, compile included", t_batch, "s",
               table=t, note="target < 30 s")  # fmt: skip
    rec.figure("batch_compiled_s", f"{a.trials} trials, `vmap` batch, compiled", t_compiled,
               "s", table=t)  # fmt: skip
    rec.figure("one_first_s", "one trajectory, first call (compile included)", t_first, "s",
               table=t)  # fmt: skip
    rec.figure("one_per_trial_ms", "one trajectory at a time, after compile", per * 1e3, "ms",
               table=t)  # fmt: skip
    rec.figure("one_at_a_time_s", f"one at a time, {a.trials} trials ({note})", total, "s",
               table=t, vs="batch_s")  # fmt: skip
    rec.write(a.results, {"controller": CTRL, "seed": SEED, "overrides": OVERRIDES,
                          "trials": a.trials, "completed": ok, "loop_trials": m})  # fmt: skip


if __name__ == "__main__":
    main()
