"""Scenarios and controllers by name, with every settable key documented.

A :class:`Scenario` is data: its parameters (value, unit, source), the plant family it
runs on, the controllers it was published with, and a ``build`` function that wires
blocks into a :class:`~fixedtime.sim.loop.ClosedLoop`. A :class:`ControllerSpec` builds a
controller block for a plant family from its own keys. Anything registered here (by
this package or by a user's plugin file) is found by the CLI, the contract tests and the
report without edits.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fixedtime.scenarios.schema import Spec, infer
from fixedtime.settings import SettingError, check_keys
from fixedtime.sim.loop import ClosedLoop, SimConfig


@dataclass(frozen=True)
class Param:
    """A settable value with its unit, where it comes from, and what it accepts
    (``spec``; by default the type and shape of ``value``, finite, unbounded)."""

    value: Any
    unit: str = ""
    source: str = ""
    help: str = ""
    spec: Spec | None = None

    @property
    def rule(self) -> Spec:
        return self.spec if self.spec is not None else infer(self.value)

    def check(self, key: str, value: Any) -> Any:
        """``value`` normalised, or a SettingError naming ``key`` and the rule."""
        return self.rule.check(key, value, self.unit)


@dataclass(frozen=True)
class ControllerSpec:
    """How to build controller ``name`` for plant ``family`` from its keys."""

    name: str
    family: str
    build: Callable[[Mapping[str, Any], Any], Any]  # (values, context) -> controller block
    params: Mapping[str, Param] = field(default_factory=dict)
    description: str = ""


@dataclass(frozen=True)
class Experiment:
    """A ready-to-run closed loop (one trial, or a batch stacked on a leading axis)."""

    loop: ClosedLoop
    x0: np.ndarray
    config: SimConfig
    batched: bool = False
    trial_labels: tuple[str, ...] = ()
    attrs: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Scenario:
    id: str
    paper: str
    title: str
    family: str
    params: Mapping[str, Param]
    paper_controllers: tuple[str, ...]
    default_controller: str
    # (values, controller block, controller name) -> Experiment
    build: Callable[[Mapping[str, Any], Any, str], Experiment]
    # (values) -> context passed to controller builders (e.g. the nominal plant model)
    context: Callable[[Mapping[str, Any]], Any] = lambda values: values
    # (dataset, values) -> metrics DataFrame; default: metrics_table on e and u
    metrics: Callable[[Any, Mapping[str, Any]], Any] | None = None
    # Monte Carlo perturbation model: (values, rng) -> overrides of scenario keys for one
    # trial (parametric uncertainty, random disturbance phases, ...); None: no randomness.
    # It must not change the time grid (t_final, dt, output_dt, events): trials are batched
    sample: Callable[[Mapping[str, Any], np.random.Generator], dict[str, Any]] | None = None
    # (dataset, values) -> dataset with signals derived from the log after the run (truth
    # that would be costly inside the loop, e.g. the space manipulator's f_true of eq. 10)
    derive: Callable[[Any, Mapping[str, Any]], Any] | None = None
    # optional, for Monte Carlo chunks: (dataset with a leading ``trial`` dim, one values per
    # trial) -> what ``derive`` adds to each trial, in one pass; called on groups of exactly
    # the batch width (padded), so a trial's derived signals do not depend on its neighbours
    derive_trials: Callable[[Any, Sequence[Mapping[str, Any]]], Any] | None = None
    # the claims distribution around the paper's setting: (values, rng) -> overrides (initial
    # states; disturbance phases and model errors where sampled). A report states for each
    # comparative claim the fraction of these trials for which it holds; same time-grid rule
    # as ``sample``. Documented per scenario in docs/assumptions.md ("Claims distribution").
    spread: Callable[[Mapping[str, Any], np.random.Generator], dict[str, Any]] | None = None
    description: str = ""


SCENARIOS: dict[str, Scenario] = {}
CONTROLLERS: dict[str, dict[str, ControllerSpec]] = {}


def register_scenario(scenario: Scenario) -> Scenario:
    SCENARIOS[scenario.id] = scenario
    return scenario


def register_controller(spec: ControllerSpec) -> ControllerSpec:
    """Make controller ``spec.name`` available on every scenario of ``spec.family``."""
    CONTROLLERS.setdefault(spec.family, {})[spec.name] = spec
    return spec


_BUILTIN = (
    "fixedtime.scenarios.arm_admittance",
    "fixedtime.scenarios.formation",
    "fixedtime.scenarios.quadrotor",
    "fixedtime.scenarios.space_manipulator",
    "fixedtime.scenarios.uvms",
)


def load_builtin() -> None:
    for mod in _BUILTIN:
        importlib.import_module(mod)


def load_plugin(path: str | Path) -> None:
    """Import a user's Python file that registers controllers or scenarios."""
    path = Path(path)
    if not path.is_file():
        raise SettingError(f"plugin file {str(path)!r} does not exist")
    name = f"fixedtime_plugin_{path.stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)


def get_scenario(scenario_id: str) -> Scenario:
    load_builtin()
    if scenario_id not in SCENARIOS:
        raise SettingError(
            f"unknown scenario {scenario_id!r}; valid scenarios: {', '.join(sorted(SCENARIOS))}"
        )
    return SCENARIOS[scenario_id]


def controllers_for(scenario: Scenario) -> dict[str, ControllerSpec]:
    return dict(CONTROLLERS.get(scenario.family, {}))


def get_controller(scenario: Scenario, name: str) -> ControllerSpec:
    specs = controllers_for(scenario)
    if name not in specs:
        raise SettingError(
            f"unknown controller {name!r} for {scenario.id}; "
            f"valid controllers: {', '.join(sorted(specs))}"
        )
    return specs[name]


def all_params(scenario: Scenario, controller: str) -> dict[str, Param]:
    """Scenario keys plus ``<controller>.<key>`` keys of the chosen controller."""
    out = dict(scenario.params)
    spec = get_controller(scenario, controller)
    out.update({f"{controller}.{k}": p for k, p in spec.params.items()})
    return out


def sim_config(
    values: Mapping[str, Any], events: tuple[float, ...] = (), mode: str = "continuous"
) -> SimConfig:
    """The time grid from a scenario's keys ``t_final``, ``dt``, ``output_dt`` (and
    ``control_dt`` in sampled mode); events at or after ``t_final`` are dropped."""
    tf = float(values["t_final"])
    return SimConfig(
        t_final=tf,
        dt=float(values["dt"]),
        output_dt=float(values["output_dt"]),
        mode=mode,
        control_dt=float(values["control_dt"]) if mode == "sampled" else None,
        events=tuple(float(e) for e in events if e < tf),
    )


def resolve(
    scenario: Scenario, controller: str, overrides: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """Defaults with overrides applied. Unknown keys are refused with the valid keys and
    every given value is checked against its key's :class:`Spec` (type, shape, bounds)
    before any block is built."""
    params = all_params(scenario, controller)
    overrides = dict(overrides or {})
    check_keys(overrides, list(params), f"{scenario.id} (controller {controller})")
    values = {k: p.value for k, p in params.items()}
    values.update({k: params[k].check(k, v) for k, v in overrides.items()})
    return values


def prepare(
    scenario_id: str, controller: str | None = None, overrides: Mapping[str, Any] | None = None
) -> tuple[Scenario, str, dict[str, Any], Experiment]:
    """Resolve keys, build (and so validate) every block; no simulation yet."""
    scenario = get_scenario(scenario_id)
    controller = controller or scenario.default_controller
    spec = get_controller(scenario, controller)
    values = resolve(scenario, controller, overrides)
    prefix = f"{controller}."
    local = {k[len(prefix) :]: v for k, v in values.items() if k.startswith(prefix)}
    block = spec.build(local, scenario.context(values))
    experiment = scenario.build(values, block, controller)
    return scenario, controller, values, experiment
