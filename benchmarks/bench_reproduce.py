"""`fixedtime reproduce` as a user types it: one process against parallel papers, cold and
warm compile cache.

    python benchmarks/bench_reproduce.py [--papers all|KEY[,KEY...]] [--claims-trials N]
        [--jobs 2] [--keep DIR] [--serial-wall-s S] [--results DIR]

Runs, in this order, each as a child process `fixedtime reproduce PAPERS --out DIR
--no-progress --claims-trials N` timed from outside (wall, and the user + system CPU of
the command and its children from ``resource.getrusage``):

1. ``serial_cold``: ``--jobs 1`` (every paper in one process, one after the other) with a
   fresh, empty ``FIXEDTIME_JAX_CACHE``;
2. ``parallel_cold``: ``--jobs JOBS`` with another fresh cache;
3. ``parallel_warm``: the same command again on the cache the second run filled (the
   second run a user makes);
4. ``parallel_warm_no_store``: the same again with the stored programs
   (``fixedtime.sim.programs``, ``programs/`` of the cache) moved aside, so every program
   is traced and lowered and only XLA's compile comes from JAX's cache: what a second
   run cost before the store (``--skip-no-store`` leaves it out).

``--serial-wall-s S`` skips the first run and compares with S seconds instead (a serial
cold run measured before, at the commit a speed-up starts from; recorded as given).

Each run writes into its own directory under a temporary root (``--keep DIR`` keeps them,
so their results can be compared; the default deletes them at the end). Prints a table,
then one JSON line with the walls, the CPU seconds, the ratios ``serial_cold /
parallel_cold`` (target: >= 2), ``parallel_cold / parallel_warm`` (>= 3) and
``parallel_warm_no_store / parallel_warm``, the per-paper ``reproduce_wall_s`` of each
run's summary.json, the load before each run, the cores and the date; the figures go to
benchmarks/results/reproduce.json (see benchrecord.py), whose cold and warm walls the
README quotes. A full `all` takes about 40 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import nullcontext
from pathlib import Path

from benchrecord import Record, add_results_option

FIXEDTIME = Path(sys.executable).with_name("fixedtime")


def children_cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


@contextlib.contextmanager
def without_store(cache: Path) -> Iterator[None]:
    """The cache's stored programs moved aside for the block (JAX's cache stays)."""
    store, aside = cache / "programs", cache / "programs.aside"
    store.rename(aside)
    try:
        yield
    finally:
        shutil.rmtree(store, ignore_errors=True)  # a run on JAX's cache stores nothing
        aside.rename(store)


def run(papers: str, out: Path, cache: Path, jobs: int, claims_trials: int) -> dict:
    cmd = [str(FIXEDTIME), "reproduce", papers, "--out", str(out), "--no-progress"]
    cmd += ["--claims-trials", str(claims_trials), "--jobs", str(jobs)]
    env = {**os.environ, "FIXEDTIME_JAX_CACHE": str(cache)}
    load = os.getloadavg()[0]
    cpu0, t0 = children_cpu_s(), time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - t0, children_cpu_s() - cpu0
    if proc.returncode != 0:
        sys.exit(f"{' '.join(cmd)} exited {proc.returncode}:\n{proc.stderr[-3000:]}")
    walls = {
        p.parent.name: json.loads(p.read_text()).get("reproduce_wall_s")
        for p in sorted(out.glob("*/summary.json"))
    }
    return {"wall_s": wall, "cpu_s": cpu, "load_before": load, "papers_wall_s": walls}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--papers", default="all")
    ap.add_argument("--claims-trials", type=int, default=64)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--keep", type=Path, default=None)
    ap.add_argument(
        "--serial-wall-s",
        type=float,
        default=None,
        help="skip the serial run and compare with this wall (a serial cold run measured "
        "before, e.g. at the commit a speed-up starts from); recorded as given",
    )
    ap.add_argument("--skip-no-store", action="store_true", help="no run without the store")
    add_results_option(ap)
    args = ap.parse_args()
    rec = Record("reproduce", "`fixedtime reproduce` (`benchmarks/bench_reproduce.py`)")
    if args.jobs < 2:
        sys.exit("--jobs must be >= 2: the parallel runs are compared with --jobs 1")
    root = args.keep or Path(tempfile.mkdtemp(prefix="bench_reproduce_"))
    root.mkdir(parents=True, exist_ok=True)
    plan = [
        ("serial_cold", "cache_serial", 1),
        ("parallel_cold", "cache_parallel", args.jobs),
        ("parallel_warm", "cache_parallel", args.jobs),
        ("parallel_warm_no_store", "cache_parallel", args.jobs),
    ]
    if args.skip_no_store:
        plan = plan[:-1]
    runs = {}
    if args.serial_wall_s is not None:
        plan = plan[1:]
        runs["serial_cold"] = {"wall_s": args.serial_wall_s, "given": True}
    for name, cache, jobs in plan:
        out = root / name
        shutil.rmtree(out, ignore_errors=True)
        aside = without_store(root / cache) if name.endswith("no_store") else nullcontext()
        with aside:
            runs[name] = run(args.papers, out, root / cache, jobs, args.claims_trials)
        r = runs[name]
        print(f"{name:<14} {r['wall_s']:8.1f} s wall {r['cpu_s']:8.1f} CPU-s  "
              f"load {r['load_before']:.1f}", flush=True)  # fmt: skip
    if args.keep is None:
        shutil.rmtree(root, ignore_errors=True)
    w = {k: v["wall_s"] for k, v in runs.items()}
    record = {
        "benchmark": "reproduce",
        "papers": args.papers,
        "claims_trials": args.claims_trials,
        "jobs": args.jobs,
        "runs": runs,
        "ratio_serial_cold_vs_parallel_cold": round(w["serial_cold"] / w["parallel_cold"], 3),
        "ratio_parallel_cold_vs_parallel_warm": round(w["parallel_cold"] / w["parallel_warm"], 3),
        "ratio_no_store_vs_parallel_warm": (
            round(w["parallel_warm_no_store"] / w["parallel_warm"], 3)
            if "parallel_warm_no_store" in w
            else None
        ),
        "cpus": os.cpu_count(),
        "machine": platform.processor() or platform.machine(),
        "date": time.strftime("%Y-%m-%d"),
    }
    add_figures(rec, args, runs, record)
    rec.write(args.results, record)
    print(json.dumps(record))


PAPERS = ("space-manipulator", "quadrotor", "uvms", "formation", "arm-admittance")


def add_figures(rec: Record, args: argparse.Namespace, runs: dict, record: dict) -> None:
    """Each run's wall and CPU, the ratios, and each paper's wall in each run."""
    t = f"`fixedtime reproduce {args.papers}`, {args.claims_trials} claims trials"
    labels = {
        "serial_cold": "one process (`--jobs 1`), cold cache",
        "parallel_cold": f"`--jobs {args.jobs}`, cold cache",
        "parallel_warm": f"`--jobs {args.jobs}`, warm cache (the second run)",
        "parallel_warm_no_store": f"`--jobs {args.jobs}`, warm, stored programs moved aside",
    }
    vs = {"parallel_cold": "serial_cold_wall_s", "parallel_warm": "parallel_cold_wall_s",
          "parallel_warm_no_store": "parallel_warm_wall_s"}  # fmt: skip
    measured = {f"{k}_wall_s" for k, v in runs.items() if not v.get("given")}
    for name, r in runs.items():
        if r.get("given"):
            continue  # a given wall is no measurement: the JSON line keeps it, the table not
        other = vs.get(name)
        rec.figure(f"{name}_wall_s", labels[name], r["wall_s"], "s", table=t,
                   vs=other if other in measured else None)  # fmt: skip
        rec.figure(f"{name}_cpu_s", "  CPU (user + system, all processes)", r["cpu_s"], "s",
                   table=t)  # fmt: skip
    key = "ratio_parallel_cold_vs_parallel_warm"
    rec.figure(key, "cold / warm", record[key], "x", table=t, note="target >= 3")
    p = "each paper's `reproduce_wall_s`"
    for name, r in runs.items():
        for paper in PAPERS:
            wall = r.get("papers_wall_s", {}).get(paper)
            if wall is not None:
                rec.figure(f"{name}/{paper}", f"{paper}, {labels[name]}", wall, "s", table=p)


if __name__ == "__main__":
    main()
