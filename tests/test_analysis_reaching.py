"""The reduced UVMS loops of analysis/reaching.py against closed-form answers: with unit
exponents both are linear, x'' + a x' + b x = 0 with x(0) = x0, x'(0) = 0, and overdamped
(a^2 > 4 b) x decays monotonically, so it enters the band once, where the closed form
meets it (found by root bracketing)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from fixedtime.analysis.reaching import (
    entry_times,
    ftdo_estimation_settling,
    ismc_sliding_settling,
)

A, B = 3.0, 1.0  # x'' + 3 x' + x = 0: roots (-3 +- sqrt 5) / 2
X0 = (0.1, 1.0, 10.0)
BAND = 1e-3


def closed_form_entry(x0: float, a: float = A, b: float = B, band: float = BAND) -> float:
    """When x(t) = x0 (r1 e^(r2 t) - r2 e^(r1 t)) / (r1 - r2) first reaches ``band``."""
    r1, r2 = (-a + np.sqrt(a * a - 4 * b)) / 2, (-a - np.sqrt(a * a - 4 * b)) / 2

    def x(t: float) -> float:
        return x0 * (r1 * np.exp(r2 * t) - r2 * np.exp(r1 * t)) / (r1 - r2) - band

    return brentq(x, 0.0, 100.0, xtol=1e-12)


def test_entry_times_is_the_last_entry_for_good():
    t = np.arange(6.0)
    ok = np.array([[0, 1, 1], [1, 1, 0], [0, 1, 0], [1, 1, 0], [1, 1, 0], [1, 1, 0]], bool)
    ok[-1, 2] = False
    got = entry_times(ok, t)
    assert got[0] == 3.0 and got[1] == 0.0 and np.isnan(got[2])


def test_sliding_phase_matches_the_closed_form():
    """alpha = mu = 1 and s(0) = 0: s stays 0, so e1'' = -beta1 e1 - beta2 e1'."""
    dt = 1e-3
    got = ismc_sliding_settling(
        X0, beta1=B, beta2=A, k1=1.0, k2=1.0, k3=1.0, alpha1=1.0, alpha2=1.0,
        mu1=0.5, mu2=1.5, band=BAND, t_final=40.0, dt=dt,
    )  # fmt: skip
    want = [closed_form_entry(x) for x in X0]
    np.testing.assert_allclose(got, want, atol=dt)  # one step of the grid
    assert got[2] - got[1] == pytest.approx(np.log(10.0) / (-(-A + np.sqrt(5.0)) / 2), abs=3 * dt)


def test_estimation_phase_matches_the_closed_form_and_a_short_horizon_is_nan():
    """gamma = 1, no disturbance: eps2'' = -(kappa1 + kappa2) eps2' - (kappa3 + kappa4
    + kappa_cross) eps2, from eps2(0) = -eps0, eps2'(0) = 0."""
    dt = 1e-3
    gains = dict(kappa1=1.0, kappa2=2.0, kappa3=0.25, kappa4=0.5, kappa_cross=0.25)
    kw = dict(gains, gamma1=1.0, gamma2=1.0, amplitude=0.0, frequency=1.0, phase=0.0)
    got = ftdo_estimation_settling(X0, band=BAND, t_final=40.0, dt=dt, **kw)
    np.testing.assert_allclose(got, [closed_form_entry(x) for x in X0], atol=dt)
    short = ftdo_estimation_settling(X0, band=BAND, t_final=5.0, dt=dt, **kw)
    assert np.isnan(short).all()  # not yet settled: entries after 5 s
