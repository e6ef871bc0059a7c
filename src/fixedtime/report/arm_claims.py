"""The arm paper's claims (manipulator-admittance-rbfnn, Sec. III-IV) as checks that can fail.

The paper prints no numbers for its simulations; its claims are qualitative. Each check
states one in the paper's words, reads it as a rule on a measurement of the named runs
(:data:`fixedtime.report.arm_admittance.PAPER`), and carries a ``breaks`` that violates it:

- Sec. IV-A, Fig. 2 (runs ``nsft`` and the TSMs of :data:`TSMS`): both converge, NS faster
  (TSM/NS settling ratio on the norm and on each joint, bands :data:`BANDS`) and with a
  smaller IAE;
- Theorem 1 (runs ``theorem``, unsaturated, and ``manifold``, started on S = 0): S reaches
  0 within T1 (eq. 35, printed and with lambda_max(M)), then |e_i| <= theta within T2 (eq. 38);
- Sec. IV-B, Figs. 3-5 (run ``inter``): q_r coincides with q_d, deviates under tau_e,
  returns; the arm tracks q_r; the torque stays within, and saturates at the beginning at,
  the 50 N m limit; the RBF networks approximate M and G; K6 bounds the lumped disturbance.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import jax.numpy as jnp
import numpy as np
import xarray as xr

from fixedtime.analysis.metrics import iae, settling_time
from fixedtime.bounds import ArmT1, ArmT2
from fixedtime.plants.arm2 import ArmParams, inertia_bounds, terms_along
from fixedtime.report.claims import Check, Rule, Run, RunMap, at_least, at_most, perturb
from fixedtime.report.signals import (
    abs_max,
    delayed,
    first_time,
    ratio,
    replaced,
    stretched,
    time_of,
    windowed,
)

BANDS = (1e-2, 1e-3)  # rad: settling bands reported for Fig. 2
# Fig. 2 baselines: run name -> label; the first (the tuned TSM) is the headline, the
# paper-style sign(s) TSM of ref. [9] is decided beside it
TSMS = {"tsm-fair": "TSM (tuned)", "tsm": "TSM (sign)"}


# ----------------------------------------------------------------------------- measures
def settle(ds: xr.Dataset, band: float) -> dict[str, float]:
    """Settling time of e into ``band`` per joint and of |e| (``norm``)."""
    st = settling_time(ds.e, band=band)
    out = {f"joint {j + 1}": float(st.isel(e_component=j)) for j in range(2)}
    out["norm"] = float(settling_time(ds.e, band=band, norm=True))
    return out


def iae_sum(run: Run) -> float:
    """IAE of e summed over the joints."""
    return float(iae(run.dataset.e).sum())


def deviation(run: Run) -> xr.DataArray:
    """|q_r - q_d| per joint."""
    ds = run.dataset
    return np.abs(ds.q_ref - ds.q_des.values)


def before(run: Run) -> float:
    """max |q_r - q_d| over the second before tau_e."""
    on = float(run.values["tau_e_on"])
    return abs_max(deviation(run), on - 1.0, on)


def peak(run: Run) -> float:
    """max |q_r - q_d| while tau_e acts."""
    v = run.values
    return abs_max(deviation(run), float(v["tau_e_on"]), float(v["tau_e_off"]))


def after_end(run: Run) -> float:
    """max |q_r - q_d| over the last second."""
    tf = float(time_of(run)[-1])
    return abs_max(deviation(run), tf - 1.0, tf)


def saturated(run: Run) -> np.ndarray:
    """Samples at which the commanded torque exceeds the limit on some joint."""
    limit = float(run.values["torque_limit"])
    return np.asarray((np.abs(run.dataset.u) > limit).any("u_component").values, bool)


def initial_episode_end(run: Run) -> float:
    """End of the saturation episode that starts at t = 0 (0 if unsaturated at t = 0, the
    horizon if saturated throughout), or NaN if the torque saturates again afterwards."""
    sat, t = saturated(run), time_of(run)
    if not sat[0]:
        return 0.0
    free = np.nonzero(~sat)[0]
    if len(free) == 0:
        return float(t[-1])
    end = free[0]
    return float(t[end]) if not sat[end:].any() else float("nan")


def true_arm(values: Mapping[str, Any]) -> ArmParams:
    """The true arm of a run (L x L_scale, as the scenario builds it)."""
    L = tuple(float(x) * float(s) for x, s in zip(values["L"], values["L_scale"], strict=True))
    return ArmParams(L=L, g=float(values["g"]), l2=float(values["l2"]))


def true_terms(run: Run) -> tuple[np.ndarray, np.ndarray]:
    """The true plant's M(q) (row-major, 4) and G(q) along the run."""
    q = jnp.asarray(run.dataset.q.transpose("time", ...).values, float)
    M, G = terms_along(true_arm(run.values), q)
    return np.asarray(M).reshape(len(q), 4), np.asarray(G)


def model_errors(run: Run, window: float = 1.0) -> tuple[float, float]:
    """Relative errors |G_hat - G| / |G| and |M_hat - M|_F / |M|_F, averaged over the last
    ``window`` seconds."""
    ds, t = run.dataset, time_of(run)
    late = t >= t[-1] - window
    M, G = true_terms(run)
    Gh, Mh = np.asarray(ds.G_hat.values), np.asarray(ds.M_hat.values)
    rel = lambda a, b: float(  # noqa: E731
        np.mean(np.linalg.norm(a[late] - b[late], axis=1) / np.linalg.norm(b[late], axis=1))
    )
    return rel(Gh, G), rel(Mh, M)


def inertia(values: Mapping[str, Any]) -> tuple[float, float]:
    """lambda_min(M), lambda_max(M) over q2 of the run's true arm (eq. 34-35)."""
    return inertia_bounds(true_arm(values))


# ----------------------------------------------------------------------------- Fig. 2
def _slower(runs: RunMap) -> RunMap:
    """The NS transient three times slower."""
    return replaced(runs, "nsft", lambda r: stretched(r, "e", 3.0))


def _norm_note(tsm: str, label: str, band: float) -> Callable[[RunMap, float], str]:
    def note(r: RunMap, x: float) -> str:
        a, b = settle(r["nsft"].dataset, band), settle(r[tsm].dataset, band)
        return (
            f"settling of |e| into {band:g} rad: NS {a['norm']:.3f} s, {label} "
            f"{b['norm']:.3f} s; per joint NS {a['joint 1']:.3f} / {a['joint 2']:.3f} s, "
            f"{label} {b['joint 1']:.3f} / {b['joint 2']:.3f} s. 'Faster' (no number) read "
            "as TSM/NS settling > 1 on the norm; inside |e_i| <= theta the NS manifold is "
            "only asymptotic (eq. 39-40)"
        )

    return note


def _joint_ratios(r: RunMap, tsm: str, band: float) -> tuple[float, float]:
    a, b = settle(r["nsft"].dataset, band), settle(r[tsm].dataset, band)
    return ratio(b["joint 1"], a["joint 1"]), ratio(b["joint 2"], a["joint 2"])


def _joint_note(tsm: str, label: str) -> Callable[[RunMap, float], str]:
    def note(r: RunMap, x: float) -> str:
        parts = [
            f"{band:g} rad: joint 1 {j1:.3f}, joint 2 {j2:.3f}"
            for band in BANDS
            for j1, j2 in [_joint_ratios(r, tsm, band)]
        ]
        return (
            f"smallest {label}/NS settling ratio over joints and bands ({'; '.join(parts)}); "
            "below 1 means that joint settles sooner under TSM"
        )

    return note


def _comparison_checks(tsm: str, label: str) -> list[Check]:
    """The comparative claims of Sec. IV-A against one TSM run (``tsm``)."""
    common = dict(
        source="Sec. IV-A, Fig. 2",
        needs=("nsft", tsm),
        unit=f"x ({label}/NS)",
        breaks=_slower,
        spread=True,
    )
    checks = [
        Check(
            claim=f"NS converges faster than {label} (|e| into {band:g} rad)",
            measure=lambda r, band=band: ratio(
                settle(r[tsm].dataset, band)["norm"], settle(r["nsft"].dataset, band)["norm"]
            ),
            rule=at_least(1.0, "faster: TSM/NS settling > 1", strict=True),
            published="faster (no number given)",
            note=_norm_note(tsm, label, band),
            **common,
        )
        for band in BANDS
    ]
    checks.append(
        Check(
            claim=f"NS converges faster than {label} on each joint (both bands)",
            measure=lambda r: float(np.min([_joint_ratios(r, tsm, b) for b in BANDS])),
            rule=at_least(1.0, "faster on every joint: each TSM/NS ratio > 1", strict=True),
            published="faster (no number given)",
            note=_joint_note(tsm, label),
            **common,
        )
    )
    checks.append(
        Check(
            claim=f"NS has a smaller accumulated tracking error than {label} (IAE, both joints)",
            measure=lambda r: ratio(iae_sum(r[tsm]), iae_sum(r["nsft"])),
            rule=at_least(1.0, "better tracking: TSM/NS IAE > 1", strict=True),
            published="better tracking (no number given)",
            note=lambda r, x: (
                f"IAE summed over joints: NS {iae_sum(r['nsft']):.4f} rad s, "
                f"{label} {iae_sum(r[tsm]):.4f} rad s"
            ),
            **common,
        )
    )
    return checks


def fig2_checks(tsms: Mapping[str, str], t_final: float) -> list[Check]:
    """Sec. IV-A: both converge; NS faster and better than each TSM in ``tsms`` (run name
    -> label)."""
    names = ("nsft", *tsms)
    first = next(iter(tsms))

    def worst(r: RunMap) -> float:
        return float(np.max([settle(r[n].dataset, 1e-3)["norm"] for n in names]))  # NaN wins

    converge = Check(
        claim="Both controllers converge the angle tracking error",
        source="Sec. IV-A, Fig. 2",
        measure=worst,
        rule=at_most(t_final, f"|e| settles into 1e-3 rad within the {t_final:g} s run"),
        needs=names,
        unit="s",
        published="both converge",
        note=lambda r, x: (
            "settling of |e| into 1e-3 rad: "
            + ", ".join(f"{n} {settle(r[n].dataset, 1e-3)['norm']:.3f} s" for n in names)
        ),
        # the first TSM keeps a 0.01 rad offset after 2 s
        breaks=lambda r: replaced(
            r, first, lambda x: windowed(x, "e", 2.0, np.inf, lambda v: v + 0.01)
        ),
        spread=True,
    )
    out = [converge]
    for name, label in tsms.items():
        out += _comparison_checks(name, label)
    return out


# ----------------------------------------------------------------------------- Theorem 1
def _t1_model(values: Mapping[str, Any], lmin: float, lmax: float) -> dict[str, float]:
    """The model in use for :class:`ArmT1`: its lumped L1-L3 where ArmT1 takes them
    (computing lambda(M) itself), else lambda_min(M), lambda_max(M) computed here."""
    if "L1" in ArmT1.keys:
        L = true_arm(values).L
        return {"L1": L[0], "L2": L[1], "L3": L[2]}
    return {"lambda_min_M": lmin, "lambda_max_M": lmax}


def theorem_bounds(values: Mapping[str, Any]) -> dict[str, float]:
    """T1 with lambda_min(M) as printed and with lambda_max(M) (eq. 35), T2 (eq. 38), and
    lambda_min(M), lambda_max(M), at the run's gains (the smaller joint's gain)."""
    v = values
    lmin, lmax = inertia(v)
    k = dict(
        K3=min(v["nsft.K3"]), K4=min(v["nsft.K4"]), beta1=v["nsft.beta1"], beta2=v["nsft.beta2"]
    )
    k.update(_t1_model(v, lmin, lmax))
    t2 = ArmT2(
        K1=min(v["nsft.K1"]),
        K2=min(v["nsft.K2"]),
        rho=v["nsft.rho"],
        alpha=v["nsft.alpha"],
        theta=float(v["nsft.theta"]),
    ).bound()
    return {
        "t1_printed": ArmT1(**k, eig="min").bound(),
        "t1_max": ArmT1(**k, eig="max").bound(),
        "t2": t2,
        "lambda_min": lmin,
        "lambda_max": lmax,
    }


def reach_time(run: Run, s_tol: float) -> float:
    """First time from which |S_i| <= ``s_tol`` for good."""
    ok = (np.abs(run.dataset.s) <= s_tol).all("s_component").values
    return first_time(ok, time_of(run))


def band_time(run: Run, theta: float) -> float:
    """First time from which |e_i| <= ``theta`` for good."""
    ok = (np.abs(run.dataset.e) <= theta).all("e_component").values
    return first_time(ok, time_of(run))


def _stage2_note(theta: float, s_tol: float) -> Callable[[RunMap, float], str]:
    def note(r: RunMap, x: float) -> str:
        run = r["manifold"]
        e10 = float(np.abs(run.dataset.e.isel(time=0, e_component=0)))
        return (
            f"run started on S = 0 (q'(0) from eq. 20, |e_1(0)| = {e10:.3f} "
            f"> theta = {theta:g} rad), unsaturated, no disturbance: |S_i| <= {s_tol:g} "
            f"from {reach_time(run, s_tol):.3f} s, |e_i| <= theta for good from "
            f"{band_time(run, theta):.3f} s. On the Fig. 2 run e enters the band before S "
            "reaches 0, so that run cannot test stage 2"
        )

    return note


def theorem_checks(values: Mapping[str, Any], s_tol: float = 1e-3) -> list[Check]:
    """Theorem 1 on the unsaturated, undisturbed true-model loop: S reaches 0 within T1
    (eq. 35, run ``theorem``), then from S = 0 |e_i| <= theta within T2 (eq. 38, run
    ``manifold``, started on S = 0 with |e_1(0)| > theta)."""
    theta = float(values["nsft.theta"])
    b = theorem_bounds(values)
    t1_printed, t1_max, t2 = b["t1_printed"], b["t1_max"], b["t2"]
    eig = (
        f"lambda(M) in [{b['lambda_min']:.4f}, {b['lambda_max']:.4f}] kg m^2 over q2 for the "
        "model in use"
    )
    stage1 = dict(
        source="Theorem 1, stage 1",
        measure=lambda r: reach_time(r["theorem"], s_tol),
        needs=("theorem",),
        unit="s",
        breaks=lambda r: replaced(r, "theorem", lambda x: delayed(x, "s", t1_max + 0.5)),
        spread=True,
    )
    return [
        Check(
            claim="S reaches the manifold within T1 (eq. 35, lambda_min(M) as printed)",
            rule=at_most(t1_printed, "within T1: a one-sided bound"),
            published=t1_printed,
            note=lambda r, x: (
                f"first time |S_i| <= {s_tol:g} for good, no saturation or "
                f"disturbance; {eig}; T1 with lambda_max(M) (the direction the inequality "
                f"needs) {t1_max:.3f} s"
            ),
            **stage1,
        ),
        Check(
            claim="S reaches the manifold within T1 with lambda_max(M) (our correction of eq. 34)",
            rule=at_most(t1_max, "within T1: a one-sided bound"),
            published=t1_max,
            note="V = S^T M S / 2 <= lambda_max(M) |S|^2 / 2 is the inequality the proof needs; "
            f"the printed lambda_min(M) gives a smaller number that is not a bound; {eig}",
            **stage1,
        ),
        Check(
            claim="From S = 0, |e_i| <= theta within T2 (eq. 38)",
            source="Theorem 1, stage 2",
            measure=lambda r: band_time(r["manifold"], theta) - reach_time(r["manifold"], s_tol),
            rule=at_most(t2, "within T2: a one-sided bound"),
            needs=("manifold",),
            unit="s",
            published=t2,
            note=_stage2_note(theta, s_tol),
            breaks=lambda r: replaced(r, "manifold", lambda x: delayed(x, "e", t2 + 0.5)),
            spread=True,
        ),
    ]


# ----------------------------------------------------------------------------- Figs. 3-5
def _ref_in(run: Run, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q_r copy, q_d, mask of lo <= t <= hi)."""
    ds = run.dataset
    return ds.q_ref.values.copy(), ds.q_des.values, ((ds.time >= lo) & (ds.time <= hi)).values


def unsettled_ref(run: Run, on: float) -> Run:
    """q_r still 0.05 rad off q_d over the second before the torque."""
    ref, des, m = _ref_in(run, on - 1.0, on)
    ref[m] = des[m] + 0.05
    return perturb(run, q_ref=ref)


def ignores_torque(run: Run, on: float, off: float) -> Run:
    """q_r keeps its deviation at tau_e_on while the torque acts."""
    ref, des, m = _ref_in(run, on, off)
    i = int(np.argmax(m))
    ref[m] = des[m] + (ref[i] - des[i])
    return perturb(run, q_ref=ref)


def stays_off(run: Run, off: float) -> Run:
    """q_r keeps its deviation at tau_e_off to the end."""
    ref, des, _ = _ref_in(run, off, off)
    i = int(np.searchsorted(run.dataset.time.values, off))
    ref[i:] = des[i:] + (ref[min(i, len(ref) - 1)] - des[min(i, len(des) - 1)])
    return perturb(run, q_ref=ref)


def biased_model(run: Run) -> Run:
    """The networks settle at 10 % of the true terms."""
    M, G = true_terms(run)
    good = perturb(run, G_hat=G, M_hat=M)
    return perturb(good, G_hat=0.1 * G, M_hat=0.1 * M)


def _sat_note(r: RunMap, x: float) -> str:
    run = r["inter"]
    sat, t = saturated(run), time_of(run)
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    later = t[sat & (t > (x if np.isfinite(x) else 0.0))]
    again = f"; saturated again from {later[0]:.3f} s" if len(later) and np.isnan(x) else ""
    return (
        f"end of the saturation episode starting at t = 0 "
        f"({'saturated' if sat[0] else 'not saturated'} at t = 0); commanded torque "
        f"above the limit for {sat.sum() * dt:.3f} s in total{again}. "
        "Read as: saturated from t = 0 for an initial episode, then within the limit"
    )


def _model_note(r: RunMap, x: float) -> str:
    eg, em = model_errors(r["inter"])
    _, G = true_terms(r["inter"])
    gh = r["inter"].dataset.G_hat.isel(time=-1).values
    return (
        f"relative error over the last second: G_hat {eg:.2f}, M_hat {em:.2f} (C_hat is not "
        f"logged); at the end G_hat = ({gh[0]:.3f}, {gh[1]:.3f}) vs G = ({G[-1, 0]:.2f}, "
        f"{G[-1, 1]:.2f}) N m. 'Approximate' read as within 25 % (as 'about'). The networks "
        "learn almost nothing: the leakage of eq. 28 (P eps = 30, 5.5, 1.25 1/s) pulls the "
        "weights to 0 faster than S drives them, and the sliding terms tau0 + tau1 carry "
        "gravity"
    )


def _inter_check(breaks: Callable[[Run], Run], **kw: Any) -> Check:
    """A check on run ``inter`` broken by ``breaks`` of that run, also decided over the
    claims distribution unless ``spread=False``."""
    return Check(
        **{"needs": ("inter",), "spread": True, **kw},
        breaks=lambda r: replaced(r, "inter", breaks),
    )


def reference_checks(values: Mapping[str, Any]) -> list[Check]:
    """Sec. IV-B, Fig. 3: q_r coincides with q_d, deviates under tau_e, and returns."""
    on, off = float(values["tau_e_on"]), float(values["tau_e_off"])
    src3 = "Sec. IV-B, Fig. 3"
    return [
        _inter_check(
            claim="Before the interaction the modified reference coincides with q_d",
            source=src3,
            measure=lambda r: before(r["inter"]),
            rule=at_most(1e-2, "coincides: within 0.01 rad over the second before tau_e"),
            unit="rad",
            published="q_r -> q_d",
            note=f"max |q_r - q_d| over [{on - 1:g}, {on:g}] s",
            breaks=lambda run: unsettled_ref(run, on),
        ),
        _inter_check(
            claim="The external torque makes q_r deviate from q_d",
            source=src3,
            measure=lambda r: ratio(peak(r["inter"]), max(before(r["inter"]), 1e-6)),
            rule=at_least(10.0, "a large change: peak during tau_e >= 10 x the deviation before"),
            unit="x",
            published="a large change",
            note=lambda r, x: (
                f"max |q_r - q_d| over [{on:g}, {off:g}] s {peak(r['inter']):.4f} rad, "
                f"before {before(r['inter']):.2e} rad"
            ),
            breaks=lambda run: ignores_torque(run, on, off),
        ),
        _inter_check(
            claim="After the torque is withdrawn q_r returns to q_d",
            source=src3,
            measure=lambda r: ratio(after_end(r["inter"]), peak(r["inter"])),
            rule=at_most(0.1, "gradually coincides again: last second below 10 % of the peak"),
            unit="x peak",
            published="gradually coincides again",
            note=lambda r, x: (
                f"max |q_r - q_d| over the last second {after_end(r['inter']):.2e} rad, "
                f"peak {peak(r['inter']):.4f} rad"
            ),
            breaks=lambda run: stays_off(run, off),
        ),
    ]


def torque_checks(values: Mapping[str, Any]) -> list[Check]:
    """Sec. IV-B, Figs. 4-5: the arm tracks q_r; the torque within and at the limit."""
    on, limit = float(values["tau_e_on"]), float(values["torque_limit"])
    src5 = "Sec. IV-B, Fig. 5"
    return [
        _inter_check(
            claim="The arm quickly tracks the modified trajectory",
            source="Sec. IV-B, Fig. 4",
            measure=lambda r: abs_max(r["inter"].dataset.e, 2.0, float(time_of(r["inter"])[-1])),
            rule=at_most(0.05, "quickly tracks: |q_r - q| <= 0.05 rad after the first 2 s"),
            unit="rad",
            published="tracks quickly",
            note=lambda r, x: (
                "max |q_r - q| after 2 s; |e| enters 1e-2 rad at "
                f"{float(settling_time(r['inter'].dataset.e, band=1e-2, norm=True, t_end=on)):.3f}"
                " s"
            ),
            breaks=lambda run: windowed(run, "e", on, np.inf, lambda e: e + 0.07),
        ),
        _inter_check(
            claim="The applied torque stays within the 50 N m input constraint",
            source=src5,
            measure=lambda r: float(np.abs(r["inter"].dataset.u_applied).max()),
            rule=at_most(limit + 1e-9, "within the limit"),
            unit="N m",
            published=limit,
            note="peak applied torque; the actuator block clips the commanded torque, so this "
            "checks that block",
            breaks=lambda run: windowed(run, "u_applied", 10.0, 10.5, lambda u: 1.2 * u + 60),
            spread=False,
        ),
        _inter_check(
            claim="The torque is limited to 50 N m at the beginning",
            source=src5,
            measure=lambda r: initial_episode_end(r["inter"]),
            rule=Rule(
                lo=0.0,
                lo_open=True,
                hi=on,
                words="saturated from t = 0, ends before tau_e, not again",
            ),
            unit="s",
            published="saturated at the beginning",
            note=_sat_note,
            # the commanded torque also exceeds the limit on 10-10.5 s
            breaks=lambda run: windowed(
                run, "u", 10.0, 10.5, lambda u: 1.2 * limit * np.sign(u + 1e-300)
            ),
        ),
    ]


def model_checks(values: Mapping[str, Any]) -> list[Check]:
    """Sec. III-B: the RBF networks approximate M and G; K6 bounds the disturbance."""
    k6 = float(min(values["nsft-rbf.K6"]))
    return [
        _inter_check(
            claim="The RBF networks approximate M and G",
            source="Sec. III-B, IV-B (eq. 8-10, 28)",
            measure=lambda r: float(np.max(model_errors(r["inter"]))),
            rule=at_most(0.25, "approximated: relative error <= 25 %"),
            unit="",
            published="M, C, G approximated by RBFNN",
            note=_model_note,
            breaks=biased_model,
        ),
        _inter_check(
            claim="The robust gain bounds the lumped disturbance, K6_i >= |E_i|",
            source="Sec. III-B (after eq. 27), used in eq. 31",
            measure=lambda r: ratio(k6, float(np.abs(r["inter"].dataset.d).max())),
            rule=at_least(
                1.0, "K6_i >= |E_i|; |d| stands in for |E| (approximation errors not measured)"
            ),
            unit="x",
            published="K6_i >= |E_i|",
            note=lambda r, x: (
                f"min K6 = {k6:g} N m against max |d_i| = "
                f"{float(np.abs(r['inter'].dataset.d).max()):.2f} N m: the proof's condition "
                "fails at the paper's gains; the UUB term K5 S and tau0 absorb d instead"
            ),
            breaks=lambda run: perturb(run, d=run.dataset.d.values + 1.0),
            spread=False,
        ),
    ]


def interaction_checks(values: Mapping[str, Any]) -> list[Check]:
    """Sec. IV-B (Figs. 3-5) on run ``inter``; limits from its ``values``."""
    return reference_checks(values) + torque_checks(values) + model_checks(values)


def all_checks(values: Mapping[str, Mapping[str, Any]]) -> list[Check]:
    """Every claim of the report, in its order; ``values`` are the runs' resolved keys."""
    return (
        fig2_checks(TSMS, float(values["nsft"]["t_final"]))
        + theorem_checks(values["theorem"])
        + interaction_checks(values["inter"])
    )
