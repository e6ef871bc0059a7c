"""UVMS report claims (report/uvms_claims.py) on synthetic runs: each holds where it should,
and flips under its ``breaks``, and the report's sentences follow the verdicts; the
reaching-phase bounds; the sliding sweep; the scenarios' samplers and truth. Fast: no
closed-loop simulation of the full plant."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from fixedtime.bounds import SYSTEMS, UvmsReaching
from fixedtime.core.validate import ParameterError
from fixedtime.report import uvms as rep
from fixedtime.report import uvms_claims as uc
from fixedtime.report.claims import TrialRun, mutation_flips
from fixedtime.scenarios import uvms as sc
from fixedtime.scenarios.registry import get_scenario, prepare, resolve

T = np.round(np.arange(0.0, 20.0 + 1e-9, 0.01), 10)
VALUES = resolve(get_scenario("uvms/ics"), "ftdo-ismc")


def _ds(**vars_: np.ndarray) -> xr.Dataset:
    return xr.Dataset(
        {k: (("time", f"{k}_component"), v) for k, v in vars_.items()}, coords={"time": T}
    )


def _transient(a: float, t_end: float) -> np.ndarray:
    """a (1 - t/t_end)^2 up to t_end, 0 after, on all six channels."""
    base = a * np.clip(1 - T / t_end, 0, None) ** 2
    return np.repeat(base[:, None], 6, axis=1)


def _ic_run() -> TrialRun:
    d = np.stack([np.sin(0.3 * T + k) + 1.5 for k in range(6)], axis=1)
    z2 = np.where(T[:, None] >= 0.2, d, 0.0)
    ds = _ds(
        e=_transient(1.0, 4.5),
        e_dot=_transient(0.5, 4.5),
        s=_transient(0.5, 0.4),
        z2=z2,
        d_lumped=d,
    )
    return TrialRun(ds, VALUES)


def _t3_run(a: float) -> TrialRun:
    e = np.repeat((a * np.exp(-T))[:, None], 6, axis=1)
    return TrialRun(_ds(e=e, u=e), VALUES)


def _sweep_run(settle: float = 3.0, reach: float = 1.0, obs: float = 1.5) -> TrialRun:
    xs, xr_, xo = np.asarray(uc.SWEEP), np.logspace(-6, 6, 13), np.asarray(uc.OBS_SWEEP)
    ds = xr.Dataset(
        {
            "settle": ("settle_x0", np.full(len(xs), settle)),
            "reach": ("reach_x0", np.full(13, reach)),
            "obs": ("obs_x0", np.full(len(xo), obs)),
        },
        coords={"settle_x0": xs, "reach_x0": xr_, "obs_x0": xo},
    )
    return TrialRun(ds, VALUES)


def _runs() -> dict[str, TrialRun]:
    runs: dict[str, TrialRun] = {n: _ic_run() for n in uc.IC_NAMES}
    for c, a in (("ftdo-ismc", 0.1), ("ntsmc", 0.2), ("bsmc", 0.3)):
        runs[f"t3-{c}"] = _t3_run(a)
    runs["t3-ntsmc-sign"], runs["t3-bsmc-sign"] = _t3_run(0.25), _t3_run(0.35)
    runs["sweep"] = _sweep_run()
    return runs


CHECKS = uc.checks({"ics": VALUES})


def test_every_claim_has_a_breaks_and_the_names_are_unique():
    assert len(CHECKS) >= 12
    assert len({c.claim for c in CHECKS}) == len(CHECKS)
    assert all(c.breaks is not None for c in CHECKS)


@pytest.mark.parametrize("check", CHECKS, ids=[c.claim[:60] for c in CHECKS])
def test_every_check_holds_on_good_runs_and_flips_under_its_breaks(check):
    assert mutation_flips(check, _runs()) == (True, False), check.claim


def test_rules_follow_the_words():
    by = {c.claim: c for c in CHECKS}
    conv = by["e1 and e2 converge to a small neighbourhood of zero within about 4.5 s (band 0.01)"]
    assert conv.rule.holds(4.5) and conv.rule.holds(3.5) and conv.rule.holds(5.5)
    assert not conv.rule.holds(3.0) and not conv.rule.holds(6.0)  # two-sided
    spread = by["The convergence time is nearly identical for the three initial states"]
    assert spread.rule.holds(0.25) and not spread.rule.holds(0.26)


TOTAL = "Total time (theorem, L83, L101): the settling of e1 is bounded independently of e1(0)"


@pytest.mark.parametrize("broken", [False, True])
def test_the_fixed_time_sentence_follows_the_total_time_verdict(tmp_path, broken):
    """The report says the total time is NOT fixed-time exactly when that claim fails:
    the synthetic sweep is flat (holds), its ``breaks`` makes e1's settling grow."""
    from fixedtime.report.paper import Reproduction, render_text

    runs = _runs()
    total = next(c for c in CHECKS if c.claim == TOTAL)
    if broken:
        runs = {**runs, **total.breaks(runs)}
    claims = [c.decide(runs) for c in CHECKS]
    r = Reproduction(rep.PAPER, tmp_path, runs, claims, claims_trials=0)
    r.numbers = rep.numbers(r)
    text = " ".join(render_text(rep.PAPER, r).split())
    assert r.by_claim[TOTAL].holds is not broken
    assert ("So the total time is NOT fixed-time" in text) is broken
    assert ("So the total time is fixed-time over the sweep" in text) is not broken
    assert "ITAE/IAE = 5.99, 6.03, 6.03 s: they imply a leftover error" in text
    assert "the time saturates (fixed-time behaviour), but above the 1 s of L137" in text


def test_degenerate_runs_do_not_hold():
    runs = _runs()
    bad = dict(runs)
    bad["ic1"] = TrialRun(runs["ic1"].dataset.assign(e=runs["ic1"].dataset.e + 1.0), VALUES)
    conv = CHECKS[0]
    assert math.isnan(conv.value(bad)) and not conv.decide(bad).holds


def test_nearly_identical_fails_for_the_notes_times():
    """1.3 / 3.1 / 3.8 s (notes Sec. 7.3) is not 'nearly identical' under the stated rule."""
    ts = np.array([1.33, 3.07, 3.76])
    assert (ts.max() - ts.min()) / ts.mean() > uc.SPREAD_TOL


# ----------------------------------------------------------------------------- bounds
def test_reaching_bounds_printed_corrected_and_exact():
    s = UvmsReaching()
    assert s.bound() == pytest.approx(10 / (2**0.9 * 3) + 10 / (2**1.1 * 3), rel=1e-12)
    assert s.bound() == pytest.approx(3.341, abs=1e-3)
    assert s.corrected_bound() == pytest.approx(3.646, abs=1e-3)
    assert s.exact_supremum() == pytest.approx(1.503, abs=1e-3)
    assert UvmsReaching(k1=0.0).exact_supremum() == pytest.approx(5 * math.pi / 6, rel=1e-6)
    assert UvmsReaching(n=1).corrected_bound() == pytest.approx(s.bound(), rel=1e-12)
    assert "uvms-reaching" in SYSTEMS


def test_reaching_bound_verified_by_simulation_in_r6():
    from fixedtime.analysis.settling import verify_bound

    res = verify_bound(UvmsReaching(), np.logspace(-4, 4, 5))
    assert res["holds"] and res["corrected_holds"]
    assert res["max_settling_time"] <= res["exact_supremum"] == UvmsReaching().exact_supremum()
    assert res["max_settling_time"] >= 0.8 * res["exact_supremum"]  # 1.28 s from |s(0)| = 1e4
    one = verify_bound(UvmsReaching(n=1), np.logspace(-4, 4, 5), method="quadrature")
    assert one["max_settling_time"] == pytest.approx(res["max_settling_time"], rel=1e-6)


@pytest.mark.parametrize("kw", [{"mu2": 1.0}, {"mu1": 1.0}, {"k2": 0.0}, {"k1": -1.0}, {"n": 0}])
def test_reaching_refuses_bad_parameters(kw):
    with pytest.raises(ParameterError):
        UvmsReaching(**kw)


def test_sliding_sweep_matches_the_notes_and_grows():
    """Notes Sec. 4.4 (x axis, e2(0) = 0, 1 cm): 1.28 s from 0.2 m, 3.05 s from 1 m."""
    t = rep.sliding_sweep(VALUES, (0.2, 1.0), band=1e-2, t_final=6.0)
    np.testing.assert_allclose(t, [1.28, 3.05], atol=0.02)
    big = rep.sliding_sweep(VALUES, (1.0, 100.0), band=1e-3, t_final=20.0)
    assert big[1] > 3 * big[0]  # finite-time, not fixed-time


def test_observer_sweep_is_fixed_time_but_not_within_one_second():
    """Notes Sec. 3 (cross-check): bounded at about 1.6 s over huge initial errors. Ours,
    eps2(0) on the x channel: the time saturates over the top two decades, exceeds the
    1 s of L137 only for large errors, and a smaller kappa4 (sign term below sup |d'| = 1)
    no longer settles."""
    t = rep.observer_sweep(VALUES)
    e = np.asarray(uc.OBS_SWEEP)
    hi = e >= e.max() / 100.0
    assert np.polyfit(np.log(e[hi]), np.log(t[hi]), 1)[0] < 0.05
    assert 1.2 < np.nanmax(t) < 2.0
    assert np.all(t[e <= 1.0] < 1.0) and t[0] == 0.0
    weak = dict(VALUES, **{"ftdo-ismc.kappa4": (0.5,) * 6})
    assert np.isnan(rep.observer_sweep(weak, (1.0,), t_final=3.0)[0])


# ----------------------------------------------------------------------------- scenarios
def test_sample_draws_the_table1_scales_and_phases():
    v = resolve(get_scenario("uvms/montecarlo"), "ftdo-ismc")
    draw = get_scenario("uvms/montecarlo").sample(v, np.random.default_rng(3))
    for k in ("mass_scale", "added_mass_scale", "linear_damping_scale", "quadratic_damping_scale"):
        assert all(0.8 <= x <= 1.2 for x in draw[k]), k
    assert "inertia_scale" not in draw and len(draw["d_phase"]) == 6
    v2 = {**v, **draw}
    true, nom = sc.true_params(v2), sc.nominal_params(v2)
    assert true.m_vehicle != nom.m_vehicle and nom.m_vehicle == 50.0
    _, _, _, exp = prepare("uvms/montecarlo", "ftdo-ismc", draw)
    assert exp.loop.controller.model == nom  # the controller keeps the nominal model


def test_initial_states_are_the_notes_ics_and_spread_keeps_signs():
    v = resolve(get_scenario("uvms/ics"), "ftdo-ismc")
    _, _, _, exp = prepare("uvms/ics", "ftdo-ismc")
    assert exp.batched and exp.trial_labels == ("IC1", "IC2", "IC3")
    eta0, _ = sc.initial_task_state(v, 2)
    np.testing.assert_allclose(eta0, sc.IC_ETA0[2])
    draw = get_scenario("uvms/ics").spread(v, np.random.default_rng(0))
    e0 = np.asarray(sc.IC_ETA0[2]) - np.asarray(sc.reference(v).trajectory(0.0).eta)
    e1, _ = sc.initial_task_state({**v, **draw}, 2)
    e1 = e1 - np.asarray(sc.reference(v).trajectory(0.0).eta)
    assert np.all(np.sign(e1) == np.sign(e0))
    assert np.all(np.abs(e1) <= 1.2 * np.abs(e0) + 1e-12)


def test_lumped_disturbance_includes_the_model_mismatch():
    v = resolve(get_scenario("uvms/table3"), "ftdo-ismc")
    n = 5
    ds = xr.Dataset(
        {
            "q": (("time", "q_component"), np.tile([0.0, 0, 0, 0.3, 0.2, -0.1], (n, 1))),
            "nu": (("time", "nu_component"), np.tile([0.5, 0.1, 0, 0.1, 0.05, 0], (n, 1))),
            "tau": (("time", "tau_component"), np.tile([10.0, 5, 0, 1, 0.5, 0.1], (n, 1))),
            "d": (("time", "d_component"), np.zeros((n, 6))),
        },
        coords={"time": np.arange(n) * 0.1, "d_component": list("xyzabc")},
    )
    exact = sc.with_lumped_disturbance(ds, v)
    np.testing.assert_allclose(exact.d_lumped.values, 0.0, atol=1e-12)
    off = sc.with_lumped_disturbance(ds, {**v, "mass_scale": (1.2, 1.0, 1.0)})
    assert np.abs(off.d_lumped.values).max() > 1e-3


def test_case_out_of_range_is_refused_naming_the_rule():
    from fixedtime.settings import SettingError

    with pytest.raises(SettingError, match="case must be 1..3"):
        prepare("uvms/table3", "ftdo-ismc", {"case": 4})


def test_montecarlo_frame_on_synthetic_trials():
    e = np.stack([np.repeat((a * np.exp(-T))[:, None], 6, axis=1) for a in (0.1, 0.2)])
    ds = xr.Dataset(
        {"e": (("trial", "time", "e_component"), e)}, coords={"time": T, "trial": [0, 1]}
    )
    df = rep.montecarlo_frame({"ntsmc": ds})
    assert df.loc[0, "IAE x mean [m s]"] == pytest.approx(0.15, rel=1e-3)
    assert df.loc[0, "trials"] == 2 and "max |z2 - d_lumped| after 1 s" not in df
