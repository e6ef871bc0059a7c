"""The space manipulator paper's claims (space-manipulator-dobftsmc, Sec. 4) as Checks.

Every claim is a :class:`~fixedtime.report.claims.Check`: a measure (a pure function of the
runs it names), a rule read from the paper's words (two-sided where the paper gives a
number, "about 1.2 s"; one-sided with the paper's limit where it states an inequality) and
a ``breaks`` that makes a plausible violation (settling delayed, an error or a torque
scaled up), so a rule that cannot fail is caught by the mutation tests. Claims that compare
controllers or assert a property of the method have ``spread`` set and are also decided
over the claims distribution of ``space-manipulator/tables4-6`` (``Scenario.spread``).

Run names: ``fig4``, ``fig5`` (Sec. 4.1), ``tables4-6/<controller>`` (Sec. 4.2) and
``montecarlo`` (the 30 trials of Sec. 4.3, one batch dataset with a ``trial`` dim).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import numpy as np
import xarray as xr

from fixedtime.analysis.metrics import energy, iae, itae, settling_time
from fixedtime.bounds import lambda_exponent, sigma_exponent
from fixedtime.controllers.space_dobftsmc import DOBFTSMC, SurfaceGains
from fixedtime.report.claims import (
    Check,
    Run,
    RunMap,
    about,
    at_least,
    at_most,
    perturb,
)

CONTROLLERS = ("dobftsmc", "ftsmc", "anftsmc")
LABELS = {"dobftsmc": "DOBFTSMC", "ftsmc": "FTSMC", "anftsmc": "ANFTSMC"}
TRACK_BANDS = (1e-2, 1e-3)  # rad: |e1i| bands of "accomplishes the tracking"
OBS_BANDS = (1e-3, 1e-4)  # observer |e_d| bands (Sec. 4.1)
S_BAND = 1e-3  # rad/s: ||s|| band of "reaches the sliding surface"
F_BAND = 0.1  # ||f_true - f_hat|| band, a fraction of max ||f_true|| over t > 0.5 s
EARLY, LATE = 0.5, 1.0  # s: "at the beginning" is t <= 0.5 s, "later" t >= 1 s
LARGE = 2.0  # "comparatively large": early peak |u| at least twice the later peak
COINCIDE = 0.05  # "almost coincident": std over trials <= 5 % of ||e1(0)||
ON_TRACK = 1e-2  # rad: "stays on track": ||e1|| below this over the last second
TAIL = 1.0  # s: the last second of a run
T_D_SEC41 = 1.0  # s: Fig. 4's predefined time (Sec. 4.1)
# Table 2's bounds as the paper prints them (one-joint forms: see the T_s check's note) and,
# when controllers/space_dobftsmc.py gives them, the corrected n-joint bounds beside them
_B = DOBFTSMC().bounds()
PRINTED = {k: float(_B.get(f"{k}_printed_one_joint", _B[k])) for k in ("T_r", "t_s", "T_s")}
PRINTED["T_d"] = float(_B["T_d"])
CORRECTED = (
    {k: float(_B[k]) for k in ("T_r", "t_s", "T_s")} if "T_s_printed_one_joint" in _B else {}
)
# e1(0) of the sliding-phase test of eq. (44): per joint 0.01 .. 0.8 rad, and 10 rad on one
SLIDING_STARTS = (0.01, 0.1, 0.5, 0.8)
TABLE_KEYS = {"IAE": ("Table 4", "rad s"), "ITAE": ("Table 5", "rad s^2"),
              "EC": ("Table 6", "N^2 m^2 s")}  # fmt: skip


# Tables 4-6 as printed (columns DOBFTSMC, FTSMC, "ANTSMC" = ANFTSMC), joints q1..q7
PUBLISHED: dict[str, dict[str, tuple[float, ...]]] = {
    "IAE": {
        "dobftsmc": (0.1153, 0.0730, 0.0988, 0.1556, 0.0909, 0.1469, 0.1045),
        "ftsmc": (0.1351, 0.0755, 0.1023, 0.1627, 0.1063, 0.1528, 0.1059),
        "anftsmc": (0.1280, 0.0754, 0.0997, 0.1606, 0.0951, 0.1513, 0.1095),
    },
    "ITAE": {
        "dobftsmc": (0.0099, 0.0049, 0.0075, 0.0152, 0.0068, 0.0139, 0.0082),
        "ftsmc": (0.0294, 0.0073, 0.0112, 0.0239, 0.0211, 0.0216, 0.0107),
        "anftsmc": (0.0229, 0.0073, 0.0094, 0.0219, 0.0113, 0.0202, 0.0136),
    },
    "EC": {
        "dobftsmc": (1283.6, 386.1, 170.0, 47.9, 71.4, 16.3, 0.7),
        "ftsmc": (1311.5, 571.2, 269.4, 86.4, 76.3, 18.1, 1.6),
        "anftsmc": (1511.0, 671.5, 317.1, 102.6, 80.3, 18.7, 1.8),
    },
}


def _corrected(key: str) -> str:
    return f"; corrected n-joint {key} = {CORRECTED[key]:.2f} s" if CORRECTED else ""


def arm(c: str) -> str:
    return f"tables4-6/{c}"


# ----------------------------------------------------------------------------- measures
def _t(ds: xr.Dataset) -> np.ndarray:
    return np.asarray(ds.time.values, dtype=float)


def track_time(ds: xr.Dataset, band: float = TRACK_BANDS[0]) -> float:
    """Time after which every |e1i| stays within ``band`` (NaN if one never does)."""
    return float(np.max(np.asarray(settling_time(ds.e, band=band), dtype=float)))


def norm_settle(ds: xr.Dataset, band: float = TRACK_BANDS[0]) -> float:
    """Settling of ||e1|| into ``band`` (NaN if it never stays inside)."""
    return float(settling_time(ds.e, band=band, norm=True))


def tail_rms(ds: xr.Dataset, tail: float = TAIL) -> float:
    """RMS of ||e1|| over the last ``tail`` seconds (steady-state accuracy)."""
    t = _t(ds)
    n = np.linalg.norm(np.asarray(ds.e.values, dtype=float), axis=-1)
    return float(np.sqrt(np.mean(n[t >= t[-1] - tail] ** 2)))


def observer_times(ds: xr.Dataset) -> dict[str, float | list[tuple[float, float]]]:
    """||f_true - f_hat|| against F_BAND x max_{t > 0.5} ||f_true||: the settling time, the
    first entry into the band and the intervals outside it after that entry."""
    t = _t(ds)
    ft, fh = np.asarray(ds.f_true.values), np.asarray(ds.f_hat.values)
    e_f = np.linalg.norm(ft - fh, axis=-1)
    f_scale = float(np.nanmax(np.linalg.norm(ft[t > 0.5], axis=-1))) if (t > 0.5).any() else 0
    band = F_BAND * f_scale
    settle = float(settling_time(e_f, t, band=band)) if band > 0 else float("nan")
    inside = e_f <= band
    first = float(t[np.argmax(inside)]) if inside.any() else float("nan")
    exits: list[tuple[float, float]] = []
    if inside.any():
        k0 = int(np.argmax(inside))
        out = ~inside[k0:]
        edges = np.flatnonzero(np.diff(np.r_[0, out.astype(int), 0]))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            exits.append((float(t[k0 + a]), float(t[min(k0 + b, t.size - 1)])))
    return {"settle": settle, "first": first, "exits": exits, "scale": f_scale, "band": band}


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
    t = _t(ds)
    u = np.abs(np.asarray(ds.u.values, dtype=float))
    if u.ndim == 2:
        u = u[None]
    early = np.max(u[:, t <= EARLY], axis=(1, 2))
    late = np.max(u[:, t >= LATE], axis=(1, 2))
    return early / late


def mc_final(ds: xr.Dataset) -> float:
    """Max over trials of ||e1|| over the last second; NaN if a trial did not complete."""
    status = np.array([str(s) for s in np.atleast_1d(ds.exit_status.values)])
    if not (status == "completed").all():
        return float("nan")
    t = _t(ds)
    n = np.linalg.norm(np.asarray(ds.e.values, dtype=float), axis=-1)
    return float(np.max(n[:, t >= t[-1] - TAIL]))


def mc_spread(ds: xr.Dataset) -> tuple[float, float, float]:
    """(max_t std over trials of ||e1|| / ||e1(0)||, its time, ||e1(0)||)."""
    n1 = np.linalg.norm(np.asarray(ds.e.values, dtype=float), axis=-1)
    std = np.std(n1, axis=0)
    i = int(np.argmax(std))
    return float(std[i] / n1[0, 0]), float(_t(ds)[i]), float(n1[0, 0])


def mc_observer(ds: xr.Dataset) -> np.ndarray:
    """The observer's settling time (:func:`observer_times`) in each Monte Carlo trial."""
    return np.array([observer_times(ds.isel(trial=k))["settle"] for k in range(ds.sizes["trial"])])


def observer_settling(ds: xr.Dataset, band: float) -> np.ndarray:
    """Settling time of |e_d| into ``band`` per trial (NaN: never stays inside)."""
    return np.asarray(settling_time(ds.e_d, band=band), dtype=float)


def reaching_time(ds: xr.Dataset, band: float = S_BAND) -> float:
    """Time after which ||s|| stays within ``band``: the reaching phase (NaN: never)."""
    return float(settling_time(ds.norm_s.values, _t(ds), band=band))


def reaching_regimes(ds: xr.Dataset) -> dict[str, float]:
    """Eq. (38) switches its exponents on ||s||: the share of time with ||s|| > 1 while
    some |s_i| < 1 (the "far" exponent 1 + m2/n2 applied to components below 1), ||s(0)||,
    max_i |s_i(0)| and the first time ||s|| < 1."""
    t = _t(ds)
    s = np.asarray(ds.s.values, dtype=float)
    ns = np.linalg.norm(s, axis=-1)
    far_small = (ns > 1) & (np.abs(s) < 1).any(axis=-1)
    below = np.flatnonzero(ns < 1)
    dt = np.diff(t, append=t[-1])
    return {
        "share_far_small": float(np.sum(dt[far_small]) / (t[-1] - t[0])),
        "time_far_small": float(np.sum(dt[far_small])),
        "norm_s0": float(ns[0]),
        "max_abs_s0": float(np.max(np.abs(s[0]))),
        "first_below_1": float(t[below[0]]) if below.size else float("nan"),
    }


def sliding_time(g: SurfaceGains, e0: np.ndarray, dt: float = 1e-3, t_max: float = 20.0) -> float:
    """Time for the sliding motion of eq. (42) on s = 0, e1' = -N(e1)(k_a sig^a(e1) +
    k_b sig^b(e1)) with the exponents switched on ||e1|| (our vector field), from ``e0``
    to ||e1|| < 1e-6 (RK4); NaN if not reached by ``t_max``."""
    pieces = {}
    for side, x in (("out", 2.0), ("in", 0.5)):  # the exponents are constant on each side
        a = 1 + 2 * float(sigma_exponent(x, g.m1, g.n1, g.p1, g.q1))
        b = 2 * float(lambda_exponent(x, g.m1, g.n1, g.p1, g.q1)) - 1
        pieces[side] = (a, b)

    def f(e: np.ndarray) -> np.ndarray:
        ne = float(np.sqrt(e @ e))
        a, b = pieces["out" if ne > 1 else "in"]
        N = 1 + 2 * g.s_m * np.arctan(g.s_n * ne ** (g.s_r if ne >= 1 else 1.0)) / np.pi
        m = np.abs(e)
        return -N * np.sign(e) * (g.k_a * m**a + g.k_b * m**b)

    e, t = np.asarray(e0, dtype=float), 0.0
    while t < t_max:
        if np.sqrt(e @ e) < 1e-6:
            return t
        k1 = f(e)
        k2 = f(e + dt / 2 * k1)
        k3 = f(e + dt / 2 * k2)
        k4 = f(e + dt * k3)
        e, t = e + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), t + dt
    return float("nan")


@lru_cache(maxsize=16)
def _worst_sliding(gains: tuple) -> tuple[float, float]:
    g = SurfaceGains(*gains)
    starts = [np.full(7, x) for x in SLIDING_STARTS] + [np.r_[10.0, np.zeros(6)]]
    times = [sliding_time(g, e0) for e0 in starts]
    k = int(np.nanargmax(times)) if np.isfinite(times).any() else 0
    return float(np.max(times)), float(np.linalg.norm(starts[k]))


def surface_gains(values: dict) -> SurfaceGains:
    import dataclasses

    return SurfaceGains(
        **{f.name: values[f"dobftsmc.{f.name}"] for f in dataclasses.fields(SurfaceGains)}
    )


def worst_sliding(values: dict) -> tuple[float, float]:
    """(largest sliding time over SLIDING_STARTS and e1(0) = (10, 0, ..), its ||e1(0)||)."""
    import dataclasses

    g = surface_gains(values)
    return _worst_sliding(tuple(getattr(g, f.name) for f in dataclasses.fields(g)))


# ----------------------------------------------------------------------------- breaks
def offset(run: Run, var: str, amount: float, since: float = -np.inf, until: float = np.inf,
           comp: int | None = 0, trial: int | None = None) -> Run:  # fmt: skip
    """``run`` with ``amount`` added to component ``comp`` of ``var`` on [since, until]
    (every trial, or only ``trial``)."""
    da = run.dataset[var]
    m = (da.time >= since) & (da.time <= until)
    cdim = f"{var}_component"
    if comp is not None and cdim in da.dims:
        m = m & (da[cdim] == da[cdim].values[comp])
    if trial is not None and "trial" in da.dims:
        m = m & (da.trial == da.trial.values[trial])
    return perturb(run, **{var: (da + xr.where(m, amount, 0.0)).transpose(*da.dims)})


def scale(run: Run, var: str, factor: float, comp: int | None = 0,
          trial: int | None = None) -> Run:  # fmt: skip
    """``run`` with component ``comp`` of ``var`` (one trial or all) times ``factor``."""
    da = run.dataset[var]
    m = xr.ones_like(da, dtype=bool)
    cdim = f"{var}_component"
    if comp is not None and cdim in da.dims:
        m = m & (da[cdim] == da[cdim].values[comp])
    if trial is not None and "trial" in da.dims:
        m = m & (da.trial == da.trial.values[trial])
    return perturb(run, **{var: xr.where(m, da * factor, da).transpose(*da.dims)})


def _with(runs: RunMap, name: str, fn: Callable[[Run], Run]) -> RunMap:
    out = dict(runs)
    out[name] = fn(runs[name])
    return out


def _late(runs: RunMap, name: str, until: float, amount: float) -> RunMap:
    """Settling delayed: joint 1's error held ``amount`` out until ``until``."""
    return _with(runs, name, lambda r: offset(r, "e", amount, until=until))


# ----------------------------------------------------------------------------- checks
def _fmt_exits(ex: list[tuple[float, float]]) -> str:
    return ", ".join(f"{a:.3f}-{b:.3f} s" for a, b in ex) or "none"


def observer_checks() -> list[Check]:
    """Sec. 4.1 (Figs. 4-5): the standalone observer on x_d(t)."""
    b0, b1 = OBS_BANDS

    def fig4(runs: RunMap) -> np.ndarray:
        return observer_settling(runs["fig4"].dataset, b0)

    def fig5_ratio(runs: RunMap) -> np.ndarray:
        tds = np.asarray(runs["fig5"].values["T_ds"], dtype=float)
        return observer_settling(runs["fig5"].dataset, b0) / tds

    def fig5_fine(runs: RunMap) -> float:
        tds = np.asarray(runs["fig5"].values["T_ds"], dtype=float)
        return float(np.max(observer_settling(runs["fig5"].dataset, b1) / tds))

    def first_late(runs: RunMap) -> RunMap:  # trial 0 settles after 1.2 T_d
        return _with(runs, "fig4", lambda r: offset(r, "e_d", 2 * b0, until=1.2 * T_D_SEC41,
                                                    comp=None, trial=0))  # fmt: skip

    return [
        Check(
            claim="The observer settles before T_d from every initial state",
            source="Sec. 4.1, Fig. 4",
            measure=lambda r: float(np.max(fig4(r))),
            rule=at_most(T_D_SEC41, "before T_d: every settling time < T_d", strict=True),
            needs=("fig4",),
            unit="s",
            published=f"< T_d = {T_D_SEC41:g} s",
            note=lambda r, x: (
                f"largest of six settling times of |e_d| into {b0:g} (NaN: one never "
                f"settles); into {b1:g}: largest "
                f"{np.max(observer_settling(r['fig4'].dataset, b1)):.3f} s"
            ),
            breaks=first_late,
        ),
        Check(
            claim="The settling time is about the same whatever the initial state",
            source="Sec. 4.1, Fig. 4",
            measure=lambda r: float(np.ptp(fig4(r))),
            rule=at_most(0.25 * T_D_SEC41, "'approximately the same': spread <= T_d/4"),
            needs=("fig4",),
            unit="s",
            published="approximately the same",
            note=lambda r, x: (
                f"spread (max - min) of the six settling times, range "
                f"{np.min(fig4(r)):.3f}-{np.max(fig4(r)):.3f} s; the paper gives no number, so "
                "the band is ours (a quarter of T_d)"
            ),
            breaks=lambda r: _with(
                r, "fig4", lambda x: offset(x, "e_d", 2 * b0, until=0.9, comp=None, trial=0)
            ),  # fmt: skip
        ),
        Check(
            claim="The observer settles before each predefined T_d in {0.5, 1.5, 3, 5, 8, 10} s",
            source="Sec. 4.1, Fig. 5",
            measure=lambda r: float(np.max(fig5_ratio(r))),
            rule=at_most(1.0, "within T_d: settling / T_d < 1 for every T_d", strict=True),
            needs=("fig5",),
            unit="x T_d",
            published="< 1",
            note=lambda r, x: (
                f"largest settling / T_d over the six T_d (band {b0:g}); into "
                f"{b1:g}: largest ratio {fig5_fine(r):.3f} (NaN: a run never enters that band)"
            ),
            breaks=lambda r: _with(
                r, "fig5", lambda x: offset(x, "e_d", 2 * b0, until=0.6, comp=None, trial=0)
            ),  # fmt: skip
        ),
        Check(
            claim="The larger T_d, the longer the observer takes",
            source="Sec. 4.1, Fig. 5",
            measure=lambda r: float(np.min(np.diff(observer_settling(r["fig5"].dataset, b0)))),
            rule=at_least(0.0, "'the larger T_d, the more time': settling times increase", True),
            needs=("fig5",),
            unit="s",
            published="increasing",
            note=lambda r, x: (
                "smallest step between consecutive settling times (T_d = 0.5 .. "
                "10 s): " + " < ".join(f"{v:.2f}" for v in observer_settling(r["fig5"].dataset, b0))
            ),
            breaks=lambda r: _with(r, "fig5", _last_like_previous),
        ),
    ]


def _last_like_previous(run: Run) -> Run:
    """The T_d = 10 s run replaced by the T_d = 8 s run (no slower)."""
    da = run.dataset.e_d
    new = da.copy(data=np.asarray(da.values).copy())
    new[-1] = da[-2].values
    return perturb(run, e_d=new)


def tracking_checks() -> list[Check]:
    """Sec. 4.2 (Figs. 6-10): tracking, the observer in the loop, the sliding surface."""
    dob = arm("dobftsmc")
    names = tuple(arm(c) for c in CONTROLLERS)
    T_d = float(PRINTED["T_d"])
    t_r = max(PRINTED["T_d"], PRINTED["T_r"])

    def settle_all(runs: RunMap) -> dict[str, float]:
        """||e1|| settling into 1e-2 rad per controller."""
        return {LABELS[c]: norm_settle(runs[arm(c)].dataset) for c in CONTROLLERS}

    def obs_note(r: RunMap, x: float) -> str:
        o = observer_times(r[dob].dataset)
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

    def faster(runs: RunMap) -> float:
        s = settle_all(runs)
        return s["DOBFTSMC"] / min(s["FTSMC"], s["ANFTSMC"])

    def steady(runs: RunMap) -> float:
        v = {c: tail_rms(runs[arm(c)].dataset) for c in CONTROLLERS}
        return v["dobftsmc"] / min(v["ftsmc"], v["anftsmc"])

    def converge(runs: RunMap) -> float:
        return float(np.max(list(settle_all(runs).values())))

    return [
        Check(
            claim="DOBFTSMC accomplishes the tracking in about 1.2 s",
            source="Sec. 4.2, Fig. 6",
            measure=lambda r: track_time(r[dob].dataset),
            rule=about(1.2, words="'approximately 1.2 seconds': 1.2 s +-25 %"),
            needs=(dob,),
            unit="s",
            published=1.2,
            note=lambda r, x: (
                f"time after which every |e1i| stays within {TRACK_BANDS[0]:g} rad "
                f"(into {TRACK_BANDS[1]:g} rad: "
                f"{track_time(r[dob].dataset, TRACK_BANDS[1]):.3f} s). Our q_d and e1(0) are "
                "not Ref. [43]'s"
            ),
            breaks=lambda r: _late(r, dob, 2.0, 2 * TRACK_BANDS[0]),
            spread=True,
        ),
        Check(
            claim="The observer reconstructs the lumped uncertainty within a short time",
            source="Sec. 4.2, Fig. 7",
            measure=lambda r: float(observer_times(r[dob].dataset)["settle"]),
            rule=at_most(T_d, f"'within a predetermined time': <= T_d = {T_d:g} s"),
            needs=(dob,),
            unit="s",
            published=f"extremely short (T_d = {T_d:g} s)",
            note=obs_note,
            breaks=lambda r: _with(
                r,
                dob,
                lambda x: offset(
                    x, "f_hat", 0.5 * float(observer_times(x.dataset)["scale"]), until=1.5 * T_d
                ),
            ),  # fmt: skip
            spread=True,
        ),
        Check(
            claim="The sliding variable reaches s = 0 within t_r = max(T_d, T_r) (as printed)",
            source="Sec. 4.2, Fig. 6(c); Theorem 3",
            measure=lambda r: reaching_time(r[dob].dataset),
            rule=at_most(t_r, f"fixed-time reaching: ||s|| in {S_BAND:g} within max(T_d, T_r)"),
            needs=(dob,),
            unit="s",
            published=t_r,
            note=lambda r, x: (
                f"time after which ||s|| stays within {S_BAND:g} rad/s; the printed "
                f"T_r = {PRINTED['T_r']:.3f} s is a one-joint bound, not a bound for 7 joints "
                "(eqs. 40-41 drop Lemma 1's n^(1-w)): the review measured 3.72 s on our vector "
                f"field{_corrected('T_r')}. ||s(0)|| = "
                f"{reaching_regimes(r[dob].dataset)['norm_s0']:.3f}"
            ),
            breaks=lambda r: _with(
                r, dob, lambda x: offset(x, "norm_s", 5 * S_BAND, until=t_r + 0.5, comp=None)
            ),  # fmt: skip
            spread=True,
        ),
        Check(
            claim="All three controllers converge in finite time",
            source="Sec. 4.2, Figs. 6, 8, 9",
            measure=converge,
            rule=at_most(
                4.0,
                "converged: ||e1|| stays within 1e-2 rad over at least the last 1 s of the 5 s run",
            ),  # fmt: skip
            needs=names,
            unit="s",
            published="all converge",
            note=lambda r, x: (
                f"largest settling of ||e1|| into {TRACK_BANDS[0]:g} rad: "
                + ", ".join(f"{k} {v:.3f} s" for k, v in settle_all(r).items())
            ),
            breaks=lambda r: _with(
                r, arm("ftsmc"), lambda x: offset(x, "e", 5 * TRACK_BANDS[0], since=4.5)
            ),  # fmt: skip
            spread=True,
        ),
        Check(
            claim="DOBFTSMC converges faster than FTSMC and ANFTSMC",
            source="Sec. 4.2, Fig. 10",
            measure=faster,
            rule=at_most(1.0, "faster: DOBFTSMC's settling / the faster baseline's < 1", True),
            needs=names,
            unit="x",
            published="< 1",
            note=lambda r, x: (
                f"||e1|| into {TRACK_BANDS[0]:g} rad: "
                + ", ".join(f"{k} {v:.3f} s" for k, v in settle_all(r).items())
            ),
            breaks=lambda r: _late(r, dob, 1.2 * converge(r) + 0.2, 2 * TRACK_BANDS[0]),
            spread=True,
        ),
        Check(
            claim="DOBFTSMC has higher steady-state accuracy than FTSMC and ANFTSMC",
            source="Sec. 4.2, Fig. 10",
            measure=steady,
            rule=at_most(
                1.0, "higher accuracy: DOBFTSMC's tail RMS / the best baseline's < 1", True
            ),
            needs=names,
            unit="x",
            published="< 1",
            note=lambda r, x: (
                f"RMS of ||e1|| over the last {TAIL:g} s: "
                + ", ".join(
                    f"{LABELS[c]} {tail_rms(r[arm(c)].dataset):.3g} rad" for c in CONTROLLERS
                )
            ),  # fmt: skip
            breaks=lambda r: _with(
                r, dob, lambda x: scale(x, "e", 2.0 / max(steady(r), 1e-12), comp=None)
            ),
            spread=True,
        ),
    ]


def ranking_checks() -> list[Check]:
    """Sec. 4.2, Tables 4-6: DOBFTSMC lowest on every joint, per metric."""
    names = tuple(arm(c) for c in CONTROLLERS)
    out = []
    for metric, (table, unit) in TABLE_KEYS.items():
        pub_ok = all(
            PUBLISHED[metric]["dobftsmc"][j]
            < min(PUBLISHED[metric]["ftsmc"][j], PUBLISHED[metric]["anftsmc"][j])
            for j in range(7)
        )
        var = "u" if metric == "EC" else "e"

        def note(r: RunMap, x: float, metric: str = metric, unit: str = unit) -> str:
            w = wins(r, metric)
            won = ", ".join(f"q{j + 1}" for j in range(7) if w[j]) or "no joint"
            lost = ", ".join(f"q{j + 1}" for j in range(7) if not w[j]) or "none"
            return f"{metric} [{unit}] per joint over [0, t_f]; lowest on {won}; not on {lost}"

        def worse(r: RunMap, var: str = var, metric: str = metric) -> RunMap:
            # DOBFTSMC's joint-1 error (or torque) large enough to lose joint 1
            v = {c: joint_metric(r[arm(c)].dataset, metric)[0] for c in CONTROLLERS}
            f = 2.0 * max(v["ftsmc"], v["anftsmc"]) / max(v["dobftsmc"], 1e-300)
            f = f if metric != "EC" else np.sqrt(f)
            return _with(r, arm("dobftsmc"), lambda x: scale(x, var, max(f, 2.0)))

        out.append(
            Check(
                claim=f"DOBFTSMC has the lowest {metric} on every joint",
                source=f"Sec. 4.2, {table}",
                measure=lambda r, metric=metric: float(np.sum(wins(r, metric))),
                rule=at_least(7, "'lower ... than the other two controllers': all 7 joints"),
                needs=names,
                unit="joints of 7",
                published="7/7 joints"
                + ("" if pub_ok else " (not so in the printed table itself)"),
                note=note,
                breaks=worse,
                spread=True,
            )
        )
    return out


def theorem_checks() -> list[Check]:
    """Theorem 3's bounds as printed: labelled 'not a bound (as printed)'."""
    dob = arm("dobftsmc")
    t_s = float(PRINTED["t_s"])
    T_s = float(PRINTED["T_s"])

    def note_Ts(r: RunMap, x: float) -> str:
        worst, e0 = worst_sliding(dict(r[dob].values))
        return (
            f"NOT A BOUND (as printed): T_s = max(T_d, T_r) + t_s = {T_s:.3f} s uses one-joint "
            "T_r and t_s (eqs. 33 and 38 switch exponents on the vector norm; eqs. 40 and 43 "
            "drop Lemma 1's n^(1-w)). Ours: settling of ||e1|| into "
            f"{TRACK_BANDS[1]:g} rad; measured sliding phase alone on our vector field: "
            f"{worst:.2f} s from ||e1(0)|| = {e0:.3g} rad against t_s = {t_s:.2f} s (next row)"
            + (f"; corrected n-joint bound T_s = {CORRECTED['T_s']:.2f} s" if CORRECTED else "")
        )

    return [
        Check(
            claim="Tracking errors settle within T_s <= t_r + t_s (Theorem 3 as printed)",
            source="Sec. 3.3, Theorem 3",
            measure=lambda r: norm_settle(r[dob].dataset, TRACK_BANDS[1]),
            rule=at_most(T_s, "T_s of Theorem 3 with Table 2's gains, as printed"),
            needs=(dob,),
            unit="s",
            published=T_s,
            note=note_Ts,
            breaks=lambda r: _late(r, dob, T_s + 0.1, 2 * TRACK_BANDS[1]),
        ),
        Check(
            claim="The sliding phase ends within t_s (eq. 44) from any e1(0)",
            source="Sec. 3.3, eq. (44)",
            measure=lambda r: worst_sliding(dict(r[dob].values))[0],
            rule=at_most(t_s, f"fixed time: every sliding time <= t_s = {t_s:.3g} s (Table 2)"),
            needs=(dob,),
            unit="s",
            published=t_s,
            note=lambda r, x: (
                "largest time of e1' = -N(e1)(k_a sig^a + k_b sig^b) (exponents on "
                f"||e1||) to ||e1|| < 1e-6 from e1(0) = x (1, .., 1), x in {SLIDING_STARTS} rad, "
                "and (10, 0, .., 0) rad. NOT A BOUND (as printed): eq. (44) is the one-joint "
                "bound of Theorem 1"
            ),
            breaks=lambda r: _with(
                r,
                dob,
                lambda x: perturb(
                    x,
                    values={
                        "dobftsmc.k_a": 0.3 * x.values["dobftsmc.k_a"],
                        "dobftsmc.k_b": 0.3 * x.values["dobftsmc.k_b"],
                    },
                ),
            ),  # fmt: skip
        ),
    ]


def montecarlo_checks() -> list[Check]:
    """Sec. 4.3 (Figs. 11-14): the 30 Monte Carlo trials."""
    T_d = float(PRINTED["T_d"])
    mc = "montecarlo"

    def clip_early(run: Run) -> Run:  # no initial transient: |u| clipped to the late peak
        ds = run.dataset
        t = ds.time
        late = abs(ds.u).where(t >= LATE).max(("time", "u_component"))
        return perturb(run, u=xr.where(t <= EARLY, ds.u.clip(-late, late), ds.u)
                       .transpose(*ds.u.dims))  # fmt: skip

    return [
        Check(
            claim="Every Monte Carlo trial stays on track (masses +-10 %, Weierstrass disturbance)",
            source="Sec. 4.3, Figs. 11-12",
            measure=lambda r: mc_final(r[mc].dataset),
            rule=at_most(
                ON_TRACK,
                f"'stable tracking': ||e1|| < {ON_TRACK:g} rad over the last "
                "1 s in every trial, none stopped",
            ),  # fmt: skip
            needs=(mc,),
            unit="rad",
            published="stable tracking",
            note=lambda r, x: (
                f"max over {r[mc].dataset.sizes['trial']} trials of ||e1|| over "
                "the last 1 s (NaN: a trial stopped)"
            ),
            breaks=lambda r: _with(
                r, mc, lambda x: offset(x, "e", 5 * ON_TRACK, since=4.0, trial=0)
            ),
        ),
        Check(
            claim="The error curves of the trials nearly coincide",
            source="Sec. 4.3, Figs. 11-12",
            measure=lambda r: mc_spread(r[mc].dataset)[0],
            rule=at_most(
                COINCIDE, f"'almost coincident': std over trials <= {COINCIDE:.0%} of ||e1(0)||"
            ),  # fmt: skip
            needs=(mc,),
            unit="x ||e1(0)||",
            published="almost coincident",
            note=lambda r, x: (
                "max over time of the std over trials of ||e1|| (at t = "
                f"{mc_spread(r[mc].dataset)[1]:.3f} s) / ||e1(0)|| = "
                f"{mc_spread(r[mc].dataset)[2]:.3f} rad"
            ),
            breaks=lambda r: _with(r, mc, lambda x: scale(x, "e", 3.0, comp=None, trial=0)),
        ),
        Check(
            claim="The lumped uncertainty is reconstructed in every Monte Carlo trial",
            source="Sec. 4.3, Fig. 13",
            measure=lambda r: float(np.max(mc_observer(r[mc].dataset))),
            rule=at_most(T_d, f"within the predefined time: <= T_d = {T_d:g} s in every trial"),
            needs=(mc,),
            unit="s",
            published=f"<= T_d = {T_d:g} s",
            note=lambda r, x: (
                f"largest over trials of the Fig. 7 measure (||f_true - f_hat|| "
                f"within {F_BAND:.0%} of max ||f_true||); median "
                f"{np.median(mc_observer(r[mc].dataset)):.3f} s"
            ),
            breaks=lambda r: _with(
                r,
                mc,
                lambda x: offset(
                    x,
                    "f_hat",
                    0.5 * float(observer_times(x.dataset.isel(trial=0))["scale"]),
                    until=1.5 * T_d,
                    trial=0,
                ),
            ),  # fmt: skip
        ),
        Check(
            claim="The control input is comparatively large at the beginning",
            source="Sec. 4.3, Fig. 14",
            measure=lambda r: float(np.min(early_late(r[mc].dataset))),
            rule=at_least(
                LARGE,
                f"'comparatively large': peak |u| over t <= {EARLY:g} s at least "
                f"{LARGE:g} x the peak over t >= {LATE:g} s, in every trial",
            ),  # fmt: skip
            needs=(mc,),
            unit="x",
            published="large at first",
            note=lambda r, x: (
                f"smallest over the {r[mc].dataset.sizes['trial']} trials of Fig. 14 "
                "of the ratio early/late peak |u_i|; median "
                f"{np.median(early_late(r[mc].dataset)):.2f}"
            ),
            breaks=lambda r: _with(r, mc, clip_early),
        ),
    ]


def all_checks() -> list[Check]:
    return (
        observer_checks()
        + tracking_checks()[:2]
        + ranking_checks()
        + tracking_checks()[2:]
        + theorem_checks()
        + montecarlo_checks()
    )
