"""Claims over the claims distribution: same draws across controllers, resumable, exact."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fixedtime.report.claims import Check, at_most, perturb
from fixedtime.report.spread import RunSpec, decide_over, spread_trials
from fixedtime.scenarios.registry import SCENARIOS, get_scenario, register_scenario

SHORT = {"t_final": 0.3, "output_dt": 1e-2}


@pytest.fixture(scope="module")
def spread_id():
    base = get_scenario("arm-admittance/fig2")

    def spread(values, rng):
        return {"q0": tuple(float(x) for x in np.asarray(values["q0"]) + rng.uniform(-0.2, 0.2, 2))}

    sid = "test/fig2-spread"
    register_scenario(dataclasses.replace(base, id=sid, spread=spread))
    yield sid
    SCENARIOS.pop(sid)


def _final_error(runs) -> float:
    return float(np.abs(runs["nsft"].dataset.e.values[-1]).max())


def test_same_draw_for_every_controller_and_bit_for_bit(tmp_path, spread_id):
    specs = {
        "nsft": RunSpec(spread_id, "nsft", SHORT),
        "tsm": RunSpec(spread_id, "tsm", SHORT),
    }
    trials = spread_trials(specs, 3, tmp_path / "a", seed=7)
    assert len(trials) == 3
    q0 = [tuple(t["nsft"].values["q0"]) for t in trials]
    assert len(set(q0)) == 3  # a distribution, not one point
    for t, q in zip(trials, q0, strict=True):
        assert tuple(t["tsm"].values["q0"]) == q  # same draw for both controllers
        np.testing.assert_array_equal(t["nsft"].dataset.q.values[0], q)  # the trial ran from it
    again = spread_trials(specs, 3, tmp_path / "b", seed=7)
    for a, b in zip(trials, again, strict=True):
        np.testing.assert_array_equal(a["nsft"].dataset.e.values, b["nsft"].dataset.e.values)
    other = spread_trials(specs, 3, tmp_path / "c", seed=8)
    assert tuple(other[0]["nsft"].values["q0"]) != q0[0]


def test_decide_over_adds_fractions_only_to_spread_checks(tmp_path, spread_id):
    specs = {"nsft": RunSpec(spread_id, "nsft", SHORT)}

    def grow(runs):
        return {"nsft": perturb(runs["nsft"], e=runs["nsft"].dataset.e.values * 1e9)}

    loose = Check(
        claim="small",
        source="s",
        measure=_final_error,
        rule=at_most(10.0),
        needs=("nsft",),
        breaks=grow,
        spread=True,
    )
    tight = Check(
        claim="tiny",
        source="s",
        measure=_final_error,
        rule=at_most(1e-12),
        needs=("nsft",),
        breaks=grow,
        spread=True,
    )
    local = Check(
        claim="local",
        source="s",
        measure=_final_error,
        rule=at_most(10.0),
        needs=("nsft",),
        breaks=grow,
    )
    trials = spread_trials(specs, 4, tmp_path / "t", seed=1)
    claims = [c.decide(trials[0]) for c in (loose, tight, local)]
    out = decide_over([loose, tight, local], claims, specs, 4, tmp_path / "t", seed=1)
    assert (out[0].fraction, out[0].trials) == (1.0, 4)
    assert out[1].fraction == 0.0 and out[1].ci[0] == 0.0
    assert out[2].fraction is None
    assert decide_over([loose], claims[:1], specs, 0, tmp_path / "t")[0].fraction is None
