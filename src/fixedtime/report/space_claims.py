"""The space manipulator paper's claims (space-manipulator-dobftsmc, Sec. 4) as checks.

Every claim is a :class:`~fixedtime.report.claims.Check`: a measure (a pure function of the
runs it names), a rule read from the paper's words (two-sided where the paper gives a
number, "about 1.2 s"; one-sided with the paper's limit where it states an inequality) and
a ``breaks`` that makes a plausible violation (settling delayed, an error or a torque
scaled up), so a rule that cannot fail is caught by the mutation tests. Claims that compare
controllers or assert a property of the method have ``spread`` set and are also decided
over the claims distribution of ``space-manipulator/tables4-6`` (``Scenario.spread``).

Run names (:data:`fixedtime.report.space_manipulator.RUNS`): ``fig4``, ``fig5`` (Sec. 4.1),
``tables4-6/<controller>`` (Sec. 4.2) and ``montecarlo`` (the 30 trials of Sec. 4.3, one
batch dataset with a ``trial`` dim).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import fields
from functools import partial
from typing import Any

import numpy as np
import xarray as xr

from fixedtime.analysis.metrics import energy, iae, itae, settling_time
from fixedtime.analysis.space_manipulator import (
    F_BAND,
    SLIDING_STARTS,
    observer_times,
    reaching_regimes,
    worst_sliding_time,
)
from fixedtime.controllers.space_dobftsmc import DOBFTSMC, SurfaceGains
from fixedtime.report.claims import Check, Run, RunMap, about, at_least, at_most, perturb
from fixedtime.report.signals import ratio, replaced, time_of

Values = Mapping[str, Mapping[str, Any]]
CONTROLLERS = ("dobftsmc", "ftsmc", "anftsmc")
LABELS = {"dobftsmc": "DOBFTSMC", "ftsmc": "FTSMC", "anftsmc": "ANFTSMC"}
TRACK_BANDS = (1e-2, 1e-3)  # rad: |e1i| bands of "accomplishes the tracking"
OBS_BANDS = (1e-3, 1e-4)  # observer |e_d| bands (Sec. 4.1)
S_BAND = 1e-3  # rad/s: ||s|| band of "reaches the sliding surface"
EARLY, LATE = 0.5, 1.0  # s: "at the beginning" is t <= 0.5 s, "later" t >= 1 s
LARGE = 2.0  # "comparatively large": early peak |u| at least twice the later peak
COINCIDE = 0.05  # "almost coincident": std over trials <= 5 % of ||e1(0)||
ON_TRACK = 1e-2  # rad: "stays on track": ||e1|| below this over the last second
TAIL = 1.0  # s: the last second of a run
# Table 2's bounds as the paper prints them (one-joint forms: see the T_s check's note) and,
# when controllers/space_dobftsmc.py gives them, the corrected n-joint bounds beside them
_B = DOBFTSMC().bounds()
PRINTED = {k: float(_B.get(f"{k}_printed_one_joint", _B[k])) for k in ("T_r", "t_s", "T_s")}
PRINTED["T_d"] = float(_B["T_d"])
CORRECTED = (
    {k: float(_B[k]) for k in ("T_r", "t_s", "T_s")} if "T_s_printed_one_joint" in _B else {}
)
# Tables 4-6: metric -> (table, unit, key of the scenario's metrics)
TABLE_KEYS = {"IAE": ("Table 4", "rad s", "iae"), "ITAE": ("Table 5", "rad s^2", "itae"),
              "EC": ("Table 6", "N^2 m^2 s", "energy")}  # fmt: skip
# Tables 4-6 as printed (columns DOBFTSMC, FTSMC, "ANTSMC" = ANFTSMC), joints q1..q7
# fmt: off
PUBLISHED: dict[str, dict[str, tuple[float, ...]]] = {
    "IAE": {"dobftsmc": (0.1153, 0.0730, 0.0988, 0.1556, 0.0909, 0.1469, 0.1045),
            "ftsmc": (0.1351, 0.0755, 0.1023, 0.1627, 0.1063, 0.1528, 0.1059),
            "anftsmc": (0.1280, 0.0754, 0.0997, 0.1606, 0.0951, 0.1513, 0.1095)},
    "ITAE": {"dobftsmc": (0.0099, 0.0049, 0.0075, 0.0152, 0.0068, 0.0139, 0.0082),
             "ftsmc": (0.0294, 0.0073, 0.0112, 0.0239, 0.0211, 0.0216, 0.0107),
             "anftsmc": (0.0229, 0.0073, 0.0094, 0.0219, 0.0113, 0.0202, 0.0136)},
    "EC": {"dobftsmc": (1283.6, 386.1, 170.0, 47.9, 71.4, 16.3, 0.7),
           "ftsmc": (1311.5, 571.2, 269.4, 86.4, 76.3, 18.1, 1.6),
           "anftsmc": (1511.0, 671.5, 317.1, 102.6, 80.3, 18.7, 1.8)},
}
# fmt: on


def arm(c: str) -> str:
    """The run name of controller ``c`` on the Tables 4-6 scenario."""
    return f"tables4-6/{c}"


DOB, ARMS = arm("dobftsmc"), tuple(arm(c) for c in CONTROLLERS)


# ----------------------------------------------------------------------------- measures
def track_time(ds: xr.Dataset, band: float = TRACK_BANDS[0]) -> float:
    """Time after which every |e1i| stays within ``band`` (NaN if one never does)."""
    return float(np.max(np.asarray(settling_time(ds.e, band=band), dtype=float)))


def norm_settle(ds: xr.Dataset, band: float = TRACK_BANDS[0]) -> float:
    """Settling of ||e1|| into ``band`` (NaN if it never stays inside)."""
    return float(settling_time(ds.e, band=band, norm=True))


def tail_rms(ds: xr.Dataset, tail: float = TAIL) -> float:
    """RMS of ||e1|| over the last ``tail`` seconds (steady-state accuracy)."""
    t = time_of(ds)
    n = np.linalg.norm(np.asarray(ds.e.values, dtype=float), axis=-1)
    return float(np.sqrt(np.mean(n[t >= t[-1] - tail] ** 2)))


def joint_metric(ds: xr.Dataset, metric: str) -> np.ndarray:
    """IAE, ITAE of e1 or EC of u per joint, over the whole run (Tables 4-6)."""
    if metric == "EC":
        return np.asarray(energy(ds.u), dtype=float)
    return np.asarray((iae if metric == "IAE" else itae)(ds.e), dtype=float)


def wins(runs: RunMap, metric: str) -> np.ndarray:
    """Per joint: DOBFTSMC's value strictly below both baselines' (NaN loses)."""
    v = {c: joint_metric(runs[arm(c)].dataset, metric) for c in CONTROLLERS}
    return v["dobftsmc"] < np.minimum(v["ftsmc"], v["anftsmc"])


def early_late(ds: xr.Dataset) -> np.ndarray:
    """Peak |u_i| over t <= EARLY over the peak over t >= LATE, per trial (or one run)."""
    t = time_of(ds)
    u = np.abs(np.asarray(ds.u.values, dtype=float))
    u = u[None] if u.ndim == 2 else u
    return np.max(u[:, t <= EARLY], axis=(1, 2)) / np.max(u[:, t >= LATE], axis=(1, 2))


def mc_final(ds: xr.Dataset) -> float:
    """Max over trials of ||e1|| over the last second; NaN if a trial did not complete."""
    status = np.array([str(s) for s in np.atleast_1d(ds.exit_status.values)])
    if not (status == "completed").all():
        return float("nan")
    t = time_of(ds)
    n = np.linalg.norm(np.asarray(ds.e.values, dtype=float), axis=-1)
    return float(np.max(n[:, t >= t[-1] - TAIL]))


def mc_spread(ds: xr.Dataset) -> tuple[float, float, float]:
    """(max_t std over trials of ||e1|| / ||e1(0)||, its time, ||e1(0)||)."""
    n1 = np.linalg.norm(np.asarray(ds.e.values, dtype=float), axis=-1)
    std = np.std(n1, axis=0)
    i = int(np.argmax(std))
    return float(std[i] / n1[0, 0]), float(time_of(ds)[i]), float(n1[0, 0])


def mc_observer(ds: xr.Dataset) -> np.ndarray:
    """The observer's settling time (:func:`observer_times`) in each Monte Carlo trial."""
    return np.array([observer_times(ds.isel(trial=k))["settle"] for k in range(ds.sizes["trial"])])


def observer_settling(ds: xr.Dataset, band: float) -> np.ndarray:
    """Settling time of |e_d| into ``band`` per trial (NaN: never stays inside)."""
    return np.asarray(settling_time(ds.e_d, band=band), dtype=float)


def reaching_time(ds: xr.Dataset, band: float = S_BAND) -> float:
    """Time after which ||s|| stays within ``band``: the reaching phase (NaN: never)."""
    return float(settling_time(ds.norm_s.values, time_of(ds), band=band))


def surface_gains(values: Mapping[str, Any]) -> SurfaceGains:
    """The DOBFTSMC's surface gains of eq. (32)-(34) in a run's values."""
    return SurfaceGains(**{f.name: values[f"dobftsmc.{f.name}"] for f in fields(SurfaceGains)})


def worst_sliding(values: Mapping[str, Any]) -> tuple[float, float]:
    """(largest sliding time over SLIDING_STARTS and e1(0) = (10, 0, ..), its ||e1(0)||)."""
    return worst_sliding_time(surface_gains(values))


# ----------------------------------------------------------------------------- breaks
def _edit(run: Run, var: str, f: Callable, *, since: float = -np.inf, until: float = np.inf,
          comp: int | None = 0, trial: int | None = None) -> Run:  # fmt: skip
    """``run`` with ``f(var)`` on [since, until], on component ``comp`` (all: None) and
    trial ``trial`` (all: None)."""
    da = run.dataset[var]
    m = (da.time >= since) & (da.time <= until)
    cdim = f"{var}_component"
    if comp is not None and cdim in da.dims:
        m = m & (da[cdim] == da[cdim].values[comp])
    if trial is not None and "trial" in da.dims:
        m = m & (da.trial == da.trial.values[trial])
    return perturb(run, **{var: xr.where(m, f(da), da).transpose(*da.dims)})


def offset(run: Run, var: str, amount: float, **where: Any) -> Run:
    """``run`` with ``amount`` added to ``var`` where :func:`_edit` selects."""
    return _edit(run, var, lambda da: da + amount, **where)


def scale(run: Run, var: str, factor: float, **where: Any) -> Run:
    """``run`` with ``var`` times ``factor`` where :func:`_edit` selects."""
    return _edit(run, var, lambda da: da * factor, **where)


def _late(runs: RunMap, name: str, until: float, amount: float) -> RunMap:
    """Settling delayed: joint 1's error held ``amount`` out until ``until``."""
    return replaced(runs, name, lambda r: offset(r, "e", amount, until=until))


def _last_like_previous(run: Run) -> Run:
    """The T_d = 10 s run replaced by the T_d = 8 s run (no slower)."""
    da = run.dataset.e_d
    new = da.copy(data=np.asarray(da.values).copy())
    new[-1] = da[-2].values
    return perturb(run, e_d=new)


def _on(name: str, f: Callable[[Run], Run]) -> Callable[[RunMap], RunMap]:
    return lambda runs: replaced(runs, name, f)


# ----------------------------------------------------------------------------- checks
def checks_on(*needs: str, **shared: Any) -> Callable[..., Check]:
    """The :class:`Check` constructor for claims on the runs ``needs`` (and ``shared``
    fields, e.g. their source, ``spread``)."""
    return partial(Check, needs=tuple(needs), **shared)


def _fmt_exits(ex: list[tuple[float, float]]) -> str:
    return ", ".join(f"{a:.3f}-{b:.3f} s" for a, b in ex) or "none"


def _corrected(key: str) -> str:
    return f"; corrected n-joint {key} = {CORRECTED[key]:.2f} s" if CORRECTED else ""


def fig4_checks(T_d: float) -> list[Check]:
    """Sec. 4.1, Fig. 4: the standalone observer from six initial states, predefined T_d."""
    b0, b1 = OBS_BANDS

    def fig4(runs: RunMap, band: float = b0) -> np.ndarray:
        return observer_settling(runs["fig4"].dataset, band)

    check = checks_on("fig4", source="Sec. 4.1, Fig. 4")
    return [
        check(
            claim="The observer settles before T_d from every initial state",
            measure=lambda r: float(np.max(fig4(r))),
            rule=at_most(T_d, "before T_d: every settling time < T_d", strict=True),
            unit="s",
            published=f"< T_d = {T_d:g} s",
            note=lambda r, x: (
                f"largest of six settling times of |e_d| into {b0:g} (NaN: one never "
                f"settles); into {b1:g}: largest {np.max(fig4(r, b1)):.3f} s"
            ),
            # trial 0 settles after 1.2 T_d
            breaks=_on(
                "fig4", lambda x: offset(x, "e_d", 2 * b0, until=1.2 * T_d, comp=None, trial=0)
            ),
        ),
        check(
            claim="The settling time is about the same whatever the initial state",
            measure=lambda r: float(np.ptp(fig4(r))),
            rule=at_most(0.25 * T_d, "'approximately the same': spread <= T_d/4"),
            unit="s",
            published="approximately the same",
            note=lambda r, x: (
                f"spread (max - min) of the six settling times, range "
                f"{np.min(fig4(r)):.3f}-{np.max(fig4(r)):.3f} s; the paper gives no number, so "
                "the band is ours (a quarter of T_d)"
            ),
            breaks=_on("fig4", lambda x: offset(x, "e_d", 2 * b0, until=0.9, comp=None, trial=0)),
        ),
    ]


def fig5_checks(T_ds: tuple[float, ...]) -> list[Check]:
    """Sec. 4.1, Fig. 5: the standalone observer from one initial state, six T_d."""
    b0, b1 = OBS_BANDS

    def over_T_d(runs: RunMap, band: float = b0) -> np.ndarray:
        tds = np.asarray(runs["fig5"].values["T_ds"], dtype=float)
        return observer_settling(runs["fig5"].dataset, band) / tds

    check = checks_on("fig5", source="Sec. 4.1, Fig. 5")
    return [
        check(
            claim="The observer settles before each predefined T_d in "
            f"{{{', '.join(f'{x:g}' for x in T_ds)}}} s",
            measure=lambda r: float(np.max(over_T_d(r))),
            rule=at_most(1.0, "within T_d: settling / T_d < 1 for every T_d", strict=True),
            unit="x T_d",
            published="< 1",
            note=lambda r, x: (
                f"largest settling / T_d over the six T_d (band {b0:g}); into {b1:g}: largest "
                f"ratio {np.max(over_T_d(r, b1)):.3f} (NaN: a run never enters that band)"
            ),
            breaks=_on("fig5", lambda x: offset(x, "e_d", 2 * b0, until=0.6, comp=None, trial=0)),
        ),
        check(
            claim="The larger T_d, the longer the observer takes",
            measure=lambda r: float(np.min(np.diff(observer_settling(r["fig5"].dataset, b0)))),
            rule=at_least(0.0, "'the larger T_d, the more time': settling times increase", True),
            unit="s",
            published="increasing",
            note=lambda r, x: (
                f"smallest step between consecutive settling times (T_d = {T_ds[0]:g} .. "
                f"{T_ds[-1]:g} s): "
                + " < ".join(f"{v:.2f}" for v in observer_settling(r["fig5"].dataset, b0))
            ),
            breaks=_on("fig5", _last_like_previous),
        ),
    ]


def _obs_note(r: RunMap, x: float) -> str:
    o = observer_times(r[DOB].dataset)
    return (
        f"time after which ||f_true - f_hat|| stays within {F_BAND:.0%} of max ||f_true|| "
        f"over t > 0.5 s ({o['scale']:.3g} rad/s^2); f_true of eq. (10) from the logged "
        f"q, q', u_applied, d and the true plant. First entry into the band at "
        f"{o['first']:.3f} s; outside it again on {_fmt_exits(o['exits'])}: at ||s|| = 1 "
        "eq. (38)'s exponents and N(s) switch, u jumps, and the URED's lag on y_d "
        "(h2 = 6.4 against the jump) leaves f_hat behind f_true (its dH q'' term jumps). "
        "The runs with the observer's y_d' exact and with analytic G' are in the Fig. 7 "
        "table below"
    )


def sec42_checks() -> list[Check]:
    """Sec. 4.2, Figs. 6-7: DOBFTSMC's tracking time and its observer in the loop."""
    T_d = PRINTED["T_d"]
    check = checks_on(DOB, spread=True)
    return [
        check(
            claim="DOBFTSMC accomplishes the tracking in about 1.2 s",
            source="Sec. 4.2, Fig. 6",
            measure=lambda r: track_time(r[DOB].dataset),
            rule=about(1.2, words="'approximately 1.2 seconds': 1.2 s +-25 %"),
            unit="s",
            published=1.2,
            note=lambda r, x: (
                f"time after which every |e1i| stays within {TRACK_BANDS[0]:g} rad "
                f"(into {TRACK_BANDS[1]:g} rad: "
                f"{track_time(r[DOB].dataset, TRACK_BANDS[1]):.3f} s). Our q_d and e1(0) are "
                "not Ref. [43]'s"
            ),
            breaks=lambda r: _late(r, DOB, 2.0, 2 * TRACK_BANDS[0]),
        ),
        check(
            claim="The observer reconstructs the lumped uncertainty within a short time",
            source="Sec. 4.2, Fig. 7",
            measure=lambda r: float(observer_times(r[DOB].dataset)["settle"]),
            rule=at_most(T_d, f"'within a predetermined time': <= T_d = {T_d:g} s"),
            unit="s",
            published=f"extremely short (T_d = {T_d:g} s)",
            note=_obs_note,
            breaks=_on(
                DOB,
                lambda x: offset(
                    x, "f_hat", 0.5 * observer_times(x.dataset)["scale"], until=1.5 * T_d
                ),
            ),
        ),
    ]


def settle_all(runs: RunMap) -> dict[str, float]:
    """||e1|| settling into 1e-2 rad per controller, by label."""
    return {LABELS[c]: norm_settle(runs[arm(c)].dataset) for c in CONTROLLERS}


def _settle_note(r: RunMap, x: float) -> str:
    return ", ".join(f"{k} {v:.3f} s" for k, v in settle_all(r).items())


def faster(runs: RunMap) -> float:
    """DOBFTSMC's ||e1|| settling over the faster baseline's."""
    s = settle_all(runs)
    return ratio(s["DOBFTSMC"], min(s["FTSMC"], s["ANFTSMC"]))


def steady(runs: RunMap) -> float:
    """DOBFTSMC's tail RMS of ||e1|| over the best baseline's."""
    v = {c: tail_rms(runs[arm(c)].dataset) for c in CONTROLLERS}
    return ratio(v["dobftsmc"], min(v["ftsmc"], v["anftsmc"]))


def converged(runs: RunMap) -> float:
    """The slowest controller's ||e1|| settling into 1e-2 rad."""
    return float(np.max(list(settle_all(runs).values())))


def reaching_checks() -> list[Check]:
    """Sec. 4.2, Fig. 6(c) and Theorem 3: the sliding variable reaches s = 0."""
    t_r = max(PRINTED["T_d"], PRINTED["T_r"])
    return [
        Check(
            claim="The sliding variable reaches s = 0 within t_r = max(T_d, T_r) (as printed)",
            source="Sec. 4.2, Fig. 6(c); Theorem 3",
            measure=lambda r: reaching_time(r[DOB].dataset),
            rule=at_most(t_r, f"fixed-time reaching: ||s|| in {S_BAND:g} within max(T_d, T_r)"),
            needs=(DOB,),
            unit="s",
            published=t_r,
            note=lambda r, x: (
                f"time after which ||s|| stays within {S_BAND:g} rad/s; the printed "
                f"T_r = {PRINTED['T_r']:.3f} s is a one-joint bound, not a bound for 7 joints "
                "(eqs. 40-41 drop Lemma 1's n^(1-w)): the review measured 3.72 s on our vector "
                f"field{_corrected('T_r')}. ||s(0)|| = "
                f"{reaching_regimes(r[DOB].dataset)['norm_s0']:.3f}"
            ),
            breaks=_on(DOB, lambda x: offset(x, "norm_s", 5 * S_BAND, until=t_r + 0.5, comp=None)),
            spread=True,
        ),
    ]


def comparison_checks(t_final: float) -> list[Check]:
    """Sec. 4.2, Figs. 6, 8-10: the three controllers converge, DOBFTSMC faster and more
    accurate."""
    check = checks_on(*ARMS, spread=True)
    return [
        check(
            claim="All three controllers converge in finite time",
            source="Sec. 4.2, Figs. 6, 8, 9",
            measure=converged,
            rule=at_most(
                t_final - TAIL,
                "converged: ||e1|| stays within 1e-2 rad over at "
                f"least the last {TAIL:g} s of the {t_final:g} s run",
            ),
            unit="s",
            published="all converge",
            note=lambda r, x: (
                f"largest settling of ||e1|| into {TRACK_BANDS[0]:g} rad: " + _settle_note(r, x)
            ),
            breaks=_on(
                arm("ftsmc"), lambda x: offset(x, "e", 5 * TRACK_BANDS[0], since=t_final - 0.5)
            ),
        ),
        check(
            claim="DOBFTSMC converges faster than FTSMC and ANFTSMC",
            source="Sec. 4.2, Fig. 10",
            measure=faster,
            rule=at_most(1.0, "faster: DOBFTSMC's settling / the faster baseline's < 1", True),
            unit="x",
            published="< 1",
            note=lambda r, x: f"||e1|| into {TRACK_BANDS[0]:g} rad: " + _settle_note(r, x),
            breaks=lambda r: _late(r, DOB, 1.2 * converged(r) + 0.2, 2 * TRACK_BANDS[0]),
        ),
        check(
            claim="DOBFTSMC has higher steady-state accuracy than FTSMC and ANFTSMC",
            source="Sec. 4.2, Fig. 10",
            measure=steady,
            rule=at_most(
                1.0, "higher accuracy: DOBFTSMC's tail RMS / the best baseline's < 1", True
            ),
            unit="x",
            published="< 1",
            note=lambda r, x: (
                f"RMS of ||e1|| over the last {TAIL:g} s: "
                + ", ".join(
                    f"{LABELS[c]} {tail_rms(r[arm(c)].dataset):.3g} rad" for c in CONTROLLERS
                )
            ),
            breaks=lambda r: replaced(
                r, DOB, lambda x: scale(x, "e", 2.0 / max(steady(r), 1e-12), comp=None)
            ),
        ),
    ]


def _ranking_check(metric: str) -> Check:
    """Tables 4-6: DOBFTSMC lowest on every joint in ``metric``."""
    table, unit, _ = TABLE_KEYS[metric]
    pub = PUBLISHED[metric]
    pub_ok = all(pub["dobftsmc"][j] < min(pub["ftsmc"][j], pub["anftsmc"][j]) for j in range(7))

    def note(r: RunMap, x: float) -> str:
        w = wins(r, metric)
        won = ", ".join(f"q{j + 1}" for j in range(7) if w[j]) or "no joint"
        lost = ", ".join(f"q{j + 1}" for j in range(7) if not w[j]) or "none"
        return f"{metric} [{unit}] per joint over [0, t_f]; lowest on {won}; not on {lost}"

    def worse(r: RunMap) -> RunMap:  # DOBFTSMC's joint-1 error (or torque) loses joint 1
        v = {c: joint_metric(r[arm(c)].dataset, metric)[0] for c in CONTROLLERS}
        f = 2.0 * max(v["ftsmc"], v["anftsmc"]) / max(v["dobftsmc"], 1e-300)
        f = f if metric != "EC" else np.sqrt(f)
        return replaced(r, DOB, lambda x: scale(x, "u" if metric == "EC" else "e", max(f, 2.0)))

    return Check(
        claim=f"DOBFTSMC has the lowest {metric} on every joint",
        source=f"Sec. 4.2, {table}",
        measure=lambda r: float(np.sum(wins(r, metric))),
        rule=at_least(7, "'lower ... than the other two controllers': all 7 joints"),
        needs=ARMS,
        unit="joints of 7",
        published="7/7 joints" + ("" if pub_ok else " (not so in the printed table itself)"),
        note=note,
        breaks=worse,
        spread=True,
    )


def _note_Ts(r: RunMap, x: float) -> str:
    worst, e0 = worst_sliding(r[DOB].values)
    return (
        f"NOT A BOUND (as printed): T_s = max(T_d, T_r) + t_s = {PRINTED['T_s']:.3f} s uses "
        "one-joint T_r and t_s (eqs. 33 and 38 switch exponents on the vector norm; eqs. 40 "
        "and 43 drop Lemma 1's n^(1-w)). Ours: settling of ||e1|| into "
        f"{TRACK_BANDS[1]:g} rad; measured sliding phase alone on our vector field: "
        f"{worst:.2f} s from ||e1(0)|| = {e0:.3g} rad against t_s = {PRINTED['t_s']:.2f} s "
        "(next row)"
        + (f"; corrected n-joint bound T_s = {CORRECTED['T_s']:.2f} s" if CORRECTED else "")
    )


def theorem_checks() -> list[Check]:
    """Theorem 3's bounds as printed: labelled 'not a bound (as printed)'."""
    t_s, T_s = PRINTED["t_s"], PRINTED["T_s"]
    slower = {k: 0.3 for k in ("dobftsmc.k_a", "dobftsmc.k_b")}
    check = checks_on(DOB)
    return [
        check(
            claim="Tracking errors settle within T_s <= t_r + t_s (Theorem 3 as printed)",
            source="Sec. 3.3, Theorem 3",
            measure=lambda r: norm_settle(r[DOB].dataset, TRACK_BANDS[1]),
            rule=at_most(T_s, "T_s of Theorem 3 with Table 2's gains, as printed"),
            unit="s",
            published=T_s,
            note=_note_Ts,
            breaks=lambda r: _late(r, DOB, T_s + 0.1, 2 * TRACK_BANDS[1]),
        ),
        check(
            claim="The sliding phase ends within t_s (eq. 44) from any e1(0)",
            source="Sec. 3.3, eq. (44)",
            measure=lambda r: worst_sliding(r[DOB].values)[0],
            rule=at_most(t_s, f"fixed time: every sliding time <= t_s = {t_s:.3g} s (Table 2)"),
            unit="s",
            published=t_s,
            note=(
                "largest time of e1' = -N(e1)(k_a sig^a + k_b sig^b) (exponents on "
                f"||e1||) to ||e1|| < 1e-6 from e1(0) = x (1, .., 1), x in {SLIDING_STARTS} rad, "
                "and (10, 0, .., 0) rad. NOT A BOUND (as printed): eq. (44) is the one-joint "
                "bound of Theorem 1"
            ),
            breaks=_on(
                DOB, lambda x: perturb(x, values={k: f * x.values[k] for k, f in slower.items()})
            ),
        ),
    ]


def _clip_early(run: Run) -> Run:
    """No initial transient: |u| clipped to the late peak over t <= EARLY."""
    ds = run.dataset
    late = abs(ds.u).where(ds.time >= LATE).max(("time", "u_component"))
    return perturb(run, u=xr.where(ds.time <= EARLY, ds.u.clip(-late, late), ds.u)
                   .transpose(*ds.u.dims))  # fmt: skip


MC = "montecarlo"


def montecarlo_checks() -> list[Check]:
    """Sec. 4.3, Figs. 11-12: the 30 Monte Carlo trials track, alike."""
    check = checks_on(MC, source="Sec. 4.3, Figs. 11-12")
    return [
        check(
            claim="Every Monte Carlo trial stays on track (masses +-10 %, Weierstrass disturbance)",
            measure=lambda r: mc_final(r[MC].dataset),
            rule=at_most(
                ON_TRACK,
                f"'stable tracking': ||e1|| < {ON_TRACK:g} rad over the "
                "last 1 s in every trial, none stopped",
            ),
            unit="rad",
            published="stable tracking",
            note=lambda r, x: (
                f"max over {r[MC].dataset.sizes['trial']} trials of ||e1|| over "
                "the last 1 s (NaN: a trial stopped)"
            ),
            breaks=_on(MC, lambda x: offset(x, "e", 5 * ON_TRACK, since=4.0, trial=0)),
        ),
        check(
            claim="The error curves of the trials nearly coincide",
            measure=lambda r: mc_spread(r[MC].dataset)[0],
            rule=at_most(
                COINCIDE, f"'almost coincident': std over trials <= {COINCIDE:.0%} of ||e1(0)||"
            ),
            unit="x ||e1(0)||",
            published="almost coincident",
            note=lambda r, x: (
                "max over time of the std over trials of ||e1|| (at t = "
                f"{mc_spread(r[MC].dataset)[1]:.3f} s) / ||e1(0)|| = "
                f"{mc_spread(r[MC].dataset)[2]:.3f} rad"
            ),
            breaks=_on(MC, lambda x: scale(x, "e", 3.0, comp=None, trial=0)),
        ),
    ]


def _worse_estimate(x: Run) -> Run:
    """Trial 0's f_hat off by half of max ||f_true|| until 1.5 T_d."""
    amount = 0.5 * observer_times(x.dataset.isel(trial=0))["scale"]
    return offset(x, "f_hat", amount, until=1.5 * PRINTED["T_d"], trial=0)


def montecarlo_input_checks() -> list[Check]:
    """Sec. 4.3, Figs. 13-14: the estimate and the input in every Monte Carlo trial."""
    T_d = PRINTED["T_d"]
    check = checks_on(MC)
    return [
        check(
            claim="The lumped uncertainty is reconstructed in every Monte Carlo trial",
            source="Sec. 4.3, Fig. 13",
            measure=lambda r: float(np.max(mc_observer(r[MC].dataset))),
            rule=at_most(T_d, f"within the predefined time: <= T_d = {T_d:g} s in every trial"),
            unit="s",
            published=f"<= T_d = {T_d:g} s",
            note=lambda r, x: (
                f"largest over trials of the Fig. 7 measure (||f_true - f_hat|| within "
                f"{F_BAND:.0%} of max ||f_true||); median "
                f"{np.median(mc_observer(r[MC].dataset)):.3f} s"
            ),
            breaks=_on(MC, _worse_estimate),
        ),
        check(
            claim="The control input is comparatively large at the beginning",
            source="Sec. 4.3, Fig. 14",
            measure=lambda r: float(np.min(early_late(r[MC].dataset))),
            rule=at_least(
                LARGE,
                f"'comparatively large': peak |u| over t <= {EARLY:g} s at "
                f"least {LARGE:g} x the peak over t >= {LATE:g} s, in every trial",
            ),
            unit="x",
            published="large at first",
            note=lambda r, x: (
                f"smallest over the {r[MC].dataset.sizes['trial']} trials of Fig. 14 "
                "of the ratio early/late peak |u_i|; median "
                f"{np.median(early_late(r[MC].dataset)):.2f}"
            ),
            breaks=_on(MC, _clip_early),
        ),
    ]


def all_checks(values: Values) -> list[Check]:
    """Every claim of the report, in its order; ``values`` are the runs' resolved keys."""
    return (
        fig4_checks(float(values["fig4"]["predefined-time-observer.T_d"]))
        + fig5_checks(tuple(float(x) for x in values["fig5"]["T_ds"]))
        + sec42_checks()
        + [_ranking_check(m) for m in TABLE_KEYS]
        + reaching_checks()
        + comparison_checks(float(values[DOB]["t_final"]))
        + theorem_checks()
        + montecarlo_checks()
        + montecarlo_input_checks()
    )
