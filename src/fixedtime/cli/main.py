"""The ``fixedtime`` command line: list, params, run, compare, reproduce, bound."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from fixedtime.core.validate import ParameterError
from fixedtime.settings import SettingError, parse_assignments

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Reproduce, compare, verify and stress-test fixed-time robust controllers.",
)

SetOpt = Annotated[
    list[str] | None,
    typer.Option("--set", help="KEY=VALUE (value parsed as JSON); repeat for several keys."),
]
PluginOpt = Annotated[
    list[Path] | None,
    typer.Option("--plugin", help="Python file registering controllers or scenarios."),
]


def _fail(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code=2)


def _plugins(plugins: list[Path] | None) -> None:
    from fixedtime.scenarios.registry import load_builtin, load_plugin

    load_builtin()
    for p in plugins or []:
        load_plugin(p)


def _guard(fn, *args, **kwargs):
    try:
        return fn(*args, **kwargs)
    except (SettingError, ParameterError) as exc:
        _fail(str(exc))


@app.command("list")
def list_scenarios(
    as_json: Annotated[bool, typer.Option("--json", help="Machine-readable output.")] = False,
    plugin: PluginOpt = None,
) -> None:
    """The scenarios, their papers and controllers."""
    from fixedtime.scenarios.registry import SCENARIOS, controllers_for

    _plugins(plugin)
    rows = [
        {
            "id": s.id,
            "paper": s.paper,
            "controllers": sorted(controllers_for(s)),
            "default_controller": s.default_controller,
        }
        for s in sorted(SCENARIOS.values(), key=lambda s: s.id)
    ]
    if as_json:
        typer.echo(json.dumps(rows, indent=2))
        return
    for r, s in zip(rows, sorted(SCENARIOS.values(), key=lambda s: s.id), strict=True):
        typer.echo(f"{r['id']:<32} {s.title}")
        typer.echo(
            f"{'':<32} paper: {r['paper']}; controllers: {', '.join(r['controllers'])}"
            f" (default {r['default_controller']})"
        )


@app.command()
def params(
    scenario_id: Annotated[str, typer.Argument(metavar="ID")],
    controller: Annotated[str | None, typer.Option(help="Controller whose keys to list.")] = None,
    as_json: Annotated[bool, typer.Option("--json")] = False,
    plugin: PluginOpt = None,
) -> None:
    """Every settable key of a scenario: value, unit, source and what it accepts (``--json``
    adds each key's rule as data and as JSON Schema, for forms and grids)."""
    from fixedtime.scenarios.registry import all_params, controllers_for, get_scenario
    from fixedtime.sim.results import to_jsonable

    _plugins(plugin)
    scenario = _guard(get_scenario, scenario_id)
    names = [controller] if controller else sorted(controllers_for(scenario))
    table: dict[str, dict] = {}
    for name in names:
        for key, p in _guard(all_params, scenario, name).items():
            table[key] = {
                "value": to_jsonable(p.value),
                "unit": p.unit,
                "source": p.source,
                "help": p.help,
                "rule": p.rule.describe(),
            }
    if as_json:
        typer.echo(json.dumps(table, indent=2))
        return
    for key, p in table.items():
        value = json.dumps(p["value"])
        typer.echo(f"{key:<28} {value:<24} {p['unit']:<10} {p['source']}")
        typer.echo(f"{'':<28} expects {p['rule']['expected']}")


DryRunOpt = Annotated[
    bool,
    typer.Option(
        "--dry-run", help="Resolve, validate and print the plan (steps, memory, time); no run."
    ),
]
PlanJsonOpt = Annotated[bool, typer.Option("--json", help="With --dry-run: the plan as JSON.")]
INTERRUPTED = 130  # the shell's code for a process ended by SIGINT


def _interrupted(what: str, where: Path, resume: str) -> None:
    typer.echo(f"\ninterrupted: {what}; what was written is in {where}/. {resume}", err=True)
    raise typer.Exit(code=INTERRUPTED)


def _print_plan(plan, as_json: bool) -> None:
    from fixedtime.costs import dumps

    typer.echo(dumps(plan) if as_json else plan.text())


@app.command()
def run(
    scenario_id: Annotated[str, typer.Argument(metavar="ID")],
    controller: Annotated[str | None, typer.Option(help="Controller name.")] = None,
    set_: SetOpt = None,
    out: Annotated[Path | None, typer.Option(help="Output directory.")] = None,
    plugin: PluginOpt = None,
    dry_run: DryRunOpt = False,
    as_json: PlanJsonOpt = False,
) -> None:
    """Run one scenario with one controller; writes run.json, timeseries.nc, metrics, figures."""
    from fixedtime.runner import run as run_scenario

    _plugins(plugin)
    overrides = _guard(parse_assignments, set_)
    from fixedtime.scenarios.registry import get_scenario

    scenario = _guard(get_scenario, scenario_id)
    name = controller or scenario.default_controller
    if dry_run:
        from fixedtime.costs import plan_run
        from fixedtime.scenarios.registry import prepare

        sc, name, values, exp = _guard(prepare, scenario_id, name, overrides)
        _print_plan(plan_run(sc, name, values, exp), as_json)
        return
    out = out or Path("results") / scenario_id / name
    try:
        result = _guard(run_scenario, scenario_id, name, overrides, out)
    except KeyboardInterrupt:
        _interrupted(
            f"run {scenario_id} ({name}), run.json has status 'interrupted' and the stage",
            out,
            "Rerun the same command to run it again.",
        )
    _report_exit(result.dataset)
    typer.echo(f"wrote {out}/ (run.json, timeseries.nc, metrics.csv, metrics.json, figures)")


def _report_exit(ds) -> None:
    from fixedtime.runner import exit_summary

    summary = exit_summary(ds)
    for d in summary["diverged"]:
        typer.echo(
            f"WARNING: trial {d['trial']} stopped at t = {d['stop_time_s']:.6g} s: {d['reason']}"
            " (everything up to then is kept)",
            err=True,
        )


@app.command()
def compare(
    scenario_id: Annotated[str, typer.Argument(metavar="ID")],
    controllers: Annotated[str, typer.Option(help="Comma-separated controller names.")],
    set_: SetOpt = None,
    out: Annotated[Path | None, typer.Option(help="Output directory.")] = None,
    plugin: PluginOpt = None,
    dry_run: DryRunOpt = False,
    as_json: PlanJsonOpt = False,
    progress: Annotated[bool, typer.Option(help="Show progress on stderr.")] = True,
) -> None:
    """Same plant, disturbance, initial state and metrics for several controllers."""
    from fixedtime.report.compare import compare_controllers, plan_comparison

    _plugins(plugin)
    names = [c.strip() for c in controllers.split(",") if c.strip()]
    overrides = _guard(parse_assignments, set_)
    if dry_run:
        _print_plan(_guard(plan_comparison, scenario_id, names, overrides), as_json)
        return
    out = out or Path("results") / scenario_id / "compare"
    try:
        table = _guard(compare_controllers, scenario_id, names, overrides, out, progress)
    except KeyboardInterrupt:
        _interrupted(
            f"compare {scenario_id}: finished controllers are complete in their directories,"
            " the one running has run.json status 'interrupted'",
            out,
            "Rerun the same command to compare again.",
        )
    typer.echo(table.to_string(index=False))
    typer.echo(f"wrote {out}/")


def _register_subcommands() -> None:
    from fixedtime.cli.bound import register as register_bound
    from fixedtime.cli.cache import cache_app
    from fixedtime.cli.montecarlo import register as register_montecarlo
    from fixedtime.cli.report import register as register_report

    register_bound(app)
    register_montecarlo(app)
    register_report(app)
    app.add_typer(cache_app, name="cache")


_register_subcommands()


def main() -> None:  # pragma: no cover
    app(sys.argv[1:])
