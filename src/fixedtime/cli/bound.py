"""``fixedtime bound``: a theorem's settling-time bound against measured settling times.

    fixedtime bound --list
    fixedtime bound NAME [--set KEY=VALUE ...] [--json] [--out DIR] [--points N]
    fixedtime bound sm-sliding --set n=7      # the 7-joint law (norm-switched exponents)

Names, keys and values are checked before any computation: an unknown name or key is
refused with the valid choices, a value that breaks the paper's rule with that rule.
The PNG (settling time vs |x0|, bound as a line) is written to ``DIR/NAME.png``;
``--json`` prints only the JSON object of :func:`fixedtime.analysis.settling.verify_bound`.
A printed bound that a measured settling time exceeds is labelled "not a bound (as
printed)", with the corrected bound beside it where the system has one. Systems with a
dimension key (``n`` of sm-sliding, sm-reaching) are simulated as n-dim vector fields from
``--points`` magnitudes times the directions of ``default_directions``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from fixedtime.bounds import SYSTEMS
from fixedtime.core.validate import ParameterError
from fixedtime.settings import SettingError, check_keys, parse_assignments


def _fail(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code=2)


def _listing() -> str:
    lines = []
    for name, cls in SYSTEMS.items():
        lines.append(f"{name:14s} {cls.paper}: {cls.equation}")
        lines.append(f"{'':14s} keys: {' '.join(cls.keys)}")
    return "\n".join(lines)


def bound(
    name: Annotated[str | None, typer.Argument(help="system name (see --list)")] = None,
    list_: Annotated[
        bool, typer.Option("--list", help="list systems, papers, equations, keys")
    ] = False,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="parameter KEY=VALUE (repeatable)")
    ] = None,
    json_: Annotated[bool, typer.Option("--json", help="print only the JSON result")] = False,
    out: Annotated[Path, typer.Option("--out", help="directory for the PNG")] = Path(
        "results/bound"
    ),
    points: Annotated[int, typer.Option("--points", help="number of x0 in 1e-6..1e6", min=2)] = 25,
) -> None:
    """Verify a fixed-time settling-time bound over x0 log-spaced in 1e-6..1e6."""
    if list_:
        typer.echo(_listing())
        return
    if name is None:
        _fail(f"give a system name or --list; valid names: {', '.join(SYSTEMS)}")
    if name not in SYSTEMS:
        _fail(f"unknown system {name!r}; valid names: {', '.join(SYSTEMS)}")
    cls = SYSTEMS[name]
    try:
        params = parse_assignments(set_)
        check_keys(params, list(cls.keys), name)
        system = cls(**params)
    except (SettingError, ParameterError) as exc:
        _fail(str(exc))

    from fixedtime.analysis.settling import default_initial_states, plot_settling, verify_bound

    result = verify_bound(system, default_initial_states(points))
    out.mkdir(parents=True, exist_ok=True)
    png = out / f"{name}.png"
    plot_settling(result, png, title=name)
    if json_:
        typer.echo(json.dumps(result))
        return
    verdict = "holds" if result["holds"] else "VIOLATED"
    typer.echo(f"{name}  ({cls.paper}, {cls.equation})")
    typer.echo(f"  parameters: {system.params()}")
    typer.echo(f"  target level: {float(system.target):.6g}")
    typer.echo(f"  bound: {result['bound']:.6g} s  [{result['label']}]")
    if "corrected_bound" in result:
        ok = "holds" if result["corrected_holds"] else "VIOLATED"
        typer.echo(f"  corrected bound: {result['corrected_bound']:.6g} s ({ok})")
    if "exact_supremum" in result:
        typer.echo(f"  exact supremum over x0 (quadrature): {result['exact_supremum']:.6g} s")
    where = f"{points} x0 in [1e-6, 1e6]"
    if system.dim > 1:
        n_dirs = len(result["settling_times"]) // points
        where = f"{points} magnitudes in [1e-6, 1e6] x {n_dirs} directions in R^{system.dim}"
    typer.echo(f"  max measured settling time: {result['max_settling_time']:.6g} s over {where}")
    typer.echo(
        f"  ratio max/bound: {result['max_settling_time'] / result['bound']:.4f}  -> {verdict}"
    )
    typer.echo(f"  figure: {png}")


def register(app: typer.Typer) -> None:
    """Add the ``bound`` command to ``app``."""
    app.command("bound")(bound)
