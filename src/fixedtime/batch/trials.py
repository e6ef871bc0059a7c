"""What a Monte Carlo run or a sweep computes: its arguments and the plan of its trials.

Trial ``i`` draws its overrides from ``scenario.sample(values, rng_i)`` with
``rng_i = trial_generators(seed, 1, start=i)[0]``, so it does not depend on the other
trials, on the chunking, or on how many workers ran. A sweep's trial ``i`` is the ``i``-th
point of the Cartesian product of its grid (no random draws). A key the user set is held
fixed: the sampler's draw of it is dropped. Every trial of a run must share one
``SimConfig`` (vmap needs one time grid for a batch).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fixedtime.core.seeding import trial_generators
from fixedtime.scenarios.registry import (
    Experiment,
    Scenario,
    get_scenario,
    load_plugin,
    prepare,
    resolve,
)
from fixedtime.settings import DEFAULT_BATCH, DEFAULT_CHUNK, SettingError
from fixedtime.sim.loop import SimConfig
from fixedtime.sim.results import to_jsonable

BATCH = DEFAULT_BATCH  # vmap width: every trial is computed in a batch of this many lanes


# ----------------------------------------------------------------------------- arguments


@dataclass(frozen=True)
class MonteCarloArgs:
    """What determines the results; a DIR made with other arguments is refused."""

    scenario: str
    controller: str
    n_trials: int
    seed: int
    chunk: int
    batch: int
    overrides: Mapping[str, Any] = field(default_factory=dict)
    grid: Mapping[str, tuple] = field(default_factory=dict)  # a sweep: key -> values
    model: str = "sample"  # the draws: Scenario.sample (Monte Carlo) or .spread (claims)

    def identity(self) -> dict[str, Any]:
        ident = {
            "scenario": self.scenario,
            "controller": self.controller,
            "n_trials": self.n_trials,
            "seed": self.seed,
            "chunk": self.chunk,
            "batch": self.batch,
            "overrides": dict(self.overrides),
        }
        if self.grid:
            ident["grid"] = {k: list(v) for k, v in self.grid.items()}
        if self.model != "sample":
            ident["model"] = self.model
        return to_jsonable(ident)

    @property
    def n_chunks(self) -> int:
        return math.ceil(self.n_trials / self.chunk)

    def bounds(self, index: int) -> tuple[int, int]:
        return index * self.chunk, min((index + 1) * self.chunk, self.n_trials)


_LOADED_PLUGINS: set[str] = set()


def load_plugins_once(paths: Sequence[str]) -> None:
    """Load each plugin file of ``paths`` once per process (a worker runs many chunks)."""
    for p in paths:
        if p not in _LOADED_PLUGINS:
            load_plugin(p)
            _LOADED_PLUGINS.add(p)


def monte_carlo_args(
    scenario_id: str,
    n_trials: int,
    *,
    controller: str | None = None,
    seed: int = 0,
    chunk: int = DEFAULT_CHUNK,
    batch: int = BATCH,
    workers: int = 2,
    overrides: Mapping[str, Any] | None = None,
    plugins: Sequence[str | Path] = (),
    grid: Mapping[str, Sequence[Any]] | None = None,
    model: str = "sample",
) -> MonteCarloArgs:
    """Validated arguments (plugins loaded, every grid value checked against its key's
    rule before anything runs)."""
    if n_trials < 1 or chunk < 1 or batch < 1 or workers < 1:
        raise SettingError("trials, chunk, batch and workers must all be >= 1")
    for p in plugins:
        load_plugins_once([str(Path(p).resolve())])
    scenario = get_scenario(scenario_id)
    grid = {k: tuple(v) for k, v in (grid or {}).items()}
    if grid:
        if any(len(v) == 0 for v in grid.values()):
            raise SettingError("every swept key needs at least one value")
        if int(n_trials) != grid_size(grid):
            raise SettingError(f"a sweep has {grid_size(grid)} trials (the grid's size)")
        for key, values in grid.items():
            for value in values:
                resolve(scenario, controller or scenario.default_controller, {key: value})
    if model != "sample" and sampler_of(scenario, model) is None:
        raise SettingError(f"{scenario_id} has no {model!r} sampler")
    return MonteCarloArgs(
        scenario_id,
        controller or scenario.default_controller,
        int(n_trials),
        int(seed),
        int(chunk),
        int(batch),
        dict(overrides or {}),
        grid,
        model,
    )


# ----------------------------------------------------------------------------- one trial


def grid_size(grid: Mapping[str, Sequence[Any]]) -> int:
    return math.prod(len(v) for v in grid.values()) if grid else 0


def grid_point(grid: Mapping[str, Sequence[Any]], trial: int) -> dict[str, Any]:
    """The ``trial``-th point of the Cartesian product of ``grid`` (last key fastest)."""
    out: dict[str, Any] = {}
    for key in reversed(list(grid)):
        values = list(grid[key])
        trial, j = divmod(trial, len(values))
        out[key] = values[j]
    return {k: out[k] for k in grid}


def trial_sample(
    scenario: Scenario,
    values: Mapping[str, Any],
    seed: int,
    trial: int,
    grid: Mapping[str, Sequence[Any]] | None = None,
    model: str = "sample",
) -> dict:
    """Trial ``trial``'s overrides: the grid point of a sweep (deterministic: the
    scenario's sampler is not drawn), else the draw of the scenario's ``model`` sampler
    (``sample``: the Monte Carlo model; ``spread``: the claims distribution); empty
    without one."""
    if grid:
        return grid_point(grid, trial)
    sampler = sampler_of(scenario, model)
    if sampler is None:
        return {}
    rng = trial_generators(seed, 1, start=trial)[0]
    return dict(sampler(values, rng))


MODELS = ("sample", "spread")


def sampler_of(scenario: Scenario, model: str) -> Any:
    if model not in MODELS:
        raise SettingError(f"model must be one of {MODELS}, got {model!r}")
    return scenario.sample if model == "sample" else scenario.spread


def prepare_trial(
    scenario_id: str,
    controller: str,
    overrides: Mapping[str, Any],
    seed: int,
    trial: int,
    grid: Mapping[str, Sequence[Any]] | None = None,
    model: str = "sample",
) -> tuple[Scenario, dict[str, Any], Experiment, dict[str, Any]]:
    """(scenario, resolved values, experiment, sample) of one trial. A key the user set
    (``overrides``) is held fixed: the sampler's draw of it is dropped."""
    scenario = get_scenario(scenario_id)
    nominal = resolve(scenario, controller, overrides)
    sample = trial_sample(scenario, nominal, seed, trial, grid, model)
    if not grid:
        sample = {k: v for k, v in sample.items() if k not in overrides}
    _, _, values, exp = prepare(scenario_id, controller, {**dict(overrides), **sample})
    return scenario, values, exp, sample


def check_config(config: SimConfig, reference: SimConfig, trial: int, scenario_id: str) -> None:
    """Refuse a trial whose time grid differs: vmap needs one SimConfig for a batch."""
    if config != reference:
        raise SettingError(
            f"the sampler of {scenario_id} changed the simulation config of trial {trial} "
            f"({config} instead of {reference}); Monte Carlo trials must share one SimConfig "
            "(t_final, dt, output_dt, events): sample physical parameters, not the time grid"
        )


def lanes(items: Sequence[Any], start: int, batch: int) -> tuple[list, int]:
    """``items[start : start + batch]`` padded to ``batch`` with copies of its last item,
    and how many are real: every batch is computed by the same ``batch``-lane program."""
    part = list(items[start : start + batch])
    return part + [part[-1]] * (batch - len(part)), len(part)
