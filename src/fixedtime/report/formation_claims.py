"""The formation paper's claims (spacecraft-formation-se3-fuzzy, Sec. 4) as checks that can
fail, all read on the run ``figs`` (formation/figs3-6) of
:data:`fixedtime.report.formation.PAPER`.

The paper claims **practical finite-time** convergence (Theorem 3: into residual sets in
finite time), **not fixed-time**. Its simulation claims: attitude and rate errors within
2e-3 deg and 4e-4 deg/s "within 30 s" (the time actually reached is the measure), the same
bounds in steady state, the position transient "within 85 s" (within, and about), S4 the
least accurate and its initial error the largest (as the text explains it), inputs within
10 N and 1 N m. Gap-filling choices: docs/assumptions.md (Formation); the reading of the
paper: docs/papers/formation-notes.md.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from fixedtime.analysis.formation import last_exceedance
from fixedtime.plants.spacecraft import tetrahedron_offsets
from fixedtime.report.claims import (
    ABOUT,
    Check,
    Run,
    RunMap,
    TrialRun,
    about,
    at_least,
    at_most,
    perturb,
)
from fixedtime.report.signals import offset_after, replaced, scaled, time_of

LABEL = "practical finite-time (Theorem 3), not fixed-time"
ATT_TOL = 2e-3  # deg, Sec. 4: |Phi_i^k| <= 2e-3 deg
RATE_TOL = 4e-4  # deg/s, Sec. 4: |Delta omega_i^k| <= 4e-4 deg/s
ATT_BY = 30.0  # s, "fall to the tolerance within 30 s"
POS_BY = 85.0  # s, "rapid transient behavior within 85 s"
POS_BAND = 1e-3  # m: the position transient is over once max_k |phi^k| <= 1 mm for good
STEADY = 30.0  # s: the steady-state window is the last 30 s of the run
FORCE_MAX, TORQUE_MAX = 10.0, 1.0  # N, N m (Sec. 4)
SLACK = 1e-9  # relative, round-off of the radial saturation

# the claims by the names the template reads them by
CLAIMS = {
    "att_within": f"Attitude errors fall below {ATT_TOL:g} deg within {ATT_BY:g} s",
    "rate_within": f"Angular velocity errors fall below {RATE_TOL:g} deg/s within {ATT_BY:g} s",
    "att_steady": f"Attitude errors bounded by {ATT_TOL:g} deg (steady state)",
    "rate_steady": f"Angular velocity errors bounded by {RATE_TOL:g} deg/s (steady state)",
    "pos_within": f"Position errors converge within {POS_BY:g} s",
    "pos_about": f"The position transient lasts about {POS_BY:g} s",
    "s4_least": "S4 is the least accurate in position (steady state)",
    "s4_initial": "S4's initial translational error is the largest (the text's explanation)",
    "force": f"Control forces within {FORCE_MAX:g} N",
    "torque": f"Control torques within {TORQUE_MAX:g} N m",
}


# ----------------------------------------------------------------------------- measures
def components(run: Run, var: str) -> np.ndarray:
    """``var`` as (follower, time, component)."""
    da = run.dataset[var]
    comp = [d for d in da.dims if d not in ("time", "follower")]
    return np.asarray(da.transpose("follower", "time", *comp).values, float)


def attitude_deg(run: Run) -> np.ndarray:
    """max_k |Phi_i^k| in deg, (follower, time)."""
    return np.degrees(np.abs(components(run, "eta")[..., :3]).max(-1))


def rate_deg(run: Run) -> np.ndarray:
    """max_k |omega_tilde_i^k| in deg/s, (follower, time)."""
    return np.degrees(np.abs(components(run, "V_rel")[..., :3]).max(-1))


def position_m(run: Run) -> np.ndarray:
    """max_k |phi_i^k| in m, (follower, time)."""
    return np.abs(components(run, "eta")[..., 3:]).max(-1)


def velocity_ms(run: Run) -> np.ndarray:
    """max_k |v_tilde_i^k| in m/s, (follower, time)."""
    return np.abs(components(run, "V_rel")[..., 3:]).max(-1)


def reached(run: Run, signal: np.ndarray, tol: float) -> np.ndarray:
    """Per follower, the last time ``signal`` exceeds ``tol`` (the time it is reached)."""
    t = time_of(run)
    return np.array([last_exceedance(t, s, tol) for s in signal])


def steady_max(run: Run, signal: np.ndarray) -> np.ndarray:
    """Per follower, max of ``signal`` over the last :data:`STEADY` s."""
    t = time_of(run)
    return signal[:, t >= t[-1] - STEADY].max(axis=-1)


def offsets(run: Run) -> np.ndarray:
    """The desired offsets R_if of the run's tetrahedron, (follower, 3)."""
    return np.asarray(tetrahedron_offsets(run.values.get("apex_height", "printed")))


def initial_offset_error(run: Run) -> np.ndarray:
    """|R_i/o(0) - R_if| per follower (the "initial translational errors" of Sec. 4)."""
    return np.linalg.norm(components(run, "relative_position")[:, 0] - offsets(run), axis=-1)


def peak_norm(run: Run, var: str) -> float:
    """max ||var_i|| over followers and time (an input's peak: ``force``, ``torque_cmd``)."""
    return float(np.linalg.norm(components(run, var), axis=-1).max())


def per_follower(values: np.ndarray, fmt: str = ".4g") -> str:
    """``S1 v1, S2 v2, ...``."""
    return ", ".join(f"S{i + 1} {v:{fmt}}" for i, v in enumerate(values))


# ----------------------------------------------------------------------------- breaks
ANGULAR = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])  # the attitude components of eta, V_rel


def add_after(var: str, t0: float, value: float, angular: bool = True) -> Callable:
    """``breaks``: ``value`` added to the angular (or linear) components of ``var`` from
    ``t0`` on."""
    step = value * (ANGULAR if angular else 1.0 - ANGULAR)
    return lambda r: replaced(r, "figs", lambda run: offset_after(run, var, t0, step))


def scale_var(var: str, factor: float) -> Callable:
    """``breaks``: ``var`` times ``factor``."""
    return lambda r: replaced(r, "figs", lambda run: scaled(run, var, factor))


def follower_changed(run: Run, var: str, follower: int, f: Callable) -> TrialRun:
    """``run`` with follower ``follower`` (1-based)'s ``var`` replaced by ``f`` of it."""
    da = run.dataset[var].copy(deep=True)
    at = {"follower": follower - 1}
    da[at] = f(np.asarray(da[at].values, float))
    return perturb(run, **{var: da})


def scale_follower(var: str, follower: int, factor: float) -> Callable:
    """``breaks``: one follower's ``var`` times ``factor``."""
    return lambda r: replaced(
        r, "figs", lambda run: follower_changed(run, var, follower, lambda v: v * factor)
    )


def s4_moved(r: RunMap) -> RunMap:
    """``breaks``: S4 started at its desired offset R_4f (zero initial error)."""

    def at_offset(run: Run) -> TrialRun:
        off = offsets(run)[3]
        return follower_changed(
            run, "relative_position", 4, lambda v: np.broadcast_to(off, v.shape)
        )

    return replaced(r, "figs", at_offset)


# ----------------------------------------------------------------------------- claims
SRC, NEED = "Sec. 4, Figs. 3-4", ("figs",)


def _reached_note(signal: Callable, tol: float, tail: str) -> Callable[[RunMap, float], str]:
    return lambda r, x: (
        "time actually reached: " + per_follower(reached(r["figs"], signal(r["figs"]), tol), ".1f")
        + tail
    )  # fmt: skip


def attitude_checks() -> list[Check]:
    """Sec. 4, Figs. 3-4: the attitude and rate tolerances, by 30 s and in steady state."""

    def last_above(signal: Callable, tol: float) -> Callable[[RunMap], float]:
        return lambda r: float(reached(r["figs"], signal(r["figs"]), tol).max())

    def steady(signal: Callable) -> Callable[[RunMap], float]:
        return lambda r: float(steady_max(r["figs"], signal(r["figs"])).max())

    def steady_note(signal: Callable, unit: str) -> Callable[[RunMap, float], str]:
        return lambda r, x: per_follower(steady_max(r["figs"], signal(r["figs"]))) + unit

    window = f"max over the last {STEADY:g} s, all followers"
    return [
        Check(
            claim=CLAIMS["att_within"], source=SRC, measure=last_above(attitude_deg, ATT_TOL),
            rule=at_most(
                ATT_BY, f"the last time max_k abs(Phi_i^k) > {ATT_TOL:g} deg, all followers"
            ),
            needs=NEED, unit="s", published=ATT_BY,
            note=_reached_note(attitude_deg, ATT_TOL, f" s; {LABEL}"),
            breaks=add_after("eta", ATT_BY, 1e-3), spread=True,
        ),
        Check(
            claim=CLAIMS["rate_within"], source=SRC, measure=last_above(rate_deg, RATE_TOL),
            rule=at_most(ATT_BY, f"the last time max_k abs(omega_tilde^k) > {RATE_TOL:g} deg/s"),
            needs=NEED, unit="s", published=ATT_BY,
            note=_reached_note(rate_deg, RATE_TOL, " s"),
            breaks=add_after("V_rel", ATT_BY, 1e-4), spread=True,
        ),
        Check(
            claim=CLAIMS["att_steady"], source=SRC, measure=steady(attitude_deg),
            rule=at_most(ATT_TOL, window), needs=NEED, unit="deg", published=ATT_TOL,
            note=steady_note(attitude_deg, " deg"), breaks=scale_var("eta", 10.0), spread=True,
        ),
        Check(
            claim=CLAIMS["rate_steady"], source=SRC, measure=steady(rate_deg),
            rule=at_most(RATE_TOL, window), needs=NEED, unit="deg/s", published=RATE_TOL,
            note=steady_note(rate_deg, " deg/s"), breaks=scale_var("V_rel", 10.0), spread=True,
        ),
    ]  # fmt: skip


def position_checks() -> list[Check]:
    """Sec. 4, Figs. 5-6: the 85 s transient, S4 the least accurate and why."""

    def pos_time(r: RunMap) -> float:
        return float(reached(r["figs"], position_m(r["figs"]), POS_BAND).max())

    def steady_mm(r: RunMap) -> str:
        return per_follower(1e3 * steady_max(r["figs"], position_m(r["figs"])), ".3g") + " mm"

    def s4_ratio(r: RunMap) -> float:
        pos = steady_max(r["figs"], position_m(r["figs"]))
        return float(pos[3] / pos[:3].max())

    def s4_initial(r: RunMap) -> float:
        e0 = initial_offset_error(r["figs"])
        return float(e0[3] / e0[:3].max())

    late = add_after("eta", POS_BY * (1 + ABOUT) + 5.0, 1e-2, angular=False)
    src = "Sec. 4, Figs. 5-6"
    return [
        Check(
            claim=CLAIMS["pos_within"], source=src, measure=pos_time,
            rule=at_most(
                POS_BY * (1 + ABOUT),
                f"within about {POS_BY:g} s: max_k abs(phi^k) <= {POS_BAND * 1e3:g} mm for good "
                f"by {POS_BY:g} s + {ABOUT:.0%}",
            ),
            needs=NEED, unit="s", published=POS_BY,
            note=lambda r, x: (
                "per follower: "
                + per_follower(reached(r["figs"], position_m(r["figs"]), POS_BAND), ".1f")
                + " s; steady max abs(phi) " + steady_mm(r)
            ),
            breaks=late, spread=True,
        ),
        Check(
            claim=CLAIMS["pos_about"], source=src, measure=pos_time,
            rule=about(
                POS_BY, words=f"'transient behavior within 85 s' read two-sided, +-{ABOUT:.0%}"
            ),
            needs=NEED, unit="s", published=POS_BY,
            note="the same measure as above, read as the transient's length",
            breaks=late, spread=True,
        ),
        Check(
            claim=CLAIMS["s4_least"], source="Sec. 4, Fig. 5", measure=s4_ratio,
            rule=at_least(
                1.0, "S4's max abs(phi) over the last 30 s above every other's", strict=True
            ),
            needs=NEED, unit="x", published="S4 poor",
            note=lambda r, x: "steady max abs(phi): " + steady_mm(r),
            breaks=scale_follower("eta", 4, 0.01), spread=True,
        ),
        Check(
            claim=CLAIMS["s4_initial"], source="Sec. 4", measure=s4_initial,
            rule=at_least(1.0, "norm(R_4(0) - R_4f) above every other's", strict=True),
            needs=NEED, unit="x", published="S4 largest",
            note=lambda r, x: (
                "norm(R_i(0) - R_if): " + per_follower(initial_offset_error(r["figs"]), ".3g")
                + " m"
            ),
            breaks=s4_moved,
        ),
    ]  # fmt: skip


def input_checks() -> list[Check]:
    """Sec. 4: the applied inputs within the saturation limits."""
    inputs = (  # (variable, limit, unit, symbol, what the note says first)
        ("force", FORCE_MAX, "N", "u_i", "the saturation guarantees it; "),
        ("torque", TORQUE_MAX, "N m", "tau_i", ""),
    )
    return [
        Check(
            claim=CLAIMS[var], source="Sec. 4 (saturation)",
            measure=lambda r, var=var: peak_norm(r["figs"], var),
            rule=at_most(limit * (1 + SLACK), f"max norm({sym}), applied, all followers"),
            needs=NEED, unit=unit, published=limit,
            note=lambda r, x, var=var, unit=unit, first=first: (
                f"{first}commanded peak {peak_norm(r['figs'], f'{var}_cmd'):.4g} {unit}"
            ),
            breaks=scale_var(var, 2.0), spread=True,
        )
        for var, limit, unit, sym, first in inputs
    ]  # fmt: skip


def checks() -> Sequence[Check]:
    """Every claim of the report, in the order of its claims table."""
    return attitude_checks() + position_checks() + input_checks()
