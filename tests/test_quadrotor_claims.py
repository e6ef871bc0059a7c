"""Every claim of the quadrotor report can fail: on synthetic runs where it holds, its
``breaks`` flips the verdict (a mutation test); degenerate runs give a verdict, not a crash;
the report's sentences follow the verdicts."""

from __future__ import annotations

import functools

import numpy as np
import pytest
import xarray as xr

from fixedtime.report import quadrotor_claims as q
from fixedtime.report.claims import TrialRun, mutation_flips
from fixedtime.report.paper import Reproduction, render_text
from fixedtime.report.quadrotor import PAPER

T = np.round(np.arange(0.0, 20.0 + 1e-9, 0.01), 10)
STEPS = (0.0, 2.5, 13.0, 16.5)


def _ds(e: np.ndarray, d_hat=None, d_true=None, u=None) -> xr.Dataset:
    lead = ("trial",) if e.ndim == 3 else ()
    ds = xr.Dataset(
        {"e": ((*lead, "time", "e_component"), e)},
        coords={"time": T[: e.shape[-2]]},
    )
    n = T.size
    ds["d_hat_eta"] = (
        ("time", "d_hat_eta_component"),
        np.zeros((n, 3)) if d_hat is None else d_hat,
    )
    ds["d_true_eta"] = (
        ("time", "d_hat_eta_component"),
        np.zeros((n, 3)) if d_true is None else d_true,
    )
    u = np.c_[np.full(n, 8.0), 1e-3 * np.sin(T), np.zeros((n, 2))] if u is None else u
    ds["u"] = (("time", "u_component"), u)
    ds["exit_status"] = "completed"
    ds["stop_time"] = float(T[-1])
    return ds


def _tracking(fixed_point: bool) -> dict[str, TrialRun]:
    """Runs where every Sec. 4.3 claim holds."""
    after = T >= 10.0
    steps = STEPS if fixed_point else (0.0,)
    decay = np.zeros(T.size)
    for s in steps:
        decay = np.where(T >= s, 0.1 * np.exp(-3.0 * (T - s)), decay)
    values = {"failure_time": 10.0, **({"step_times": STEPS} if fixed_point else {})}
    runs = {}
    for c in q.ALL_CONTROLLERS:
        e = np.zeros((T.size, 4))
        e[:, 3] = 0.01  # yaw, unchanged by the failure
        if c in q.NFTBS2:
            e[:, 0] = decay + 1e-3
            e[after, 0] += (0.04 if fixed_point else 0.1) if c == "nftbs" else 0.0
            if c == "ftdob-nftbs":
                e[after, 0] = decay[after] + (0.005 if fixed_point else 0.01)
        else:
            e[:, 0] = 0.1
            e[after, 2] = 1.0 if fixed_point else 1.2
        d_true = np.zeros((T.size, 3))
        d_true[after, 2] = 5.0
        d_hat = d_true * (1 - np.exp(-np.clip(T - 10.0, 0, None) / 0.05))[:, None]
        runs[f"{'t4' if fixed_point else 't3'}/{c}"] = TrialRun(_ds(e, d_hat, d_true), values)
    return runs


def _table1() -> dict[str, TrialRun]:
    e = np.zeros((4, T.size, 4))
    for k, a in enumerate((0.04, 0.03, 0.02, 0.01)):
        e[k, :, 0] = a
        e[k, :, 3] = 0.02 if k == 3 else 0.01
    return {"table1": TrialRun(_ds(e), {})}


def _fig6() -> dict[str, TrialRun]:
    e = np.zeros((4, T.size, 4))
    for k, c in enumerate((-2.0, -1.0, 2.0, 3.0)):
        e[k, :, :3] = c * np.exp(-(np.log(50.0) / 1.6) * T)[:, None]
    return {"fig6": TrialRun(_ds(e), {})}


def _rates() -> dict[str, TrialRun]:
    """The discretisation runs the rate claim's note cites: forward Euler stops early, the
    filtering TD chatters."""
    out = {}
    for k in q.FORWARD_EULER:
        ds = _ds(np.zeros((T.size, 4)))
        out[k] = TrialRun(ds.assign(exit_status="non-finite state", stop_time=0.05), {})
    u = np.c_[np.full(T.size, 8.0), 0.3 * np.sin(2 * np.pi * 20 * T), np.zeros((T.size, 2))]
    out[q.FILTERING_TD] = TrialRun(_ds(np.zeros((T.size, 4)), u=u), {})
    return out


@functools.cache
def _cached() -> dict[str, TrialRun]:
    return {**_tracking(False), **_tracking(True), **_table1(), **_fig6(), **_rates()}


def _all_runs() -> dict[str, TrialRun]:
    return dict(_cached())


def _checks():
    return q.all_checks({})


@pytest.mark.parametrize("check", _checks(), ids=lambda c: c.claim[:70])
def test_every_claim_can_fail(check):
    runs = _all_runs()
    assert mutation_flips(check, runs) == (True, False), check.claim


def test_the_rules_follow_the_words():
    by = {c.claim: c for c in _checks()}
    tenth = by[
        "Table 3: FTDOB-NFTBS position error after the failure is nearly one tenth of NFTBS's"
    ]
    assert tenth.rule.holds(0.1) and not tenth.rule.holds(0.06) and not tenth.rule.holds(5.9e-6)
    z = "after the failure PID, FTPD and BC err along z by"
    around = by[f"Table 4: {z} around 1 m (vs matched baselines)"]
    assert around.rule.holds(0.9) and not around.rule.holds(1.84) and not around.rule.holds(0.6)
    exceed = by[f"Table 3: {z} more than 1 m (vs paper-style baselines)"]
    assert exceed.rule.holds(1.0003) and not exceed.rule.holds(0.953)
    assert sum("vs matched" in c for c in by) == sum("vs paper-style" in c for c in by) == 7


def test_degenerate_runs_give_a_verdict():
    runs = _all_runs()
    for tag in ("t3", "t4"):  # never settles, observer never recovers, diverged
        for c in q.NFTBS2:
            x = runs[f"{tag}/{c}"]
            e = np.full_like(x.dataset.e.values, 1.0)
            ds = x.dataset.assign(e=(x.dataset.e.dims, e), d_hat_eta=x.dataset.d_hat_eta * 0)
            runs[f"{tag}/{c}"] = TrialRun(ds.assign(exit_status="diverged"), x.values)
    decided = {c.claim: c.decide(runs) for c in _checks()}
    for name in (
        "Table 3: NFTBS and FTDOB-NFTBS errors converge to very small regions within 2 s",
        "Case 1: the FTDO quickly tracks the total disturbance incl. the failure",
        "The closed loop runs at the paper's 200 Hz with Table 2 gains",
    ):
        assert decided[name].holds is False and np.isnan(decided[name].ours)


NUMBERS = {  # what PAPER.derive gives on the real runs, for the prose
    "cmd_peak": 16.8,
    "thrust_limit": 30.0,
    "matched_gains": {"c1": 12.2, "c2": 26.5, "c1_r": 101.2, "c2_r": 121.5},
    "table1_ratio": 0.02,
    "steps": "0, 2.5, 13 and 16.5",
    "forward_exits": ["non-finite state", "non-finite state"],
    "forward_stops": True,
    "forward_stop_s": 0.095,
    "filtering_td_std": 12.7,
    "chatter_std": 0.05,
    "matched_saturate": True,
    "table4_nftbs_yaw_growth": 7.8e4,
}


def _prose(runs: dict[str, TrialRun]) -> str:
    claims = [c.decide(runs) for c in _checks()]
    r = Reproduction(PAPER, PAPER.templates, runs, claims, 0, numbers=dict(NUMBERS))
    return " ".join(render_text(PAPER, r).split())


def test_the_sentences_follow_the_verdicts():
    """The rate claim holds on the synthetic runs and the report calls the loop quiet; its
    ``breaks`` flips the verdict and the sentence with it (and the Table 4 ratio's)."""
    rate = next(c for c in _checks() if c.claim.startswith("The closed loop runs"))
    runs = _all_runs()
    assert rate.decide(runs).holds
    quiet = "(both ours) the loop is quiet, because"
    assert quiet in _prose(runs) and "the loop is not quiet" not in _prose(runs)
    broken = _prose(rate.breaks(runs))
    assert quiet not in broken and "(both ours) the loop is not quiet (std tau_1" in broken

    half = next(c for c in _checks() if c.claim.endswith("less than half of NFTBS's"))
    assert half.decide(runs).holds and "and still FTDOB-NFTBS's e_p3 is under half" in _prose(runs)
    assert "which is why FTDOB-NFTBS's e_p3 is not under half" in _prose(half.breaks(runs))
