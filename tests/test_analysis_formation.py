"""The formation paper's measures of Theorems 2-3 (analysis/formation.py): the delay
condition's margins and the residual sets' statistics along a run."""

from __future__ import annotations

import numpy as np
import pytest

from fixedtime.analysis.formation import delay_margins, residual_set_stats
from fixedtime.controllers.formation_nftsm import NftsmGains


def test_delay_condition_fails_over_the_whole_matrices_and_holds_per_block():
    g = NftsmGains()
    c = delay_margins(g.k_ij, g.k_j1, t_dot=0.1)
    # lmin(k_ij) = 4, lmax(k_j1) = 5: 16 (0.9) - 25 < 0; blocks 16 (0.9) - 4, 100 (0.9) - 25
    assert c["whole matrices"] == pytest.approx(16 * 0.9 - 25)
    assert c["attitude block"] == pytest.approx(16 * 0.9 - 4)
    assert c["translation block"] == pytest.approx(100 * 0.9 - 25)


def test_delay_margin_shrinks_with_the_delay_rate_and_turns_negative():
    k = np.full(6, 2.0)
    assert delay_margins(k, np.ones(6), t_dot=0.0)["whole matrices"] == pytest.approx(3.0)
    assert delay_margins(k, np.ones(6), t_dot=0.9)["whole matrices"] < 0


def test_residual_set_stats_read_only_the_samples_from_t_start():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    S = np.array([[9.0, 1.0, 3.0, 2.0], [9.0, 0.5, 0.5, 0.5]])
    delta = np.array([[0.0, 2.0, 2.0, np.inf], [0.0, 1.0, 1.0, 1.0]])
    eta = np.zeros((2, 4, 6))
    eta[0, 0, 0], eta[0, 2, 4] = 50.0, -0.25
    bound = np.broadcast_to(delta[..., None], (2, 4, 6))
    s = residual_set_stats(t, S, delta, bound, eta, t_start=1.0)
    np.testing.assert_allclose(s["max_S"], [3.0, 0.5])
    np.testing.assert_allclose(s["share_inside"], [2 / 3, 1.0])
    np.testing.assert_allclose(s["share_infinite"], [1 / 3, 0.0])
    np.testing.assert_allclose(s["min_delta"], [2.0, 1.0])
    np.testing.assert_allclose(s["median_delta"], [2.0, 1.0])
    np.testing.assert_allclose(s["median_eta_bound"], [2.0, 1.0])
    np.testing.assert_allclose(s["max_eta"], [0.25, 0.0])  # the 50 at t = 0 is before t_start
