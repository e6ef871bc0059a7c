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
    """Every settable key of a scenario with its value, unit and source."""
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
            }
    if as_json:
        typer.echo(json.dumps(table, indent=2))
        return
    for key, p in table.items():
        value = json.dumps(p["value"])
        typer.echo(f"{key:<28} {value:<24} {p['unit']:<10} {p['source']}")


@app.command()
def run(
    scenario_id: Annotated[str, typer.Argument(metavar="ID")],
    controller: Annotated[str | None, typer.Option(help="Controller name.")] = None,
    set_: SetOpt = None,
    out: Annotated[Path | None, typer.Option(help="Output directory.")] = None,
    plugin: PluginOpt = None,
) -> None:
    """Run one scenario with one controller; writes run.json, timeseries.nc, metrics, figures."""
    from fixedtime.runner import run as run_scenario

    _plugins(plugin)
    overrides = _guard(parse_assignments, set_)
    from fixedtime.scenarios.registry import get_scenario

    scenario = _guard(get_scenario, scenario_id)
    name = controller or scenario.default_controller
    out = out or Path("results") / scenario_id / name
    result = _guard(run_scenario, scenario_id, name, overrides, out)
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
) -> None:
    """Same plant, disturbance, initial state and metrics for several controllers."""
    from fixedtime.report.compare import compare_controllers

    _plugins(plugin)
    names = [c.strip() for c in controllers.split(",") if c.strip()]
    overrides = _guard(parse_assignments, set_)
    out = out or Path("results") / scenario_id / "compare"
    table = _guard(compare_controllers, scenario_id, names, overrides, out)
    typer.echo(table.to_string(index=False))
    typer.echo(f"wrote {out}/")


def _register_subcommands() -> None:
    from fixedtime.cli_bound import register as register_bound
    from fixedtime.cli_montecarlo import register as register_montecarlo
    from fixedtime.cli_report import register as register_report

    register_bound(app)
    register_montecarlo(app)
    register_report(app)


_register_subcommands()


def main() -> None:  # pragma: no cover
    app(sys.argv[1:])
