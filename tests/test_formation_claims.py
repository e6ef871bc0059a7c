"""The formation report's claims (report/formation_claims.py) on synthetic runs: each holds
where it should and flips under its ``breaks``; the tables read follower-shaped runs; the
prose follows the verdicts. Fast: no closed-loop simulation (the real runs are in
tests/test_reproduce_formation.py, slow)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from fixedtime.plants.spacecraft import tetrahedron_offsets
from fixedtime.report import formation as rep
from fixedtime.report import formation_claims as fc
from fixedtime.report.claims import TrialRun, mutation_flips
from fixedtime.report.paper import Reproduction, render_text
from fixedtime.report.registry import PAPERS
from fixedtime.report.reproduce import REPRODUCTIONS

T = np.round(np.arange(0.0, 150.0 + 1e-9, 0.5), 10)
N = 4


def _synthetic(batch: int | None = None) -> xr.Dataset:
    """A run that meets every claim: attitude into 2e-3 deg by 24 s with a 8.6e-4 deg
    floor, rates into 4e-4 deg/s by 20 s, positions into 1 mm by ~84 s, S4 the least
    accurate and with the largest initial error, inputs inside the limits."""
    e = np.exp(-T / 2.5)[:, None, None]
    att = 0.5 * e + 1.5e-5  # rad
    rate = 0.01 * e + 3e-6  # rad/s
    floor = np.array([5e-5, 5e-5, 5e-5, 1e-4])[None, :, None]
    pos = 2.0 * np.exp(-T / 11.0)[:, None, None] + floor  # m
    eta = np.concatenate(
        [np.broadcast_to(att, (len(T), N, 3)), np.broadcast_to(pos, (len(T), N, 3))], -1
    )
    V = np.concatenate(
        [np.broadcast_to(rate, (len(T), N, 3)), np.broadcast_to(1e-3 * pos, (len(T), N, 3))], -1
    )
    off = np.asarray(tetrahedron_offsets())
    err = np.array([1.0, 1.0, 1.0, 3.0])[:, None] * np.array([1.0, 0.0, 0.0])
    rel = np.broadcast_to(off + err, (len(T), N, 3))
    wrench = np.full((len(T), N, 3), 0.4)
    six, xyz = ["a1", "a2", "a3", "l1", "l2", "l3"], ["x", "y", "z"]
    data = {
        "eta": (("time", "follower", "eta_component"), eta, six),
        "V_rel": (("time", "follower", "V_rel_component"), V, six),
        "S": (("time", "follower", "S_component"), eta + V, six),
        "relative_position": (("time", "follower", "relative_position_component"), rel, xyz),
        "torque": (("time", "follower", "torque_component"), wrench, xyz),
        "force": (("time", "follower", "force_component"), 10 * wrench, xyz),
        "torque_cmd": (("time", "follower", "torque_cmd_component"), 5 * wrench, xyz),
        "force_cmd": (("time", "follower", "force_cmd_component"), 50 * wrench, xyz),
    }
    ds = xr.Dataset(
        {k: xr.DataArray(v, dims=d, coords={d[-1]: c}) for k, (d, v, c) in data.items()},
        coords={"time": T, "follower": np.arange(1, N + 1)},
    )
    ds["lambda"] = (("time", "follower"), np.ones((len(T), N)))
    ds["W_norm"] = (("time", "follower"), np.full((len(T), N), 0.1))
    ds["exit_status"] = ((), "completed")
    if batch:
        ds = xr.concat([ds] * batch, dim="trial")
        ds = ds.assign_coords(
            trial=np.arange(batch), trial_label=("trial", list(rep.VARIANT_NAMES)[:batch])
        )
    return ds


VALUES = {"apex_height": "printed"}


def _prose(r: Reproduction) -> str:
    """The rendered template with its lines joined as the report's paragraphs join them."""
    return " ".join(render_text(rep.PAPER, r).split())


def _reproduction(runs: dict, path) -> Reproduction:
    """The reproduction of the paper on ``runs``: its claims decided, its numbers derived."""
    claims = [c.decide(runs) for c in fc.checks()]
    r = Reproduction(rep.PAPER, path, runs, claims, claims_trials=0)
    r.numbers = dict(rep.derive(r))
    return r


def test_registered_for_reproduce():
    assert REPRODUCTIONS["formation"] == "fixedtime.report.formation"
    assert PAPERS["formation"] is rep.PAPER
    assert rep.PAPER.n_runs(claims_trials=0) == 5 and rep.PAPER.n_runs(claims_trials=2) == 6


@pytest.mark.parametrize("check", fc.checks(), ids=lambda c: c.claim[:50])
def test_every_check_holds_on_the_synthetic_run_and_flips_under_its_breaks(check):
    runs = {"figs": TrialRun(_synthetic(), VALUES)}
    assert mutation_flips(check, runs) == (True, False), check.claim
    claim = check.decide(runs)
    assert claim.holds and claim.rule


def test_claims_read_the_paper_numbers():
    runs = {"figs": TrialRun(_synthetic(), VALUES)}
    by = {c.claim: c.value(runs) for c in fc.checks()}
    assert set(by) == set(fc.CLAIMS.values())
    assert 23.0 <= by[fc.CLAIMS["att_within"]] <= 25.0
    assert 80.0 <= by[fc.CLAIMS["pos_within"]] <= 86.0
    assert by[fc.CLAIMS["s4_least"]] == pytest.approx(1.577, rel=1e-3)


def test_tables_read_follower_shaped_runs(tmp_path):
    runs = {
        "figs": TrialRun(_synthetic(), VALUES),
        "ablation": TrialRun(_synthetic(batch=3), VALUES),
        "montecarlo": TrialRun(_synthetic(batch=2), VALUES),
    }
    r = _reproduction(runs, tmp_path)
    fol = rep.followers_table(r)
    assert list(fol.follower) == ["S1", "S2", "S3", "S4"]
    np.testing.assert_allclose(fol["norm(R(0) - R_f) [m]"], [1, 1, 1, 3])
    th = rep.theorem3_table(r)
    assert len(th) == 4 and (th["max norm(S_i) after 30 s"] > 0).all()
    assert rep.bounds_table(r).bound.str.contains("Theorem 3").all()
    abl = rep.ablation_table(r)
    assert list(abl.variant) == [rep.VARIANT_NAMES[k] for k in list(rep.VARIANT_NAMES)[:3]]
    mc = rep.montecarlo_table(r)
    assert (mc.trials == 2).all()
    assert mc.set_index("quantity").loc["share completed", "mean"] == 1.0


def test_the_prose_follows_the_verdicts(tmp_path):
    """The sentence on the 30 s timeline is chosen by its claims: the same template says
    "within" on a run that meets it and "not both within" once ``breaks`` violates it."""
    runs = {"figs": TrialRun(_synthetic(), VALUES)}
    check = next(c for c in fc.checks() if c.claim == fc.CLAIMS["att_within"])
    held = _prose(_reproduction(runs, tmp_path))
    assert "s on, within the 30 s the paper states." in held
    assert "inside both bounds of Sec. 4" in held
    broken = _reproduction(dict(check.breaks(runs)), tmp_path)
    assert broken.by_claim[check.claim].holds is False
    text = _prose(broken)
    assert "not both within the 30 s the paper states." in text
    assert "s on, within the 30 s the paper states." not in text
    steady = next(c for c in fc.checks() if c.claim == fc.CLAIMS["att_steady"])
    scaled = _prose(_reproduction(dict(steady.breaks(runs)), tmp_path))
    assert "not inside both bounds of Sec. 4" in scaled


def test_the_delay_sentence_follows_the_margins(tmp_path):
    r = _reproduction({"figs": TrialRun(_synthetic(), VALUES)}, tmp_path)
    assert "gains break it (the notes' reading); per block it holds." in _prose(r)
    r.numbers["delay"] = {k: abs(v) for k, v in r.numbers["delay"].items()}
    assert "gains meet it" in _prose(r)
