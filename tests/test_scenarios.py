"""Contract checks over every registered scenario and controller (Gymnasium style):
each builds, runs, logs the required signals, and is deterministic."""

from __future__ import annotations

import numpy as np
import pytest

from fixedtime.runner import simulate_experiment
from fixedtime.scenarios.registry import SCENARIOS, controllers_for, load_builtin, prepare

load_builtin()
CASES = [
    (sid, name)
    for sid, sc in sorted(SCENARIOS.items())
    for name in sorted(controllers_for(sc))
    if not name.startswith("ct-")  # documentation plugin, tested in test_extending
]
SHORT = {"t_final": 0.2, "output_dt": 0.01}


def _default_case(sid: str, name: str, seen: set[str], papers: set[str]) -> bool:
    """By default: each controller once (its first scenario) and each paper's first
    scenario with its default controller, never the batched Monte Carlo / ablation
    variants (their samplers are tested per paper); the rest run in the slow suite."""
    sc = SCENARIOS[sid]
    if "montecarlo" in sid or "ablation" in sid:
        return False
    first_paper = sc.paper not in papers and name == sc.default_controller
    return name not in seen or first_paper


def _split(cases: list) -> list:
    seen: set[str] = set()
    papers: set[str] = set()
    out = []
    for sid, name in cases:
        default = _default_case(sid, name, seen, papers)
        if default:
            seen.add(name)
            papers.add(SCENARIOS[sid].paper)
        out.append(pytest.param(sid, name, marks=() if default else pytest.mark.slow))
    return out


@pytest.mark.parametrize(("scenario_id", "controller"), _split(CASES))
def test_runs_logs_and_is_deterministic(scenario_id, controller):
    _, _, _, exp = prepare(scenario_id, controller, SHORT)
    a = simulate_experiment(exp)
    b = simulate_experiment(exp)
    for var in ("e", "u", "u_applied"):
        assert var in a, var
    plant = exp.loop.plant
    for var, info in type(plant).signal_info.items():
        if var not in ("e", "u"):
            assert var in a, var
            assert a[var].attrs["units"] == info.unit
    assert (np.atleast_1d(a.exit_status.values) == "completed").all()
    for var in a.data_vars:
        if a[var].dtype.kind == "f":
            assert np.isfinite(a[var].values).all(), var
            np.testing.assert_array_equal(a[var].values, b[var].values)


@pytest.mark.parametrize("scenario_id", sorted(SCENARIOS))
def test_paper_controllers_are_registered(scenario_id):
    sc = SCENARIOS[scenario_id]
    names = controllers_for(sc)
    assert sc.default_controller in names
    assert set(sc.paper_controllers) <= set(names)
    assert "passive" in names


SHARED = [  # the controllers that evaluate output and derivative together
    c for c in CASES if hasattr(prepare(*c, SHORT)[3].loop.controller, "output_and_rate")
]


@pytest.mark.parametrize(("scenario_id", "controller"), _split(SHARED))
def test_output_and_rate_equals_output_and_derivative(scenario_id, controller):
    """A controller's optional shared evaluation gives exactly what the two calls give."""
    import jax

    from fixedtime.sim.loop import controller_output_and_rate, initial_state

    _, _, _, exp = prepare(scenario_id, controller, SHORT)
    loop = exp.loop
    if exp.batched:
        loop = jax.tree_util.tree_map(lambda a: a[0], loop)
    ctrl = loop.controller
    x0 = exp.x0[0] if exp.batched else exp.x0
    t = np.float64(0.0)
    x, z, r = initial_state(loop, x0)
    y = loop.plant.measure(t, x, loop.disturbance(t))
    ref, _ = loop.reference.output(t, r, y)
    u, sig, rate = controller_output_and_rate(ctrl, t, z, y, ref)
    u2, sig2 = ctrl.output(t, z, y, ref)
    ua = loop.actuator(t, u)
    for a, b in zip(jax.tree_util.tree_leaves((u, sig, rate(ua))),
                    jax.tree_util.tree_leaves((u2, sig2, ctrl.derivative(t, z, y, ref, ua))),
                    strict=True):  # fmt: skip
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-12, atol=1e-12)
