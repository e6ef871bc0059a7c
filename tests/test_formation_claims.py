"""The formation report's claims (report/formation.py) on synthetic runs: each holds where
it should and flips under its ``breaks``; the tables read follower-shaped runs. Fast: no
closed-loop simulation (the real runs are in tests/test_reproduce_formation.py, slow)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from fixedtime.plants.spacecraft import tetrahedron_offsets
from fixedtime.report import formation as rep
from fixedtime.report.claims import TrialRun, mutation_flips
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


def test_registered_for_reproduce():
    assert REPRODUCTIONS["formation"] == "fixedtime.report.formation"


@pytest.mark.parametrize("check", rep.checks(), ids=lambda c: c.claim[:50])
def test_every_check_holds_on_the_synthetic_run_and_flips_under_its_breaks(check):
    runs = {"figs": TrialRun(_synthetic(), VALUES)}
    assert mutation_flips(check, runs) == (True, False), check.claim
    claim = check.decide(runs)
    assert claim.holds and claim.rule


def test_claims_read_the_paper_numbers():
    runs = {"figs": TrialRun(_synthetic(), VALUES)}
    by = {c.claim: c.value(runs) for c in rep.checks()}
    att = by[f"Attitude errors fall below {rep.ATT_TOL:g} deg within {rep.ATT_BY:g} s"]
    assert 23.0 <= att <= 25.0
    pos = by[f"Position errors converge within {rep.POS_BY:g} s"]
    assert 80.0 <= pos <= 86.0
    assert by["S4 is the least accurate in position (steady state)"] == pytest.approx(
        1.577, rel=1e-3
    )


def test_tables_read_follower_shaped_runs():
    run = TrialRun(_synthetic(), VALUES)
    fol = rep.followers_frame(run)
    assert list(fol.follower) == ["S1", "S2", "S3", "S4"]
    np.testing.assert_allclose(fol["norm(R(0) - R_f) [m]"], [1, 1, 1, 3])
    th = rep.theorem3_frame(run)
    assert len(th) == 4 and (th["max norm(S_i) after 30 s"] > 0).all()
    abl = rep.ablation_frame(TrialRun(_synthetic(batch=3), VALUES))
    assert list(abl.variant) == [rep.VARIANT_NAMES[k] for k in list(rep.VARIANT_NAMES)[:3]]
    mc = rep.montecarlo_frame(_synthetic(batch=2))
    assert (mc.trials == 2).all()


def test_delay_condition_fails_over_the_whole_matrices_and_holds_per_block():
    c = rep.delay_condition()
    # lmin(k_ij) = 4, lmax(k_j1) = 5: 16 (0.9) - 25 < 0; blocks 16 (0.9) - 4, 100 (0.9) - 25
    assert c["whole matrices"] == pytest.approx(16 * 0.9 - 25)
    assert c["attitude block"] > 0 and c["translation block"] > 0
