"""Claims over the claims distribution: the runs a check reads, re-run on N trials drawn
around the paper's setting (:attr:`Scenario.spread`), through the Monte Carlo machinery.

Every run a check needs is named by a :class:`RunSpec`. Trial ``i`` of every spec of one
scenario uses the same draw (one root seed, child ``i``), so a comparison of controllers
compares them on the same initial state and disturbance. Each spec's trials are a
resumable Monte Carlo store under ``DIR/<name>``: a rerun, or ``fixedtime report``, reads
them back instead of simulating, and the same seed gives the same fractions bit for bit.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fixedtime.report.claims import Check, Claim, RunMap, TrialRun, with_fraction

CLAIMS_TRIALS = 64  # default N of ``fixedtime reproduce --claims-trials``
CLAIMS_SEED = 20261216  # root seed of the claims distributions (recorded in the store)


@dataclass(frozen=True)
class RunSpec:
    """One run a claim reads: scenario, controller and the keys the report sets."""

    scenario: str
    controller: str
    overrides: Mapping[str, Any] = field(default_factory=dict)


def spread_trials(
    specs: Mapping[str, RunSpec],
    n_trials: int,
    out_dir: Path,
    seed: int = CLAIMS_SEED,
    runs: Any = None,
) -> list[RunMap]:
    """``n_trials`` trials of every spec, as one ``{name: TrialRun}`` per trial. The stores
    are simulated, resumed or (``fixedtime report``) only read, as the mode of ``runs`` (a
    :class:`~fixedtime.report.runs.RunSource`; default: one that resumes) says."""
    from fixedtime import batch as mc
    from fixedtime.report.runs import RunSource
    from fixedtime.scenarios.registry import get_scenario, resolve

    runs = runs if runs is not None else RunSource("claims", "resume")
    per_name: dict[str, list[TrialRun]] = {}
    for name, spec in specs.items():
        scenario = get_scenario(spec.scenario)
        if scenario.spread is None:
            raise ValueError(f"{spec.scenario} has no claims distribution (Scenario.spread)")
        kwargs = dict(
            controller=spec.controller,
            seed=seed,
            overrides=dict(spec.overrides),
            scheduler="synchronous",
            model="spread",
        )
        ds = runs.montecarlo(
            spec.scenario, n_trials, Path(out_dir) / name.replace("/", "_"), **kwargs
        )
        nominal = resolve(scenario, spec.controller, spec.overrides)
        trials = []
        for i in range(n_trials):
            draw = mc.trial_sample(scenario, nominal, seed, i, model="spread")
            draw = {k: v for k, v in draw.items() if k not in spec.overrides}
            values = resolve(scenario, spec.controller, {**dict(spec.overrides), **draw})
            trials.append(TrialRun(ds.isel(trial=i), values))
        per_name[name] = trials
    return [{name: per_name[name][i] for name in specs} for i in range(n_trials)]


def decide_over(
    checks: Sequence[Check],
    claims: Sequence[Claim],
    specs: Mapping[str, RunSpec],
    n_trials: int,
    out_dir: Path,
    seed: int = CLAIMS_SEED,
    runs: Any = None,
) -> list[Claim]:
    """``claims`` (decided at the paper's setting, one per check) with, for each check
    with ``spread``, the fraction of the ``n_trials`` trials for which it holds."""
    if len(checks) != len(claims):
        raise ValueError("one decided claim per check")
    spread = [c for c in checks if c.spread]
    if n_trials <= 0 or not spread:
        return list(claims)
    names = sorted({n for c in spread for n in c.needs})
    trials = spread_trials({n: specs[n] for n in names}, n_trials, out_dir, seed, runs)
    out = []
    for check, claim in zip(checks, claims, strict=True):
        out.append(with_fraction(claim, *check.over(trials)) if check.spread else claim)
    return out
