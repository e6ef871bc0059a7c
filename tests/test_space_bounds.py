"""DOBFTSMC's settling-time bounds for n joints, and where eq. (38) uses the far exponent."""

from __future__ import annotations

import numpy as np
import pytest

import fixedtime  # noqa: F401  (float64)
from fixedtime import bounds as ft
from fixedtime.controllers.space_dobftsmc import (
    DOBFTSMC,
    ReachingGains,
    SurfaceGains,
    reaching_exponent_regimes,
)
from fixedtime.observers.predefined_time_observer import PredefinedTimeDOB


def test_bounds_printed_one_joint_vs_corrected_seven_joints():
    b = DOBFTSMC().bounds()  # the Sec. 4 7-joint model
    assert b["n"] == 7
    assert b["T_s_printed_one_joint"] == pytest.approx(4.725, abs=1e-3)  # the old "4.73 s"
    assert b["t_s_printed_one_joint"] == pytest.approx(ft.SmSliding().bound())
    assert b["T_r_printed_one_joint"] == pytest.approx(ft.SmReaching().bound())
    assert b["t_s"] == pytest.approx(ft.SmSliding(n=7).corrected_bound())
    assert b["T_r"] == pytest.approx(ft.SmReaching(n=7).corrected_bound())
    assert b["T_s"] == pytest.approx(b["T_d"] + b["T_r"] + b["t_s"])
    assert b["T_s"] > 2 * b["T_s_printed_one_joint"]


def test_bounds_one_joint_are_the_printed_ones():
    class One:
        n_joints = 1

    c = DOBFTSMC(observer=PredefinedTimeDOB(z_d0=(0.1,)), model=One())
    b = c.bounds()
    assert b["t_s"] == b["t_s_printed_one_joint"] and b["T_r"] == b["T_r_printed_one_joint"]
    assert SurfaceGains().sliding_bound(1) == ft.SmSliding().bound()
    assert ReachingGains().reaching_bound(3) == ft.SmReaching(n=3).corrected_bound()


def test_reaching_exponent_regimes():
    s = np.array(
        [
            [0.9, 0.9, 0.0],  # ||s|| = 1.27 > 1, every |s_i| < 1: far exponent on small ones
            [2.0, 0.1, 0.1],  # far, two of three small
            [3.0, 3.0, 3.0],  # far, none small
            [0.5, 0.1, 0.1],  # near
        ]
    )
    r = reaching_exponent_regimes(s)
    assert r == pytest.approx(
        {"far": 0.75, "far_with_small": 0.5, "near": 0.25, "far_small_components": 5 / 9}
    )
    assert reaching_exponent_regimes(np.zeros((5, 7)))["far"] == 0.0
