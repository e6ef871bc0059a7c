"""The space manipulator paper's run measures in closed form: the estimate's settling and
exits, eq. (38)'s exponent regimes, and the sliding motion of eq. (42) on n joints."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from fixedtime.analysis import space_manipulator as A


def test_observer_times_first_entry_and_exits() -> None:
    t = np.linspace(0, 2, 201)
    f = np.ones((201, 7))
    err = np.where((t > 0.5) & (t < 0.7), 0.5, np.exp(-t / 0.02))[:, None] * np.ones(7)
    ds = xr.Dataset({"f_true": (("time", "c"), f), "f_hat": (("time", "c"), f - err)},
                    coords={"time": t})  # fmt: skip
    o = A.observer_times(ds)
    assert o["first"] == pytest.approx(0.05, abs=0.011)  # sqrt(7) e^(-t/0.02) <= 0.1 sqrt(7)
    assert len(o["exits"]) == 1 and o["exits"][0][0] == pytest.approx(0.51, abs=0.011)
    assert o["settle"] == pytest.approx(0.7, abs=0.011)


def test_reaching_regimes_closed_form() -> None:
    t = np.linspace(0, 1, 101)
    s = np.zeros((101, 7))
    s[:, :4] = np.where(t < 0.5, 0.9, 0.1)[:, None]  # ||s|| = 1.8 then 0.2; all |s_i| < 1
    ds = xr.Dataset({"s": (("time", "s_component"), s)}, coords={"time": t})
    r = A.reaching_regimes(ds)
    assert r["share_far_small"] == pytest.approx(0.5, abs=0.011)
    assert r["first_below_1"] == pytest.approx(0.5) and r["norm_s0"] == pytest.approx(1.8)


def test_sliding_time_one_joint_matches_the_scalar_field() -> None:
    """On one joint the vector field is Theorem 1's scalar field: the sliding time from
    0.5 rad stays within the printed one-joint t_s."""
    from fixedtime.controllers.space_dobftsmc import SurfaceGains

    g = SurfaceGains()
    t1 = A.sliding_time(g, np.r_[0.5, np.zeros(6)])
    assert 0 < t1 < g.sliding_bound()
    t7 = A.sliding_time(g, np.full(7, 0.5))
    assert t7 > t1  # the norm switch slows the 7-joint motion


def test_worst_sliding_time_is_the_slowest_start() -> None:
    """The worst of the eq. (44) starts is at least each start's own time, and its
    ||e1(0)|| is one of the starts'."""
    from fixedtime.controllers.space_dobftsmc import SurfaceGains

    g = SurfaceGains()
    worst, e0 = A.worst_sliding_time(g)
    starts = [np.full(7, x) for x in A.SLIDING_STARTS] + [np.r_[10.0, np.zeros(6)]]
    times = [A.sliding_time(g, s) for s in starts]
    assert worst == pytest.approx(max(times))
    assert e0 == pytest.approx(np.linalg.norm(starts[int(np.argmax(times))]))
    assert worst > g.sliding_bound()  # the printed one-joint t_s is no bound on 7 joints
