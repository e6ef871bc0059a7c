"""The claim mechanism: rules that can fail, two-sided bands, mutation checks, fractions."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
from scipy.stats import binomtest

from fixedtime.analysis.statistics import wilson_interval
from fixedtime.report.claims import (
    ABOUT,
    Check,
    Rule,
    TrialRun,
    about,
    at_least,
    at_most,
    between,
    claims_frame,
    is_true,
    mutation_flips,
    perturb,
    with_fraction,
)


@pytest.mark.parametrize(
    "rule,inside,outside",
    [
        (at_most(1.0), [1.0, -5.0], [1.0 + 1e-12, math.nan]),
        (at_most(1.0, strict=True), [0.999], [1.0]),
        (at_least(2.0), [2.0, 1e9], [1.999, math.nan]),
        (between(0.5, 1.5), [0.5, 1.5], [0.49, 1.51]),
        (about(1.2), [1.2 * (1 - ABOUT), 1.2, 1.2 * (1 + ABOUT)], [1.67, 0.8]),
        (about(-2.0, 0.1), [-2.1, -1.9], [-2.3, 2.0]),
        (is_true(), [True, 1.0], [False, 0.0]),
    ],
)
def test_rules_hold_inside_and_fail_outside(rule, inside, outside):
    for x in inside:
        assert rule.holds(x), (rule.text(), x)
    for x in outside:
        assert not rule.holds(x), (rule.text(), x)
    assert not rule.holds(rule.violation())


def test_a_rule_that_cannot_fail_is_refused():
    with pytest.raises(ValueError, match="cannot fail"):
        Rule()
    with pytest.raises(ValueError, match="lo <= hi"):
        Rule(lo=2.0, hi=1.0)


def test_about_is_two_sided_and_says_its_band():
    r = about(0.1, words="nearly one tenth")
    assert r.holds(0.095) and not r.holds(5.9e-6) and not r.holds(0.2)
    assert r.text().startswith("in [0.075, 0.125]") and "nearly one tenth" in r.text()


def _run(t_end: float = 2.0, settle: float = 1.0) -> TrialRun:
    t = np.linspace(0.0, t_end, 201)
    e = np.where(t < settle, 1.0 - t / settle, 0.0)
    return TrialRun(xr.Dataset({"e": ("time", e)}, coords={"time": t}), {"band": 1e-2})


def _settling(runs) -> float:
    ds, band = runs["a"].dataset, runs["a"].values["band"]
    late = np.abs(ds.e.values) > band
    idx = np.nonzero(late)[0]
    if len(idx) and idx[-1] + 1 == len(late):
        return math.inf  # never settles
    return float(ds.time.values[idx[-1] + 1]) if len(idx) else 0.0


CHECK = Check(
    claim="settles in about 1 s",
    source="Fig. X",
    measure=_settling,
    rule=about(1.0),
    needs=("a",),
    unit="s",
    breaks=lambda runs: {"a": perturb(runs["a"], e=runs["a"].dataset.e.values * 0 + 1.0)},
)


def test_a_claim_without_a_way_to_break_it_is_refused():
    with pytest.raises(ValueError, match="needs a breaks perturbation"):
        Check(claim="c", source="s", measure=_settling, rule=about(1.0), needs=("a",))


def test_check_decides_and_its_mutation_flips():
    runs = {"a": _run()}
    claim = CHECK.decide(runs)
    assert claim.holds and claim.ours == pytest.approx(0.99, abs=0.02) and claim.unit == "s"
    assert claim.rule == claim.published == about(1.0).text()
    assert mutation_flips(CHECK, runs) == (True, False)
    with pytest.raises(KeyError, match="needs runs"):
        CHECK.decide({"b": _run()})


def test_fraction_over_trials_with_wilson_interval_and_flag():
    trials = [{"a": _run(settle=s)} for s in (0.9, 1.0, 1.1, 3.0, 4.0)]
    k, n = CHECK.over(trials)
    assert (k, n) == (3, 5)
    claim = with_fraction(CHECK.decide({"a": _run()}), 1, 4)
    assert claim.flagged and claim.fraction == 0.25
    row = claims_frame([claim]).iloc[0]
    assert "FLAGGED" in row["holds over trials [%]"] and row["rule"]
    assert not with_fraction(claim, 3, 4).flagged


@pytest.mark.parametrize("k,n", [(0, 10), (3, 10), (10, 10), (32, 64), (1, 1)])
def test_wilson_interval_against_scipy(k, n):
    lo, hi = wilson_interval(k, n)
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert (lo, hi) == pytest.approx((ci.low, ci.high), abs=1e-12)
    assert 0.0 <= lo <= k / n <= hi <= 1.0
    with pytest.raises(ValueError):
        wilson_interval(5, 4)
