"""The arm report's claims as checks that can fail (fast: synthetic runs, no simulation).

Every check holds on synthetic runs built to satisfy the paper's words, and its ``breaks``
(a plausible violation) flips the verdict: a rule that cannot fail is caught here.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from fixedtime.controllers.switching_manifold import manifold
from fixedtime.plants.arm2 import gravity_vector, mass_matrix
from fixedtime.report import arm_admittance as arm
from fixedtime.report import arm_claims
from fixedtime.report.claims import TrialRun, mutation_flips, perturb
from fixedtime.scenarios.arm_admittance import (
    SPREAD_Q0_HALF_WIDTH,
    SPREAD_QR_HALF_WIDTH,
)
from fixedtime.scenarios.registry import get_scenario, prepare, resolve


def _ds(t: np.ndarray, **signals: np.ndarray) -> xr.Dataset:
    return xr.Dataset(
        {k: (("time", f"{k}_component"), np.asarray(v, float)) for k, v in signals.items()},
        coords={"time": t},
    )


def _values(name: str) -> dict:
    spec = arm.RUNS[name].spec
    return resolve(get_scenario(spec.scenario), spec.controller, dict(spec.overrides))


def _fig2(tau: float) -> np.ndarray:
    t = np.arange(0.0, 5.0 + 5e-4, 1e-3)
    return t, np.outer(np.exp(-t / tau), [-0.5, 0.2])


@pytest.fixture(scope="module")
def runs() -> dict[str, TrialRun]:
    """Synthetic runs on which every claim holds."""
    t, e_ns = _fig2(0.1)
    _, e_tsm = _fig2(0.2)
    u = np.zeros((len(t), 2))
    out = {
        "nsft": TrialRun(_ds(t, e=e_ns, u=u), _values("nsft")),
        "tsm": TrialRun(_ds(t, e=e_tsm, u=u), _values("tsm")),
        "tsm-fair": TrialRun(_ds(t, e=e_tsm, u=u), _values("tsm-fair")),
        # S reaches 1e-3 at 0.069 s (< the printed T1 = 0.077 s)
        "theorem": TrialRun(
            _ds(t, e=e_ns, s=np.outer(np.exp(-t / 0.01), [1.0, -1.0])), _values("theorem")
        ),
        "manifold": TrialRun(_ds(t, e=e_ns, s=np.zeros((len(t), 2))), _values("manifold")),
    }
    v = _values("inter")
    t = np.arange(0.0, 25.0 + 2.5e-3, 5e-3)
    q_des = np.outer(np.ones_like(t), [1.25, 1.25]) + np.outer(np.exp(-t), [-1.0, 0.7])
    bump = np.where((t >= 8) & (t < 16), 0.1 * (1 - np.exp(-(t - 8) / 0.5)), 0.0)
    after = np.where(t >= 16, 0.1 * np.exp(-(t - 16) / 0.5), 0.0)
    dev = np.outer(bump + after + 1e-3 * np.exp(-t), [1.0, 0.2])
    q = np.outer(np.ones_like(t), [0.6, 1.8])
    p = arm_claims.true_arm(v)
    M = np.stack([np.asarray(mass_matrix(p, qi)).reshape(4) for qi in q[:1]]).repeat(len(t), 0)
    G = np.stack([np.asarray(gravity_vector(p, qi)) for qi in q[:1]]).repeat(len(t), 0)
    u = np.where((t < 0.2)[:, None], 60.0, 10.0) * np.ones((len(t), 2))
    ds = _ds(
        t,
        q_des=q_des,
        q_ref=q_des + dev,
        q=q,
        e=np.outer(0.01 * np.exp(-t), [1.0, 1.0]),
        u=u,
        u_applied=np.clip(u, -50, 50),
        G_hat=G,
        M_hat=M,
        d=np.full((len(t), 2), 1e-3),
    )
    out["inter"] = TrialRun(ds, v)
    return out


def _checks() -> list:
    return arm_claims.all_checks({k: _values(k) for k in arm.RUNS})


@pytest.mark.parametrize("i", range(len(_checks())), ids=[c.claim for c in _checks()])
def test_every_check_holds_and_its_breaks_flips_it(runs, i):
    check = _checks()[i]
    assert check.breaks is not None
    assert mutation_flips(check, runs) == (True, False), check.claim


def test_spread_checks_are_the_comparisons_and_the_theorem():
    spread = {c.claim for c in _checks() if c.spread}
    assert all(set(c.needs) <= set(arm.PAPER.spread_runs) for c in _checks() if c.spread)
    assert any("faster" in c for c in spread) and any("T2" in c for c in spread)


def _sat(run: TrialRun, u: np.ndarray) -> TrialRun:
    return perturb(run, u=u, u_applied=np.clip(u, -50, 50))


def test_saturation_claim_decided_as_the_paper_says(runs):
    check = next(c for c in _checks() if "at the beginning" in c.claim)
    inter = runs["inter"]
    t = inter.dataset.time.values[:, None]
    cases = {
        "throughout": np.full((len(t), 2), 60.0),  # was an IndexError
        "never": np.full((len(t), 2), 10.0),
        "only 10-10.5 s": np.where((t >= 10) & (t <= 10.5), 60.0, 10.0) * np.ones((1, 2)),
        "again at 10 s": np.where((t < 0.2) | ((t >= 10) & (t <= 10.5)), 60.0, 10.0)
        * np.ones((1, 2)),
    }
    for name, u in cases.items():
        claim = check.decide({"inter": _sat(inter, u)})
        assert claim.holds is False, name
    assert check.decide({"inter": inter}).holds is True
    assert math.isnan(check.value({"inter": _sat(inter, cases["again at 10 s"])}))


def test_degenerate_runs_give_verdicts_not_errors(runs):
    """A run that never settles (NaN) does not hold; nothing raises."""
    never = {
        k: perturb(r, **{v: r.dataset[v].values * 0 + 1.0 for v in ("e", "s") if v in r.dataset})
        for k, r in runs.items()
    }
    for check in _checks():
        claim = check.decide({**runs, **{k: never[k] for k in check.needs if k != "inter"}})
        if not set(check.needs) <= {"inter"}:
            assert claim.holds is False, check.claim


def test_spread_sampler_is_around_the_paper_and_keeps_the_time_grid():
    scenario = get_scenario("arm-admittance/fig2")
    v = resolve(scenario, "nsft", {})
    draws = [scenario.spread(v, np.random.default_rng(i)) for i in range(200)]
    assert all(set(d) == {"q0", "q_r"} for d in draws)
    q0 = np.array([d["q0"] for d in draws]) - np.asarray(v["q0"])
    qr = np.array([d["q_r"] for d in draws]) - np.asarray(v["q_r"])
    assert np.abs(q0).max() <= SPREAD_Q0_HALF_WIDTH and np.abs(q0).max() > 0.4
    assert np.abs(qr).max() <= SPREAD_QR_HALF_WIDTH and np.abs(qr).max() > 0.08
    assert scenario.spread(v, np.random.default_rng(3)) == draws[3]  # seeded, reproducible


def test_start_on_manifold_puts_s_at_zero_with_e1_outside_theta():
    over = {"start_on_manifold": True, "torque_limit": float("inf")}
    _, _, v, exp = prepare("arm-admittance/fig2", "nsft", over)
    x0 = np.asarray(exp.x0)
    e0, edot0 = np.asarray(v["q_r"]) - x0[:2], -x0[2:]
    keys = ("theta", "rho", "alpha", "K1", "K2")
    s0 = manifold(e0, edot0, **{k: v[f"nsft.{k}"] for k in keys})
    assert np.abs(np.asarray(s0)).max() < 1e-12
    assert abs(e0[0]) > v["nsft.theta"]
    with pytest.raises(ValueError, match="start_on_manifold"):
        prepare("arm-admittance/fig2", "tsm", {"start_on_manifold": True})


def test_chattering_table_in_closed_form(runs):
    """A bang-bang torque at +-50 N m switching at 10 Hz after 1 s: 100 % at the limit,
    20 sign changes per second, TV = 100 N m per switch; a constant torque: all zero."""
    t = runs["tsm"].dataset.time.values
    bang = 50.0 * np.sign(np.sin(2 * np.pi * 10 * t + 0.1))[:, None] * np.ones((1, 2))
    got = {
        "nsft": perturb(
            runs["nsft"],
            u_applied=xr.DataArray(np.full((len(t), 2), 7.0), dims=("time", "u_component")),
        ),
        "tsm": perturb(runs["tsm"], u_applied=xr.DataArray(bang, dims=("time", "u_component"))),
    }
    table = arm.chattering_table(got, {"nsft": "NS", "tsm": "TSM"}).set_index("controller")
    assert table.loc["NS"].iloc[:3].tolist() == [0.0, 0.0, 0.0]
    assert table.loc["TSM", "time at the limit [%]"] == pytest.approx(100.0)
    assert table.loc["TSM", "sign changes of u [1/s]"] == pytest.approx(20.0, rel=0.01)
    tv = table.loc["TSM"].iloc[0]
    assert tv == pytest.approx(2 * 80 * 100.0, rel=0.01)  # 2 joints x 80 switches in 4 s


def _rendered(runs: dict[str, TrialRun], **changes: TrialRun) -> str:
    """The report's prose on the synthetic runs (``changes`` replace some), q_r starting at
    q_d in ``inter-desired``."""
    from types import SimpleNamespace

    from fixedtime.report.paper import Reproduction, render_text

    inter = changes.get("inter", runs["inter"])
    desired = perturb(inter, q_ref=inter.dataset.q_des.values)
    got = {**runs, "inter-desired": desired, **changes}
    u = xr.DataArray(np.zeros((len(runs["tsm"].dataset.time), 2)), dims=("time", "u_component"))
    for name in ("nsft", "tsm", "tsm-fair"):
        got[name] = perturb(got[name], u_applied=u)
    got = {
        k: SimpleNamespace(dataset=r.dataset, values=r.values, out_dir=k, wall_time_s=1.0)
        for k, r in got.items()
    }
    claims = [c.decide(got) for c in arm.PAPER.checks({k: r.values for k, r in got.items()})]
    r = Reproduction(arm.PAPER, Path("out"), got, claims, 0)
    r.numbers = arm.derive(r)
    return render_text(arm.PAPER, r)


def test_the_sensitivity_prose_follows_the_verdicts(runs):
    """The sentences on the start of q_r are chosen by the saturation claim's verdict on
    each start: flip it and the text says the other thing."""
    saturating = _rendered(runs)
    assert "and saturates the torque at the beginning, as the paper says." in saturating
    assert "One choice shows both remarks" in saturating
    inter = runs["inter"]
    never = _sat(inter, np.full((len(inter.dataset.time), 2), 10.0))
    assert (
        next(c for c in _checks() if "at the beginning" in c.claim).decide({"inter": never}).holds
        is False
    )
    quiet = _rendered(runs, inter=never)
    assert "so the torque never reaches the 50 N m limit" in quiet
    assert "No single choice shows both remarks" in quiet
    assert "and saturates the torque at the beginning, as the paper says." not in quiet
    assert "does not saturate the torque at the beginning either" in quiet
