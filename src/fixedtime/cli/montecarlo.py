"""``fixedtime montecarlo``: Monte Carlo runs of any scenario on Dask, resumable.

    fixedtime montecarlo ID --trials N [--controller NAME] [--seed S] [--chunk K]
        [--workers W | --scheduler ADDRESS] [--set KEY=VALUE ...] [--out DIR] [--trial I]

    fixedtime sweep ID --grid KEY=[v1, v2, ...] [--grid KEY2=[...]] [same options]

Run it again with the same arguments to resume an interrupted run; ``--trial I`` replays
one trial alone (no Dask) into ``DIR/trial-I/`` like ``fixedtime run`` writes.
``--scheduler synchronous`` runs every chunk in this process.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from fixedtime.core.validate import ParameterError
from fixedtime.settings import DEFAULT_BATCH, DEFAULT_CHUNK, SettingError, parse_assignments

ChunkOpt = Annotated[int, typer.Option(help="Trials per Dask task (and Zarr chunk).", min=1)]
BatchOpt = Annotated[int, typer.Option(help="vmap width (part of the results' identity).", min=1)]
WorkersOpt = Annotated[
    int | None, typer.Option(help="LocalCluster worker processes (default 2).", min=1)
]
SchedulerOpt = Annotated[
    str | None, typer.Option(help="Address of an existing Dask scheduler, or 'synchronous'.")
]
SetOpt = Annotated[
    list[str] | None,
    typer.Option("--set", help="KEY=VALUE (value parsed as JSON); repeat for several keys."),
]
OutOpt = Annotated[Path | None, typer.Option(help="Output directory DIR.")]
ProgressOpt = Annotated[bool, typer.Option(help="Show progress (chunks, stage, ETA) on stderr.")]
DryRunOpt = Annotated[
    bool,
    typer.Option("--dry-run", help="Validate, build trial 0 and print the plan; no run."),
]
PlanJsonOpt = Annotated[bool, typer.Option("--json", help="With --dry-run: the plan as JSON.")]
INTERRUPTED = 130  # the shell's code for a process ended by SIGINT


def _fail(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code=2)


def _interrupted(exc: KeyboardInterrupt, command: str, out: Path) -> None:
    done = getattr(exc, "done", None)
    state = f"{done} of {exc.total} chunks are done" if done is not None else "nothing lost"
    typer.echo(
        f"\ninterrupted: {command}; {state}, {out}/manifest.json and the store stay readable."
        " Rerun the same command to resume (finished chunks are not recomputed).",
        err=True,
    )
    raise typer.Exit(code=INTERRUPTED)


def _dry_run(mc, args, out: Path, workers: int, scheduler: str | None, as_json: bool) -> None:
    from fixedtime.costs import dumps

    plan = mc.estimate_cost(args, out, workers, scheduler)
    typer.echo(dumps(plan) if as_json else plan.text())


def _default_out(scenario_id: str, controller: str) -> Path:
    return Path("results") / scenario_id / controller / "montecarlo"


def montecarlo(
    scenario_id: Annotated[str, typer.Argument(metavar="ID")],
    trials: Annotated[
        int | None, typer.Option("--trials", help="Number of trials N.", min=1)
    ] = None,
    controller: Annotated[str | None, typer.Option(help="Controller name.")] = None,
    seed: Annotated[int, typer.Option(help="Root seed; trial i uses child i.")] = 0,
    chunk: ChunkOpt = DEFAULT_CHUNK,
    batch: BatchOpt = DEFAULT_BATCH,
    workers: WorkersOpt = None,
    scheduler: SchedulerOpt = None,
    set_: SetOpt = None,
    out: OutOpt = None,
    trial: Annotated[
        int | None, typer.Option("--trial", help="Replay trial I alone.", min=0)
    ] = None,
    plugin: Annotated[
        list[Path] | None,
        typer.Option("--plugin", help="Python file registering controllers or scenarios."),
    ] = None,
    progress: ProgressOpt = True,
    dry_run: DryRunOpt = False,
    as_json: PlanJsonOpt = False,
) -> None:
    """Monte Carlo trials of a scenario (sampled by its perturbation model), on Dask."""
    from fixedtime import batch as mc
    from fixedtime.batch.ahead import adopt_worker_env
    from fixedtime.scenarios.registry import get_scenario, load_builtin, load_plugin

    if scheduler is None and trial is None:
        adopt_worker_env()  # this process drives a LocalCluster (fixedtime.batch.ahead)
    try:
        load_builtin()
        for p in plugin or []:
            load_plugin(p)
        overrides = parse_assignments(set_)
        scenario = get_scenario(scenario_id)
        name = controller or scenario.default_controller
        out = out or _default_out(scenario_id, name)
        if trial is not None:
            _replay(mc, scenario_id, name, seed, batch, overrides, out, trial, trials)
            return
        if trials is None:
            _fail("give --trials N (or --trial I to replay one trial)")
        if scheduler is not None and workers is not None:
            _fail("give --workers or --scheduler, not both")
        if scenario.sample is None:
            typer.echo(f"note: {scenario_id} has no sampler: all {trials} trials are identical")
        kwargs = dict(controller=name, seed=seed, chunk=chunk, batch=batch, workers=workers or 2)
        kwargs |= dict(overrides=overrides, plugins=[str(p) for p in plugin or []])
        if dry_run:
            args = mc.monte_carlo_args(scenario_id, trials, **kwargs)
            _dry_run(mc, args, out, workers or 2, scheduler, as_json)
            return
        result = mc.run_montecarlo(
            scenario_id, trials, scheduler=scheduler, out_dir=out, progress=progress, **kwargs
        )
    except (SettingError, ParameterError) as exc:
        _fail(str(exc))
    except KeyboardInterrupt as exc:
        _interrupted(exc, f"montecarlo {scenario_id}", out)
    _report(result)


def _replay(mc, scenario_id, controller, seed, batch, overrides, out, trial, trials) -> None:
    from fixedtime.sim.results import to_jsonable

    manifest = mc.load_manifest(out)
    if manifest is not None:
        made = manifest["arguments"]
        given = {"scenario": scenario_id, "controller": controller, "seed": seed, "batch": batch}
        given["overrides"] = to_jsonable(overrides)
        diff = [k for k, v in given.items() if made.get(k) != v]
        if diff:
            _fail(f"{out} was made with other {', '.join(diff)}: replay with its arguments")
        if trial >= made["n_trials"]:
            _fail(f"trial {trial} is out of range: {out} has {made['n_trials']} trials")
    if trials is not None and trial >= trials:
        _fail(f"--trial {trial} must be < --trials {trials}")
    target = out / f"trial-{trial}"
    result = mc.replay_trial(
        scenario_id,
        trial,
        controller=controller,
        seed=seed,
        batch=batch,
        overrides=overrides,
        out_dir=target,
        figures=True,
    )
    status = str(result.dataset["exit_status"].values)
    typer.echo(f"trial {trial}: {status}; wrote {target}/ (run.json, timeseries.nc, metrics)")


def _report(result) -> None:
    c, m = result.counts, result.manifest
    typer.echo(
        f"{c['requested']} trials: {c['completed']} completed, {c['diverged']} diverged, "
        f"{c['errored']} errored" + (f", {c['pending']} pending" if c["pending"] else "")
    )
    for d in m["diverged"][:10]:
        typer.echo(
            f"WARNING: trial {d['trial']} stopped at t = {d['stop_time_s']:.6g} s: {d['reason']}",
            err=True,
        )
    errors = {e["chunk"]: e["error"] for e in m["errored"]}
    for index, message in list(errors.items())[:10]:
        typer.echo(f"ERROR: chunk {index} raised {message}", err=True)
    typer.echo(f"wrote {result.out_dir}/ (manifest.json, trials.zarr, metrics.csv, summary.csv)")


def sweep(
    scenario_id: Annotated[str, typer.Argument(metavar="ID")],
    grid: Annotated[
        list[str],
        typer.Option("--grid", help="KEY=[v1, v2, ...] (JSON list); repeat for a product grid."),
    ],
    controller: Annotated[str | None, typer.Option(help="Controller name.")] = None,
    chunk: ChunkOpt = DEFAULT_CHUNK,
    batch: BatchOpt = DEFAULT_BATCH,
    workers: WorkersOpt = None,
    scheduler: SchedulerOpt = None,
    set_: SetOpt = None,
    out: OutOpt = None,
    progress: ProgressOpt = True,
    dry_run: DryRunOpt = False,
    as_json: PlanJsonOpt = False,
) -> None:
    """A parameter sweep: one trial per grid point, batched, on Dask, resumable."""
    from fixedtime import batch as mc
    from fixedtime.batch.ahead import adopt_worker_env
    from fixedtime.scenarios.registry import get_scenario, load_builtin

    if scheduler is None:
        adopt_worker_env()  # this process drives a LocalCluster (fixedtime.batch.ahead)
    try:
        load_builtin()
        points = parse_assignments(grid)
        for key, values in points.items():
            if not isinstance(values, list) or not values:
                _fail(f"--grid {key}=... needs a non-empty JSON list, e.g. {key}=[1, 2, 3]")
        scenario = get_scenario(scenario_id)
        name = controller or scenario.default_controller
        out = out or Path("results") / scenario_id / name / "sweep"
        if scheduler is not None and workers is not None:
            _fail("give --workers or --scheduler, not both")
        kwargs = dict(controller=name, chunk=chunk, batch=batch, workers=workers or 2)
        kwargs |= dict(overrides=parse_assignments(set_))
        if dry_run:
            args = mc.monte_carlo_args(scenario_id, mc.grid_size(points), grid=points, **kwargs)
            _dry_run(mc, args, out, workers or 2, scheduler, as_json)
            return
        result = mc.run_sweep(
            scenario_id, points, scheduler=scheduler, out_dir=out, progress=progress, **kwargs
        )
    except (SettingError, ParameterError) as exc:
        _fail(str(exc))
    except KeyboardInterrupt as exc:
        _interrupted(exc, f"sweep {scenario_id}", out)
    _report(result)


def register(app: typer.Typer) -> None:
    """Add the ``montecarlo`` and ``sweep`` commands to ``app``."""
    app.command("montecarlo")(montecarlo)
    app.command("sweep")(sweep)
