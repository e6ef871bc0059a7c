"""Monte Carlo throughput: one trial at a time vs vmap batches vs 1 and 2 Dask workers.

    python benchmarks/bench_montecarlo.py [--scenario ID] [--trials 1000] [--single 50]
        [--chunk 64] [--batch 64] [--set KEY=VALUE ...] [--out DIR] [--results DIR]

Measured in the same run, on the same trials (seed 0): (a) ``simulate`` one trial after
another, (b) the same trials through ``simulate_lanes`` (vmap, ``batch`` lanes) in this
process (one XLA device per core), (b1) the same on one core as a worker has it (a child
process pinned to one core, one XLA device, the workers' XLA flags), (c) the full
``run_montecarlo`` (prepare, simulate, derive, metrics, Zarr store, manifest) on a
LocalCluster of 1 and of 2 workers, each in a fresh driver process, with the peak resident
memory of driver + nannies + workers (psutil, summed over the process tree, sampled every
50 ms). Compilation is paid before timing (a), (b) and (b1); (c) is driven as the CLI
drives it (the driver compiles the program ahead for the workers, see
``fixedtime.batch.ahead``) and includes the worker start-up. Targets:
(c, 1 worker) / (b1) <= 1.3 and (c, 1 worker) / (c, 2 workers) >= 1.8. The last line is
JSON; the figures go to benchmarks/results/montecarlo.json (see benchrecord.py).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import jax
from benchrecord import Record, add_results_option

from fixedtime.batch import BATCH, prepare_trial, run_montecarlo
from fixedtime.batch.ahead import adopt_worker_env, worker_env
from fixedtime.batch.simulate import simulate_lanes
from fixedtime.settings import DEFAULT_CHUNK, parse_assignments
from fixedtime.sim.loop import simulate


def peak_rss_of(proc: subprocess.Popen, interval: float = 0.05) -> int:
    """Peak summed RSS of ``proc`` and all its descendants until it exits (psutil)."""
    import psutil

    root, peak = psutil.Process(proc.pid), 0
    while proc.poll() is None:
        total = 0
        with contextlib.suppress(psutil.Error):
            for p in [root, *root.children(recursive=True)]:
                with contextlib.suppress(psutil.Error):
                    total += p.memory_info().rss
        peak = max(peak, total)
        time.sleep(interval)
    return peak


def timed(fn: Callable[[], Any]) -> tuple[float, Any]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def prepare_all(args: argparse.Namespace, overrides: dict, n: int) -> list:
    return [prepare_trial(args.scenario, args.controller, overrides, 0, i)[2] for i in range(n)]


def one_at_a_time(exps: list) -> None:
    for e in exps:
        jax.block_until_ready(simulate(e.loop, e.x0, e.config).signals)


def batched(exps: list, batch: int) -> None:
    simulate_lanes([e.loop for e in exps], [e.x0 for e in exps], exps[0].config, batch)


def dask_child(args: argparse.Namespace, overrides: dict) -> None:
    """The measured Monte Carlo run, in a clean process that drives it as the CLI does
    (the workers' XLA environment, so it compiles the program ahead for them); prints
    its wall time as JSON."""
    adopt_worker_env()
    out = args.out_root / f"workers-{args.dask_workers}"
    shutil.rmtree(out, ignore_errors=True)
    wall, res = timed(
        lambda: run_montecarlo(
            args.scenario,
            args.trials,
            controller=args.controller,
            chunk=args.chunk,
            batch=args.batch,
            workers=args.dask_workers,
            overrides=overrides,
            out_dir=out,
            progress=False,
        )
    )
    print(json.dumps({"wall": wall, "counts": res.counts}))


def one_core_child(args: argparse.Namespace, overrides: dict) -> None:
    """(b1): prepare and simulate_lanes on this process's one core; prints JSON."""
    exps = prepare_all(args, overrides, args.trials)
    batched(exps[: args.batch], args.batch)  # compile (or load)
    wall, _ = timed(partial(batched, exps, args.batch))
    print(json.dumps({"wall": wall}))


def one_core_run() -> float:
    """Wall of simulate_lanes in a child pinned to one core, as a LocalCluster worker."""
    cmd = [sys.executable, __file__, *sys.argv[1:], "--one-core"]
    env = {**os.environ, **worker_env()}
    core = min(os.sched_getaffinity(0))
    proc = subprocess.run(
        cmd, env=env, stdout=subprocess.PIPE, text=True, check=True,
        preexec_fn=lambda: os.sched_setaffinity(0, {core}),
    )  # fmt: skip
    return json.loads(proc.stdout.strip().splitlines()[-1])["wall"]


def dask_run(workers: int, root: Path) -> tuple[float, int, dict]:
    """(wall of run_montecarlo, peak RSS of driver + nannies + workers, counts)."""
    cmd = [sys.executable, __file__, *sys.argv[1:], "--dask-workers", str(workers)]
    cmd += ["--out-root", str(root)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    peak = peak_rss_of(proc)
    line = proc.stdout.read().strip().splitlines()[-1]
    result = json.loads(line)
    return result["wall"], peak, result["counts"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="arm-admittance/fig2")
    ap.add_argument("--controller", default=None)
    ap.add_argument("--trials", type=int, default=1000)
    ap.add_argument("--single", type=int, default=50, help="trials timed one at a time")
    ap.add_argument("--chunk", type=int, default=DEFAULT_CHUNK)
    ap.add_argument("--batch", type=int, default=BATCH)
    ap.add_argument("--set", dest="set_", action="append", default=[], help="KEY=VALUE")
    ap.add_argument("--out", type=Path, default=None, help="keep the stores here")
    ap.add_argument("--dask-workers", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--one-core", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--out-root", type=Path, default=None, help=argparse.SUPPRESS)
    add_results_option(ap)
    args = ap.parse_args()
    from fixedtime.scenarios.registry import get_scenario

    args.controller = args.controller or get_scenario(args.scenario).default_controller
    overrides = {"t_final": 5.0, **parse_assignments(args.set_)}
    if args.dask_workers is not None:
        return dask_child(args, overrides)
    if args.one_core:
        return one_core_child(args, overrides)
    root = args.out or Path(tempfile.mkdtemp(prefix="bench-mc-"))
    rec = Record("montecarlo", "Monte Carlo on Dask (`benchmarks/bench_montecarlo.py`)")
    load0 = os.getloadavg()[0]
    rows: list[tuple[str, float, float, str]] = []

    prep_s, exps = timed(lambda: prepare_all(args, overrides, args.trials))
    rows.append(("prepare trials (driver)", prep_s, 1e3 * prep_s / args.trials, ""))
    single = exps[: args.single]
    one_at_a_time(single[:1])  # compile
    t_single, _ = timed(partial(one_at_a_time, single))
    per_single = t_single / len(single)
    rows.append((f"one at a time ({len(single)} trials)", t_single, 1e3 * per_single, ""))
    batched(exps[: args.batch], args.batch)  # compile (and fill the persistent cache)
    t_batch, _ = timed(partial(batched, exps, args.batch))
    rows.append((f"vmap, {args.batch} lanes", t_batch, 1e3 * t_batch / args.trials, ""))

    del exps, single
    t_core = one_core_run()
    rows.append((f"vmap, {args.batch} lanes, one core", t_core, 1e3 * t_core / args.trials, ""))
    walls = {}
    for w in (1, 2):
        wall, peak, counts = dask_run(w, root)
        walls[w] = wall
        rows.append(
            (
                f"run_montecarlo, {w} worker(s)",
                wall,
                1e3 * wall / args.trials,
                f"{peak / 2**20:.0f}",
            )
        )
    if args.out is None:
        shutil.rmtree(root, ignore_errors=True)

    print(f"\n{args.scenario} ({args.controller}), {args.trials} trials, overrides {overrides}")
    print(f"{os.cpu_count()} CPUs; load average {load0:.1f} before, {os.getloadavg()[0]:.1f} after")
    print(f"{'measurement':<34} {'wall [s]':>9} {'per trial [ms]':>15} {'peak RSS [MB]':>14}")
    for name, wall, per, peak in rows:
        print(f"{name:<34} {wall:>9.2f} {per:>15.2f} {peak:>14}")
    print(f"batched speed-up over one at a time: {per_single / (t_batch / args.trials):.2f}x")
    ratio, overhead = walls[1] / walls[2], walls[1] / t_core
    print(f"run_montecarlo on 1 worker / vmap on one core: {overhead:.2f} (target <= 1.3)")
    print(f"2 workers over 1: {ratio:.2f}x (target >= 1.8x)")
    print(f"counts (2 workers): {counts}")
    record = {
        "benchmark": "montecarlo",
        "scenario": args.scenario,
        "controller": args.controller,
        "trials": args.trials,
        "overrides": overrides,
        "batch": args.batch,
        "chunk": args.chunk,
        "per_trial_ms": {name: round(per, 3) for name, _, per, _ in rows},
        "ratio_montecarlo_1_worker_vs_vmap_one_core": round(overhead, 3),
        "ratio_2_workers_vs_1": round(ratio, 3),
        "load_before": round(load0, 2),
        "load_after": round(os.getloadavg()[0], 2),
        "cpus": os.cpu_count(),
        "date": time.strftime("%Y-%m-%d"),
    }
    add_figures(rec, args, overrides, rows, walls, t_core)
    rec.write(args.results, record)
    print(json.dumps(record))


def add_figures(rec: Record, args: argparse.Namespace, overrides: dict, rows: list,
                walls: dict, t_core: float) -> None:  # fmt: skip
    """The walls per trial, the peak memory of the Dask runs and the two target ratios."""
    t = f"{args.scenario} ({args.controller}), {args.trials} trials, overrides {overrides}"
    for name, wall, per, _ in rows:
        rec.figure(name, name, wall, "s", table=t, note=f"{per:.4g} ms a trial")
    for w in (1, 2):
        peak = next(float(r[3]) for r in rows if r[0] == f"run_montecarlo, {w} worker(s)")
        rec.figure(f"peak_rss_{w}", f"peak RSS, driver + workers, {w} worker(s)", peak / 1024,
                   "GiB", table=t)  # fmt: skip
    rec.figure("ratio_1_worker_vs_one_core", "run_montecarlo on 1 worker / vmap on one core",
               walls[1] / t_core, "", table=t, note="target <= 1.3")  # fmt: skip
    rec.figure("ratio_2_workers_vs_1", "2 workers over 1 (speed-up)", walls[1] / walls[2], "x",
               table=t, note="target >= 1.8")  # fmt: skip


if __name__ == "__main__":
    main()
