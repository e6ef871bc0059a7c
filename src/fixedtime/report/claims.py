"""A paper's claims decided by stated rules that can fail, at the paper's setting and over
a distribution around it.

A :class:`Check` is one claim: the paper's words and where they are, a ``measure`` (a
pure function of the runs it reads, giving the number that decides), a :class:`Rule` (the
band the words allow: two-sided where the paper gives a number, see :data:`ABOUT`), and
``breaks``: a perturbation of those runs that violates the claim. The suite applies every
``breaks`` and requires the verdict to flip (a mutation test), so a rule that cannot fail
is caught, for every paper.

A check with ``spread`` set compares controllers or asserts a property of the method: the
report also evaluates it on each of N trials drawn from the scenario's claims distribution
(:attr:`fixedtime.scenarios.registry.Scenario.spread`) and states the fraction that hold
with its 95 % Wilson interval; one that holds at the paper's setting but in under half of
the trials is flagged.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import pandas as pd

from fixedtime.analysis.statistics import wilson_interval

# The band of "about", "around", "nearly", "approximately" X: [X (1 - ABOUT), X (1 + ABOUT)].
# Our reading (docs/assumptions.md, "Claims"): a reader of "about 1.2 s" accepts 1.0 or 1.4 s
# but not 1.7 s; a claim's ``rule`` may state its own band.
ABOUT = 0.25
# A claim holding at the paper's setting but in fewer trials than this is flagged.
FLAG_BELOW = 0.5


class Run(Protocol):
    """What a measure reads of one run (``fixedtime.runner.RunResult`` is one)."""

    dataset: Any  # xarray.Dataset
    values: Mapping[str, Any]


RunMap = Mapping[str, Run]  # the runs a check reads, by name


@dataclass(frozen=True)
class TrialRun:
    """One trial of a batch as a :class:`Run`."""

    dataset: Any
    values: Mapping[str, Any]


# ----------------------------------------------------------------------------- rules
@dataclass(frozen=True)
class Rule:
    """``lo <= x <= hi`` (``lo_open``/``hi_open`` make a side strict); ``None`` is
    unbounded. NaN never holds. ``words`` say what the paper's words were read as."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    words: str = ""

    def __post_init__(self) -> None:
        if self.lo is None and self.hi is None:
            raise ValueError("a Rule needs a lower or an upper limit: one that cannot fail")
        if self.lo is not None and self.hi is not None and not self.lo <= self.hi:
            raise ValueError(f"a Rule needs lo <= hi, got [{self.lo}, {self.hi}]")

    def holds(self, x: float | bool) -> bool:
        x = float(x)
        if math.isnan(x):
            return False
        if self.lo is not None and (x <= self.lo if self.lo_open else x < self.lo):
            return False
        return not (self.hi is not None and (x >= self.hi if self.hi_open else x > self.hi))

    def text(self) -> str:
        """``<= 50``, ``> 1``, ``in [0.9, 1.5]``, with the words read."""
        lo = None if self.lo is None else (">" if self.lo_open else ">=") + f" {self.lo:.4g}"
        hi = None if self.hi is None else ("<" if self.hi_open else "<=") + f" {self.hi:.4g}"
        if lo and hi:
            a, b = "(" if self.lo_open else "[", ")" if self.hi_open else "]"
            core = f"in {a}{self.lo:.4g}, {self.hi:.4g}{b}"
        else:
            core = lo or hi
        return f"{core} ({self.words})" if self.words else core

    def violation(self) -> float:
        """A value the rule refuses (for tests of the rule itself)."""
        if self.hi is not None:
            return self.hi + max(1.0, abs(self.hi))
        return self.lo - max(1.0, abs(self.lo))


def at_most(limit: float, words: str = "", strict: bool = False) -> Rule:
    return Rule(hi=float(limit), hi_open=strict, words=words)


def at_least(limit: float, words: str = "", strict: bool = False) -> Rule:
    return Rule(lo=float(limit), lo_open=strict, words=words)


def between(lo: float, hi: float, words: str = "") -> Rule:
    return Rule(lo=float(lo), hi=float(hi), words=words)


def about(target: float, band: float = ABOUT, words: str = "") -> Rule:
    """Two-sided: ``target (1 -+ band)``; "about", "around", "nearly" X."""
    if not 0 < band < 1:
        raise ValueError(f"band must lie in (0, 1), got {band}")
    lo, hi = sorted((target * (1 - band), target * (1 + band)))
    return Rule(lo=lo, hi=hi, words=words or f"about {target:.4g}: +-{band:.0%}")


def is_true(words: str = "") -> Rule:
    """For a measure that returns a boolean (1 holds, 0 does not)."""
    return Rule(lo=0.5, words=words or "true")


# ----------------------------------------------------------------------------- claims
@dataclass(frozen=True, kw_only=True)
class Claim:
    """One claim of a paper as decided: the row of a report's claims table.

    ``published`` and ``ours`` are numbers where the paper gives one (``ratio`` is then
    ours / published), otherwise ``published`` is the paper's words and ``ours`` the
    measurement that decides ``holds`` by ``rule``. ``fraction`` (with ``ci``, over
    ``trials``) is the share of the claims distribution for which it holds.
    """

    claim: str
    source: str
    ours: float | str
    published: float | str = ""
    holds: bool | None = None
    unit: str = ""
    note: str = ""
    rule: str = ""
    trials: int = 0
    fraction: float | None = None
    ci: tuple[float, float] | None = None

    @property
    def ratio(self) -> float | None:
        if isinstance(self.ours, (int, float)) and isinstance(self.published, (int, float)):
            return self.ours / self.published if self.published else math.nan
        return None

    @property
    def flagged(self) -> bool:
        """Holds at the paper's setting but in under half of the distribution."""
        return bool(self.holds) and self.fraction is not None and self.fraction < FLAG_BELOW


@dataclass(frozen=True, kw_only=True)
class Check:
    """A claim as a rule on a measurement that can fail (see the module docstring).

    ``measure(runs)`` reads the runs named in ``needs``; ``breaks(runs)`` (required)
    returns runs that violate the claim; ``spread`` marks a claim also decided over the
    claims distribution (its ``needs`` re-run there), else it is about the paper's setting.
    """

    claim: str
    source: str
    measure: Callable[[RunMap], float]
    rule: Rule
    needs: tuple[str, ...]
    unit: str = ""
    published: float | str = ""
    note: Callable[[RunMap, float], str] | str = ""
    breaks: Callable[[RunMap], RunMap] | None = None
    spread: bool = False

    def __post_init__(self) -> None:
        if self.breaks is None:  # every paper's claims, the ones still to come too
            raise ValueError(
                f"claim {self.claim!r} needs a breaks perturbation: a run that violates it, "
                "so that the suite can show its rule can fail"
            )

    def value(self, runs: RunMap) -> float:
        missing = [k for k in self.needs if k not in runs]
        if missing:
            raise KeyError(f"claim {self.claim!r} needs runs {missing}")
        return float(self.measure({k: runs[k] for k in self.needs}))

    def decide(self, runs: RunMap) -> Claim:
        x = self.value(runs)
        note = self.note(runs, x) if callable(self.note) else self.note
        published = self.published if self.published != "" else self.rule.text()
        return Claim(
            claim=self.claim,
            source=self.source,
            ours=x,
            published=published,
            holds=self.rule.holds(x),
            unit=self.unit,
            note=note,
            rule=self.rule.text(),
        )

    def over(self, trials: list[RunMap]) -> tuple[int, int]:
        """(holding, total) over trials; a trial whose measure fails counts as not holding."""
        ok = 0
        for runs in trials:
            try:
                ok += bool(self.rule.holds(self.value(runs)))
            except (ValueError, IndexError, KeyError, ZeroDivisionError):
                pass
        return ok, len(trials)


@dataclass(frozen=True, kw_only=True)
class Summary:
    """A paper's reproduction as decided: its claims, where its report is, and the N of
    its claims distribution (0: decided at the paper's setting only)."""

    paper: str
    claims: list[Claim] = field(default_factory=list)
    out_dir: Path | None = None
    claims_trials: int = 0

    @property
    def ok(self) -> bool:
        return all(c.holds is not False for c in self.claims)

    @property
    def text(self) -> str:
        n_yes = sum(c.holds is True for c in self.claims)
        n_no = sum(c.holds is False for c in self.claims)
        lines = [f"{self.paper}: {n_yes} claims reproduced, {n_no} not, report in {self.out_dir}"]
        for c in self.claims:
            mark = {True: "yes", False: "NO ", None: "n/a"}[c.holds]
            frac = f"; holds in {c.fraction:.0%} of {c.trials} trials" if c.trials else ""
            flag = " FLAGGED (under half)" if c.flagged else ""
            lines.append(
                f"  [{mark}] {c.claim} ({c.source}): ours {_fmt(c.ours)} {c.unit}{frac}{flag}"
            )
        return "\n".join(lines)


def _fmt(v: float | str) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def with_fraction(claim: Claim, holding: int, total: int) -> Claim:
    return replace(
        claim,
        trials=total,
        fraction=holding / total if total else None,
        ci=wilson_interval(holding, total) if total else None,
    )


def mutation_flips(check: Check, runs: RunMap) -> tuple[bool, bool]:
    """(verdict on ``runs``, verdict on ``check.breaks(runs)``): a sound check gives
    (True, False) on runs where it holds."""
    return check.rule.holds(check.value(runs)), check.rule.holds(check.value(check.breaks(runs)))


# ----------------------------------------------------------------------------- tables
def claims_frame(claims: list[Claim]) -> pd.DataFrame:
    rows = []
    for c in claims:
        row = {
            "claim": c.claim,
            "source": c.source,
            "published": c.published,
            "ours": c.ours,
            "unit": c.unit,
            "ratio": c.ratio if c.ratio is not None else "",
            "rule": c.rule,
            "holds": {True: "yes", False: "NO", None: "n/a"}[c.holds],
            "holds over trials [%]": _fraction_text(c),
            "note": c.note,
        }
        rows.append(row)
    return pd.DataFrame(rows)


def _fraction_text(c: Claim) -> str:
    if c.fraction is None or c.ci is None:
        return ""
    lo, hi = c.ci
    flag = " FLAGGED: under half" if c.flagged else ""
    return f"{100 * c.fraction:.0f} ({100 * lo:.0f}-{100 * hi:.0f}) of {c.trials}{flag}"


def perturb(run: Run, **changes: Any) -> TrialRun:
    """A copy of ``run`` with data variables replaced (``name=array or DataArray``) or
    values changed (``values={...}``): the building block of ``breaks``."""
    ds = run.dataset.copy()
    values = dict(run.values)
    values.update(changes.pop("values", {}))
    for name, new in changes.items():
        ds[name] = ds[name].copy(data=np.asarray(new)) if not hasattr(new, "dims") else new
    return TrialRun(ds, values)
