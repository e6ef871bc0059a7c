"""Benchmark: the UVMS paper's loop (uvms-ftdo-ismc), one trial and a Monte Carlo batch.

FTDO-ISMC on uvms/table3 (20 s at 1 kHz RK4, continuous-time), and N trials of
uvms/montecarlo (every Table 1 coefficient and mass of the true plant x U(0.8, 1.2),
random disturbance phases, one seed) batched with vmap over one XLA device per core.
Also the plant alone (tau = 0) to show where the time goes. Prints a table and, last, one
JSON line (times, load, cores); writes benchmarks/results/uvms.json (see benchrecord.py).

    python benchmarks/bench_uvms.py [--trials 1000] [--repeat 5] [--results DIR]
    FIXEDTIME_JAX_CACHE= python benchmarks/bench_uvms.py   # cold: no compile cache

Targets: one trial under 0.3 s after compile; 1000 trials under 60 s on two cores,
compile included. The table and how to read it: docs/benchmarks.md (UVMS).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from datetime import UTC, datetime

import jax
import jax.numpy as jnp
import numpy as np
from benchrecord import Record, add_results_option

from fixedtime.batch import trial_sample
from fixedtime.core.pytree import pytree_dataclass, replace, stack
from fixedtime.scenarios.registry import get_scenario, prepare, resolve
from fixedtime.sim.loop import simulate, simulate_batch

CTRL, SEED = "ftdo-ismc", 10
OVERRIDES = {"output_dt": 0.1}  # log at 10 Hz: the timing is the simulation, not the I/O


@pytree_dataclass
class ZeroTorque:
    """tau = 0, no state: the loop with the plant (and reference, disturbance) alone."""

    def init(self, t0, y0, ref0):
        return ()

    def output(self, t, z, y, ref):
        return jnp.zeros(6), {}

    def derivative(self, t, z, y, ref, u_applied):
        return ()


def _timed(f, repeat: int) -> tuple[float, float]:
    """(first call, best of ``repeat`` later calls) in seconds, blocking on the result."""
    t0 = time.perf_counter()
    jax.block_until_ready(f())
    first = time.perf_counter() - t0
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        jax.block_until_ready(f())
        best = min(best, time.perf_counter() - t0)
    return first, best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=5)
    add_results_option(ap)
    a = ap.parse_args()
    rec = Record("uvms", "UVMS paper, 20 s at 1 kHz (`benchmarks/bench_uvms.py`)")
    load0 = os.getloadavg()[0]
    print(f"devices {jax.devices()}, cpus {os.cpu_count()}, load {load0:.2f}")

    exp = prepare("uvms/table3", CTRL, OVERRIDES)[3]
    cfg = exp.config
    one = lambda lp: lambda: simulate(lp, exp.x0, cfg).signals  # noqa: E731
    c_full, t_full = _timed(one(exp.loop), a.repeat)
    c_plant, t_plant = _timed(one(replace(exp.loop, controller=ZeroTorque())), a.repeat)

    sid = "uvms/montecarlo"
    sc = get_scenario(sid)
    nominal = resolve(sc, CTRL, OVERRIDES)
    t0 = time.perf_counter()
    exps = [
        prepare(sid, CTRL, {**OVERRIDES, **trial_sample(sc, nominal, SEED, k)})[3]
        for k in range(a.trials)
    ]
    t_prep = time.perf_counter() - t0
    t0 = time.perf_counter()
    out = simulate_batch(stack([e.loop for e in exps]), np.stack([e.x0 for e in exps]), cfg)
    jax.block_until_ready(out.signals)
    t_batch = time.perf_counter() - t0
    ok = int(np.sum(np.asarray(out.status) == 0))
    load1 = os.getloadavg()[0]

    rows = [
        ("one trial, FTDO-ISMC, after compile", t_full, "target < 0.3 s"),
        ("one trial, first call (compile included)", c_full, ""),
        ("one trial, plant alone (tau = 0), after compile", t_plant, ""),
        (f"prepare {a.trials} Monte Carlo trials (Python, validation)", t_prep, ""),
        (f"{a.trials} trials, vmap batch, compile included", t_batch, "target < 60 s"),
        (f"  per trial ({ok}/{a.trials} completed)", t_batch / a.trials, ""),
        (f"prepare + batch ({a.trials} trials)", t_prep + t_batch, ""),
    ]
    for name, sec, note in rows:
        print(f"{name:<58} {sec:>9.3f} s  {note}")
    t = "FTDO-ISMC on uvms/table3 and uvms/montecarlo"
    rec.figure("one_trial_s", "one trial, after compile", t_full, "s", table=t,
               note="target < 0.3 s")  # fmt: skip
    rec.figure("one_trial_first_call_s", "one trial, first call (compile included)", c_full,
               "s", table=t)  # fmt: skip
    rec.figure("plant_alone_s", "the plant alone (tau = 0), after compile", t_plant, "s",
               table=t, vs="one_trial_s")  # fmt: skip
    rec.figure("prepare_s", f"prepare {a.trials} trials (Python, validation)", t_prep, "s",
               table=t)  # fmt: skip
    rec.figure("batch_s", f"{a.trials} trials, `vmap` batch, compile included", t_batch, "s",
               table=t)  # fmt: skip
    rec.figure("batch_per_trial_ms", f"  per trial ({ok}/{a.trials} completed)",
               t_batch / a.trials * 1e3, "ms", table=t)  # fmt: skip
    rec.figure("prepare_and_batch_s", f"prepare + batch, {a.trials} trials", t_prep + t_batch,
               "s", table=t, note="target < 60 s")  # fmt: skip
    rec.write(a.results, {"controller": CTRL, "seed": SEED, "overrides": OVERRIDES,
                          "trials": a.trials, "completed": ok})  # fmt: skip
    print(
        json.dumps(
            {
                "benchmark": "uvms",
                "date": datetime.now(UTC).isoformat(timespec="seconds"),
                "machine": platform.machine(),
                "cores": os.cpu_count(),
                "load": [round(load0, 2), round(load1, 2)],
                "one_trial_s": t_full,
                "one_trial_first_call_s": c_full,
                "plant_alone_s": t_plant,
                "trials": a.trials,
                "prepare_s": t_prep,
                "batch_s": t_batch,
                "completed": ok,
            }
        )
    )


if __name__ == "__main__":
    main()
