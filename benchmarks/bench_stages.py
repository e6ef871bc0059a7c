"""RK4's four stages unrolled against one loop over them (``SimConfig.stages``): compile
and run time of the same closed loop, one trial and a 64-lane batch.

    python benchmarks/bench_stages.py [--cases SCENARIO:CONTROLLER:T_FINAL,...] [--lanes 64]
        [--results DIR]

For each case, each form (``unrolled``, ``loop``) compiles the scenario's program in a
fresh process (no persistent compile cache, the workers' XLA environment: one device, no
intra-op threads), so one form's compile does not warm the other's; each process prints
its compile time, the best of three runs after the first, and the jaxpr size of the
stepped field that ``stages="auto"`` decides on (``sim.loop.STAGE_LOOP_EQUATIONS``).
The batch is the scenario's trial repeated over ``--lanes`` lanes with x0 scaled by
1 +- 1 %. Prints a table, then one JSON line per case with the ratios loop / unrolled,
the largest difference of the logged signals between the two forms, the load and the
machine; writes benchmarks/results/stages.json (see benchrecord.py).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time

from benchrecord import Record, add_results_option

CASES = (
    "space-manipulator/tables4-6:dobftsmc:0.3",
    "space-manipulator/tables4-6:anftsmc:0.3",
    "arm-admittance/fig2:nsft:2",
    "arm-admittance/fig3-5:nsft-rbf:2",
    "uvms/table3:ftdo-ismc:2",
    "formation/figs3-6:nftsm:5",
    "quadrotor/table3:ftdob-nftbs:5",
)

CHILD = r"""
import dataclasses, json, sys, time
import jax, jax.numpy as jnp, numpy as np
import fixedtime
from fixedtime.scenarios.registry import load_builtin, prepare
from fixedtime.sim import loop as L

sid, ctrl, t_final, stages, lanes, out = sys.argv[1:7]
load_builtin()
_, _, _, exp = prepare(sid, ctrl, {"t_final": float(t_final)})
cfg = dataclasses.replace(exp.config, stages=stages)
one = exp.loop if not exp.batched else jax.tree_util.tree_map(lambda a: a[0], exp.loop)
x0 = np.asarray(exp.x0 if not exp.batched else exp.x0[0])
st = L.initial_state(one, x0, cfg.t0)

def field(t, X):
    x, z, r = X
    w, y, ua, sig, zdot = L._evaluate(one, t, x, z, r)
    return (one.plant.dynamics(t, x, ua, w), zdot(), one.reference.derivative(t, r, y)), sig

def plant(t, x):
    return one.plant.dynamics(t, x, jnp.zeros(one.plant.input_dim), one.disturbance(t))

stepped = (field, st) if cfg.mode == "continuous" else (plant, jnp.asarray(x0))
eqns = L._equations(jax.make_jaxpr(stepped[0])(0.0, stepped[1]).jaxpr)
n = int(lanes)
loops = jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (n,) + jnp.shape(a)), one)
x0s = x0[None] * (1 + 0.01 * np.linspace(-1, 1, n))[:, None]
rec = {"equations": eqns, "mode": cfg.mode}
signals = {}
for name, fn, args in (
    ("one", L._simulate_jit, (one, x0)),
    ("batch", L._simulate_batch_jit, (loops, x0s)),
):
    t0 = time.perf_counter()
    run = fn.lower(*args, cfg).compile()
    rec[f"{name}_compile_s"] = time.perf_counter() - t0
    res = jax.block_until_ready(run(*args))
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        res = jax.block_until_ready(run(*args))
        best = min(best, time.perf_counter() - t0)
    rec[f"{name}_run_s"] = best
    signals |= {f"{name}/{k}": np.asarray(v) for k, v in res.signals.items()}
np.savez(out, **signals)
print(json.dumps(rec))
"""


def child(case: str, stages: str, lanes: int, out: str) -> dict:
    sid, ctrl, t_final = case.split(":")
    env = {
        **os.environ,
        "FIXEDTIME_JAX_CACHE": "",
        "XLA_FLAGS": "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1",
    }
    cmd = [sys.executable, "-c", CHILD, sid, ctrl, t_final, stages, str(lanes), out]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"{case} ({stages}) failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def largest_difference(a: str, b: str) -> float:
    import numpy as np

    x, y = np.load(a), np.load(b)
    diffs = [np.nanmax(np.abs(x[k] - y[k]), initial=0.0) for k in x.files]
    return float(max(diffs))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--lanes", type=int, default=64)
    ap.add_argument("--tmp", default="/tmp")
    add_results_option(ap)
    args = ap.parse_args()
    rec = Record("stages", "RK4's stages unrolled or looped (`benchmarks/bench_stages.py`)")
    details = []
    cols = ("one_compile_s", "one_run_s", "batch_compile_s", "batch_run_s")
    print(f"{'case':<42} {'form':<9} {'eqns':>5} " + " ".join(f"{c:>15}" for c in cols))
    for case in args.cases.split(","):
        load = os.getloadavg()[0]
        files = {s: os.path.join(args.tmp, f"bench_stages_{s}.npz") for s in ("unrolled", "loop")}
        recs = {s: child(case, s, args.lanes, f) for s, f in files.items()}
        for s, r in recs.items():
            vals = " ".join(f"{r[c]:15.3f}" for c in cols)
            print(f"{case:<42} {s:<9} {r['equations']:>5} {vals}", flush=True)
        record = {
            "benchmark": "stages",
            "case": case,
            "lanes": args.lanes,
            "equations": recs["loop"]["equations"],
            "mode": recs["loop"]["mode"],
            "forms": recs,
            "ratio_loop_vs_unrolled": {
                c: round(recs["loop"][c] / recs["unrolled"][c], 3) for c in cols
            },
            "max_signal_difference": largest_difference(files["unrolled"], files["loop"]),
            "load_before": load,
            "cpus": os.cpu_count(),
            "machine": platform.processor() or platform.machine(),
            "date": time.strftime("%Y-%m-%d"),
        }
        print(json.dumps(record), flush=True)
        details.append(record)
        add_case(rec, case, recs, record["max_signal_difference"])
    rec.write(args.results, {"lanes": args.lanes, "cases": details})


def add_case(rec: Record, case: str, recs: dict, max_difference: float) -> None:
    """One case's table: each measurement unrolled, then looped beside it (the ratio)."""
    sid, ctrl, t_final = case.split(":")
    t = f"{sid} {ctrl}, {t_final} s ({recs['loop']['equations']} equations in the field)"
    names = {
        "one_compile_s": "compile, one trial",
        "one_run_s": "run, one trial",
        "batch_compile_s": "compile, the batch",
        "batch_run_s": "run, the batch",
    }
    for col, label in names.items():
        rec.figure(f"{case}/unrolled/{col}", f"{label}, unrolled", recs["unrolled"][col], "s",
                   table=t)  # fmt: skip
        rec.figure(f"{case}/loop/{col}", f"{label}, loop", recs["loop"][col], "s", table=t,
                   vs=f"{case}/unrolled/{col}")  # fmt: skip
    rec.figure(f"{case}/max_difference", "largest difference of a logged signal",
               max_difference, "", table=t)  # fmt: skip


if __name__ == "__main__":
    main()
