"""Scaling of a batched simulation: per-trial wall time against trials N and the horizon.

    python benchmarks/bench_scaling.py [--scenarios ID,...] [--trials 1,10,100,1000,10000]
        [--horizon S] [--horizons 1,2,5,10,20] [--horizon-trials 64] [--repeat 3]
        [--max-seconds 600] [--batch 64] [--chunk 64] [--set KEY=VALUE ...]
        [--workers 1,2] [--worker-trials 256] [--plot DIR] [--no-worker-env] [--results DIR]

For each scenario (default: the arm, arm-admittance/fig2; the quadrotor, quadrotor/table3;
the space manipulator, space-manipulator/montecarlo), each with its default controller:

1. ``trials``: N real, distinct trials (seed 0, trials 0 .. N-1, each drawn by the
   scenario's Monte Carlo sampler through ``prepare_trial``) at the scenario's own
   horizon (``--horizon`` sets ``t_final``), for every N of ``--trials``;
2. ``horizon``: ``--horizon-trials`` trials for every ``t_final`` of ``--horizons``.

The trials are simulated as a Monte Carlo worker does: in chunks of ``--chunk`` trials,
each through ``simulate_lanes`` (vmap batches of exactly ``--batch`` lanes, the last one
padded with copies of its last trial; ``padded_lanes`` is how many lanes ran). Preparing
the N trials (``prepare_s_per_trial``, timed once) and simulating them
(``simulate_s_per_trial``, the median of ``--repeat`` runs) are timed apart; compilation
is paid before timing by a warm-up batch of the same shapes (``warmup_s``: the compile
and one batch; JAX's persistent cache may turn a compile into a load). A point whose
estimated time (from the last point of its sweep, else of the sweep before, scaled by the
padded lanes and the horizon, repeats included) exceeds ``--max-seconds`` is skipped and
reported, and so, in practice, are the larger ones.

3. ``--workers 1,2``: trials per second of the whole ``run_montecarlo`` (prepare,
   simulate, derive, metrics, Zarr store) on a LocalCluster of each number of workers, in
   this process, ``--worker-trials`` trials, a fresh temporary out dir each (deleted
   afterwards). Every run includes the cluster's start-up and the workers' load of the
   program; the first of a scenario (``includes_compile``) also the compile, unless
   the sweeps above left the same program in JAX's persistent cache.

This process takes the workers' XLA environment first, as the command-line driver does
(``fixedtime.batch.ahead``: one XLA device, no intra-op threads; not pinned to a core), so
the sweeps measure a worker's program and ``run_montecarlo`` compiles it ahead for its
workers; ``--no-worker-env`` keeps this process's (one device per core, Eigen threads).

The machine (cores, processor), the date, the jax version and the 1-min load average
before each point are recorded. Prints a table per scenario, then ONE JSON line with all
points; writes benchmarks/results/scaling.json (see benchrecord.py). ``--plot DIR``
writes scaling_trials.png, scaling_horizon.png and, with ``--workers``,
scaling_workers.png (matplotlib, Agg).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import jax
from bench_montecarlo import batched, prepare_all, timed
from benchrecord import Record, add_results_option

from fixedtime.batch import BATCH, run_montecarlo
from fixedtime.batch.ahead import adopt_worker_env, has_worker_env
from fixedtime.scenarios.registry import get_scenario, resolve
from fixedtime.settings import DEFAULT_CHUNK, SettingError, parse_assignments

SCENARIOS = ("arm-admittance/fig2", "quadrotor/table3", "space-manipulator/montecarlo")
COLUMNS = (
    "kind", "n_trials", "horizon_s", "padded_lanes", "prepare_s_per_trial",
    "simulate_s_per_trial", "warmup_s", "load",
)  # fmt: skip


def positive_list(ap: argparse.ArgumentParser, text: str, kind: type, option: str) -> list:
    """A comma list of positive ``kind`` values, or a usage error naming ``option``."""
    what = "integers" if kind is int else "numbers"
    try:
        values = [kind(v) for v in text.split(",") if v.strip()]
    except ValueError:
        values = []
    if not values or not all(v > 0 and math.isfinite(v) for v in values):
        ap.error(f"{option} must be positive {what}, comma-separated (got {text!r})")
    return values


def load() -> float:
    return round(os.getloadavg()[0], 2)


def padded(n: int, chunk: int, batch: int) -> int:
    """Lanes computed for n trials in chunks of ``chunk``, each padded to a multiple of batch."""
    return sum(math.ceil(min(chunk, n - a) / batch) * batch for a in range(0, n, chunk))


def simulate_chunks(exps: list, chunk: int, batch: int) -> None:
    for a in range(0, len(exps), chunk):
        batched(exps[a : a + chunk], batch)


def measure(args: argparse.Namespace, sc: SimpleNamespace, kind: str, n: int) -> dict:
    """One point: prepare n trials, warm up (compile), then the median of the repeats."""
    prepare_all(sc, sc.overrides, 1)  # the first trial's one-off costs (imports, traces)
    load0 = load()
    prep_s, exps = timed(lambda: prepare_all(sc, sc.overrides, n))
    warm_s, _ = timed(lambda: batched(exps[: args.batch], args.batch))
    run = lambda: simulate_chunks(exps, args.chunk, args.batch)
    walls = [timed(run)[0] for _ in range(args.repeat)]
    return {
        "scenario": sc.scenario,
        "controller": sc.controller,
        "kind": kind,
        "n_trials": n,
        "horizon_s": exps[0].config.t_final,
        "batch": args.batch,
        "padded_lanes": padded(n, args.chunk, args.batch),
        "prepare_s_per_trial": prep_s / n,
        "simulate_s_per_trial": statistics.median(walls) / n,
        "warmup_s": warm_s,
        "load": load0,
    }


def estimate_s(last: dict, n: int, horizon: float, args: argparse.Namespace) -> float:
    """Time of a point of n trials over ``horizon`` from the sweep's last point: prepare
    scales with the trials, simulate with the padded lanes and the horizon; the warm-up's
    batch and the repeats included, not the compile."""
    lane_s = last["simulate_s_per_trial"] * last["n_trials"] / last["padded_lanes"]
    lane_s *= horizon / last["horizon_s"]
    lanes = padded(n, args.chunk, args.batch) * args.repeat + args.batch
    return last["prepare_s_per_trial"] * n + lane_s * lanes


def workers_point(args: argparse.Namespace, sc: SimpleNamespace, w: int, first: bool) -> dict:
    load0 = load()
    root = Path(tempfile.mkdtemp(prefix="bench-scaling-"))
    try:
        wall, res = timed(
            lambda: run_montecarlo(
                sc.scenario,
                args.worker_trials,
                controller=sc.controller,
                chunk=args.chunk,
                batch=args.batch,
                workers=w,
                overrides=sc.overrides,
                out_dir=root / "run",
                progress=False,
            )
        )
    finally:
        shutil.rmtree(root, ignore_errors=True)
    if res.counts["errored"]:  # a run whose chunks failed is no throughput
        raise SystemExit(f"{sc.scenario}, {w} worker(s): {res.counts} (chunks errored)")
    return {
        "scenario": sc.scenario,
        "controller": sc.controller,
        "kind": "workers",
        "workers": w,
        "n_trials": args.worker_trials,
        "horizon_s": sc.horizon_s,
        "batch": args.batch,
        "includes_compile": first,
        "wall_s": wall,
        "trials_per_s": args.worker_trials / wall,
        "load": load0,
    }


def run_scenario(args: argparse.Namespace, sid: str, sets: dict) -> tuple[list, list]:
    """(points, skipped) of one scenario."""
    scenario = get_scenario(sid)
    base = {**sets, **({"t_final": args.horizon} if args.horizon else {})}
    sc = SimpleNamespace(scenario=sid, controller=scenario.default_controller, overrides=base)
    sc.horizon_s = float(resolve(scenario, sc.controller, base)["t_final"])
    cases = [("trials", n, sc.horizon_s) for n in args.trials]
    cases += [("horizon", args.horizon_trials, h) for h in args.horizons]
    points, skipped = [], []
    for kind, n, h in cases:
        done = [p for p in points if p["kind"] == kind] or points  # its sweep's, else any
        est = estimate_s(done[-1], n, h, args) if done else 0.0
        if est > args.max_seconds:
            skipped.append({"scenario": sid, "kind": kind, "n_trials": n, "horizon_s": h,
                            "estimate_s": est})  # fmt: skip
            continue
        point_sc = SimpleNamespace(**{**vars(sc), "overrides": {**base, "t_final": h}})
        points.append(measure(args, point_sc, kind, n))
    points += [workers_point(args, sc, w, i == 0) for i, w in enumerate(args.workers)]
    return points, skipped


def print_table(sid: str, points: list, skipped: list) -> None:
    print(f"\n{sid} ({points[0]['controller']})")
    rows = [p for p in points if p["kind"] != "workers"]
    print("  ".join(f"{c:>{max(len(c), 8)}}" for c in COLUMNS))
    for p in rows:
        cells = [
            f"{p[c]:>{max(len(c), 8)}{'.4g' if isinstance(p[c], float) else ''}}" for c in COLUMNS
        ]
        print("  ".join(cells))
    for s in skipped:
        print(
            f"skipped ({s['kind']}): N = {s['n_trials']}, horizon {s['horizon_s']:g} s "
            f"(estimated {s['estimate_s']:.3g} s > --max-seconds)"
        )
    slow = [p for p in rows if p["prepare_s_per_trial"] > p["simulate_s_per_trial"]]
    for p in slow:
        print(
            f"note: preparation dominates at N = {p['n_trials']}, horizon {p['horizon_s']} s "
            f"({p['prepare_s_per_trial']:.3g} vs {p['simulate_s_per_trial']:.3g} s per trial)"
        )
    for p in points:
        if p["kind"] == "workers":
            print(
                f"run_montecarlo, {p['workers']} worker(s), {p['n_trials']} trials: "
                f"{p['wall_s']:.2f} s, {p['trials_per_s']:.1f} trials/s (load {p['load']})"
            )


def plot(outdir: Path, points: list, record: dict) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outdir.mkdir(parents=True, exist_ok=True)
    loads = [p["load"] for p in points]
    m = record["machine"]
    foot = (
        f"{m['cpus']} cores ({m['processor'] or m['machine']}), 1-min load "
        f"{min(loads):.2f}-{max(loads):.2f}, {record['date']}, jax {record['jax']}"
    )
    figs = [
        ("trials", "n_trials", "horizon_s", "trials N", "per-trial time against trials N"),
        ("horizon", "horizon_s", "n_trials", "horizon [s]", "per-trial time against the horizon"),
        ("workers", "workers", "horizon_s", "Dask workers", "run_montecarlo throughput"),
    ]
    written = []
    for kind, x, fixed, xlabel, title in figs:
        sel = [p for p in points if p["kind"] == kind]
        if not sel:
            continue
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for sid in dict.fromkeys(p["scenario"] for p in sel):
            pts = [p for p in sel if p["scenario"] == sid]
            xs = [p[x] for p in pts]
            unit = " s" if fixed == "horizon_s" else " trials"
            label = f"{sid}, {pts[0][fixed]:g}{unit}"
            if kind == "workers":
                ax.plot(xs, [p["trials_per_s"] for p in pts], "o-", label=label)
                for p in pts[:1]:
                    xy = (p[x], p["trials_per_s"])
                    ax.annotate("incl. compile", xy, (4, 4), textcoords="offset points", fontsize=7)
                continue
            (line,) = ax.plot(xs, [p["simulate_s_per_trial"] for p in pts], "o-", label=label)
            prep = [p["prepare_s_per_trial"] for p in pts]
            ax.plot(xs, prep, "x--", color=line.get_color(), label=f"{label}: prepare")
        if kind == "workers":
            ax.set_xticks(sorted({p["workers"] for p in sel}))
            ax.set(ylabel="trials/s (cluster start-up included)")
        else:
            ax.set(xscale="log", yscale="log", ylabel="s per trial (o simulate, x prepare)")
        ax.set(xlabel=xlabel, title=title)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        fig.text(0.01, 0.01, foot, fontsize=7, color="0.3")
        fig.tight_layout(rect=(0, 0.04, 1, 1))
        path = outdir / f"scaling_{kind}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    return written


def parse(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default=",".join(SCENARIOS), help="comma list of ids")
    ap.add_argument("--trials", default="1,10,100,1000,10000", help="comma list of N")
    ap.add_argument("--horizon", type=float, default=None, help="t_final of the N sweep [s]")
    ap.add_argument("--horizons", default="1,2,5,10,20", help="comma list of t_final [s]")
    ap.add_argument("--horizon-trials", type=int, default=BATCH, help="N of the horizon sweep")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per point (median)")
    ap.add_argument("--max-seconds", type=float, default=600.0, help="budget per point [s]")
    ap.add_argument("--batch", type=int, default=BATCH, help="vmap lanes")
    ap.add_argument("--chunk", type=int, default=DEFAULT_CHUNK, help="trials per worker chunk")
    ap.add_argument("--set", dest="set_", action="append", default=[], help="KEY=VALUE")
    ap.add_argument("--workers", default="", help="comma list of Dask worker counts")
    ap.add_argument("--worker-trials", type=int, default=256, help="N of the workers runs")
    ap.add_argument("--plot", type=Path, default=None, help="write PNG figures here")
    ap.add_argument(
        "--no-worker-env", dest="worker_env", action="store_false",
        help="keep this process's XLA environment (one device per core, intra-op threads)",
    )  # fmt: skip
    add_results_option(ap)
    args = ap.parse_args(argv)
    args.scenarios = [s.strip() for s in args.scenarios.split(",") if s.strip()]
    args.trials = positive_list(ap, args.trials, int, "--trials")
    args.horizons = positive_list(ap, args.horizons, float, "--horizons")
    args.workers = positive_list(ap, args.workers, int, "--workers") if args.workers else []
    for option in ("horizon", "horizon_trials", "repeat", "max_seconds", "batch", "chunk",
                   "worker_trials"):  # fmt: skip
        v = getattr(args, option)
        if v is not None and not (v > 0 and math.isfinite(v)):
            ap.error(f"--{option.replace('_', '-')} must be positive (got {v})")
    try:
        args.sets = parse_assignments(args.set_)
    except SettingError as exc:
        ap.error(str(exc))
    for sid in args.scenarios:
        try:
            scenario = get_scenario(sid)  # an unknown id: the message lists the known ones
        except SettingError as exc:
            ap.error(f"--scenarios: {exc}")
        try:
            resolve(scenario, scenario.default_controller, args.sets)
        except SettingError as exc:
            ap.error(f"--set: {exc}")
    return args


def main(argv: list[str] | None = None) -> dict:
    args = parse(argv)
    rec = Record("scaling", "Scaling of a batched simulation (`benchmarks/bench_scaling.py`)")
    sets = args.sets
    worker_env = adopt_worker_env() if args.worker_env else has_worker_env()
    record: dict[str, Any] = {
        "benchmark": "scaling",
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "jax": jax.__version__,
        "machine": {
            "cpus": os.cpu_count(),
            "processor": platform.processor(),
            "machine": platform.machine(),
        },
        "repeat": args.repeat,
        "batch": args.batch,
        "chunk": args.chunk,
        "overrides": sets,
        "worker_env": worker_env,
        "points": [],
        "skipped": [],
    }
    for sid in args.scenarios:
        points, skipped = run_scenario(args, sid, sets)
        record["points"] += points
        record["skipped"] += skipped
        print_table(sid, points, skipped)
        sys.stdout.flush()
    if args.plot is not None:
        record["figures"] = [str(p) for p in plot(args.plot, record["points"], record)]
    m = record["machine"]
    env = "workers' XLA environment" if worker_env else "this process's XLA environment"
    print(f"\n{m['cpus']} CPUs, {m['processor'] or m['machine']}, jax {record['jax']}, {env}")
    add_figures(rec, record)
    rec.write(args.results, record)
    print(json.dumps(record))
    return record


def add_figures(rec: Record, record: dict) -> None:
    """Per scenario and sweep, the simulated time a trial (beside the sweep's first point)
    and the skipped points with their estimates; the workers' throughput."""
    firsts: dict[tuple, str] = {}
    rows = [(p, None) for p in record["points"]] + [(None, q) for q in record["skipped"]]
    for p, q in rows:
        x = p or q
        sweep = {"trials": "against N", "horizon": "against the horizon"}.get(x["kind"], "")
        t = f"{x['scenario']}, {sweep}" if sweep else f"{x['scenario']}, Dask workers"
        label = f"N = {x['n_trials']}, {x['horizon_s']:g} s"
        key = f"{x['scenario']}/{x['kind']}/{x['n_trials']}/{x['horizon_s']:g}"
        if q is not None:
            rec.figure(key, label, None, "ms a trial", table=t,
                       note=f"skipped (estimate {q['estimate_s']:.0f} s)")  # fmt: skip
        elif p["kind"] == "workers":
            key = f"{p['scenario']}/workers/{p['workers']}"
            first = firsts.setdefault((t,), key)
            rec.figure(key, f"{p['workers']} worker(s), {p['n_trials']} trials, "
                       f"{p['horizon_s']:g} s", p["trials_per_s"], "trials/s", table=t,
                       vs=None if first == key else first,
                       note=f"wall {p['wall_s']:.3g} s"
                       + (", compile included" if p["includes_compile"] else ""))  # fmt: skip
        else:
            first = firsts.setdefault((t,), key)
            rec.figure(key, label, p["simulate_s_per_trial"] * 1e3, "ms a trial", table=t,
                       vs=None if first == key else first,
                       note=f"prepare {p['prepare_s_per_trial'] * 1e3:.3g} ms a trial")  # fmt: skip


if __name__ == "__main__":
    main()
