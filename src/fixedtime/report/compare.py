"""A fair comparison: same plant, disturbance, initial state and metrics, one table."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from fixedtime.analysis.plots import plot_run
from fixedtime.costs import Plan, check_memory, plan_compare, plan_run
from fixedtime.progress import Progress
from fixedtime.runner import RunResult, run
from fixedtime.scenarios.registry import get_controller, get_scenario, prepare
from fixedtime.settings import SettingError


def split_overrides(
    names: Sequence[str], overrides: Mapping[str, Any]
) -> dict[str, dict[str, Any]]:
    """Scenario keys go to every controller; ``<name>.<key>`` only to controller ``name``."""
    per: dict[str, dict[str, Any]] = {n: {} for n in names}
    for key, value in overrides.items():
        owner = key.split(".", 1)[0] if "." in key else None
        if owner in per:
            per[owner][key] = value
        else:
            for n in names:
                per[n][key] = value
    return per


def _checked_names(scenario_id: str, names: Sequence[str]) -> None:
    scenario = get_scenario(scenario_id)
    if not names:
        raise SettingError("--controllers needs at least one controller name")
    for n in names:
        get_controller(scenario, n)  # refuse unknown names before any simulation


def plan_comparison(
    scenario_id: str,
    names: Sequence[str],
    overrides: Mapping[str, Any] | None = None,
    timed: bool = True,
) -> Plan:
    """The plan of the comparison: every controller prepared (validated) and planned."""
    _checked_names(scenario_id, names)
    per = split_overrides(names, dict(overrides or {}))
    parts = []
    for n in names:
        scenario, name, values, exp = prepare(scenario_id, n, per[n])
        parts.append(plan_run(scenario, name, values, exp, timed=timed))
    return plan_compare(parts)


def compare_controllers(
    scenario_id: str,
    names: Sequence[str],
    overrides: Mapping[str, Any] | None = None,
    out_dir: str | Path | None = None,
    progress: bool = False,
) -> pd.DataFrame:
    """Run every controller on the scenario; write each run, the overlaid figures and
    ``metrics.csv`` (long) plus ``summary.csv`` (metric x controller).

    Every controller is prepared and the memory of all the runs (held until the table is
    made) checked before the first simulation; ``progress`` reports per controller."""
    check_memory(plan_comparison(scenario_id, names, overrides, timed=False))
    per = split_overrides(names, dict(overrides or {}))
    out = Path(out_dir) if out_dir is not None else None
    results: dict[str, RunResult] = {}
    with Progress(f"compare {scenario_id}", len(names), "controller", progress) as bar:
        for n in names:
            sub = out / n if out is not None else None

            def stage(name: str, n: str = n) -> None:
                bar.stage(name, n)

            results[n] = run(
                scenario_id, n, per[n], sub, figures=False, check=False, on_stage=stage
            )
            bar.advance()
        bar.stage("writing", "tables and figures")
        frames = [r.metrics.assign(controller=n) for n, r in results.items()]
        long = pd.concat(frames, ignore_index=True)
        keys = [c for c in ("metric", "signal", "component", "window") if c in long.columns]
        summary = long.pivot_table(index=keys, columns="controller", values="value", sort=False)
        summary = summary.reset_index()
        if out is not None:
            long.to_csv(out / "metrics.csv", index=False)
            summary.to_csv(out / "summary.csv", index=False)
            plot_run({n: r.dataset for n, r in results.items()}, out, title=scenario_id)
    return summary
