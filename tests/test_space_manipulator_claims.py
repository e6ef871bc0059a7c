"""The space manipulator's claims as Checks: every rule can fail (mutation), degenerate runs
give a verdict instead of a crash, and the claims distribution is data (fast, synthetic)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from fixedtime.report import space_claims as C
from fixedtime.report.claims import TrialRun, mutation_flips

T = np.linspace(0.0, 5.0, 501)
J = [str(j + 1) for j in range(7)]
OBS_T_D = "predefined-time-observer.T_d"
GAINS = dict(m1=9, n1=7, p1=15, q1=17, k_a=0.8, k_b=0.6, delta=1e-3, s_m=0.5, s_n=0.5, s_r=1.0)


def _vec(name: str, data: np.ndarray, trial: bool = False) -> xr.DataArray:
    dims = (("trial",) if trial else ()) + ("time", f"{name}_component")
    return xr.DataArray(data, dims=dims, coords={f"{name}_component": J}, name=name)


def _arm(tau: float, u0: float, trials: int = 0, gain: float = 1.0) -> xr.Dataset:
    """e1 = 0.3 exp(-t/tau) per joint, u = u0 exp(-t/0.2) + sin(t), f_hat catching f_true."""
    shape = (trials,) if trials else ()
    k = np.linspace(0.97, 1.03, trials)[:, None, None] if trials else 1.0
    e = k * 0.3 * np.exp(-T / tau)[:, None] * np.ones(7)
    u = k * (u0 * np.exp(-T / 0.2)[:, None] + np.sin(T)[:, None]) * np.ones(7)
    f = gain * (0.4 + 0.1 * np.sin(T))[:, None] * np.ones(7) * np.ones(shape + (1, 1))
    fh = f * (1 - np.exp(-T / 0.05))[:, None]
    s = 1.7 / np.sqrt(7) * np.exp(-T / 0.2)[:, None] * np.ones(7)
    tr = bool(trials)
    e, u, s = (np.broadcast_to(x, shape + x.shape[-2:]).copy() for x in (e, u, s))
    ds = xr.Dataset(
        {
            "e": _vec("e", e, tr),
            "u": _vec("u", u, tr),
            "f_true": _vec("f_true", f, tr),
            "f_hat": _vec("f_hat", fh, tr),
            "s": _vec("s", s, tr),
            "norm_s": (("trial", "time") if tr else ("time",), np.linalg.norm(s, axis=-1)),
        },
        coords={"time": T},
    )
    if tr:
        ds["exit_status"] = ("trial", np.array(["completed"] * trials))
    return ds


def _observer(t_end: float, taus: np.ndarray) -> xr.Dataset:
    t = np.linspace(0.0, t_end, int(t_end * 1000) + 1)
    return xr.Dataset({"e_d": (("trial", "time"), np.exp(-t[None] / taus[:, None]))},
                      coords={"time": t})  # fmt: skip


def runs(k_scale: float = 3.0) -> dict:
    """Synthetic runs for which every claim holds (the sliding claim with 3 x Table 2's
    surface gains: with Table 2's it fails, as in the reproduction)."""
    tds = (0.5, 1.5, 3.0, 5.0, 8.0, 10.0)
    v_dob = {f"dobftsmc.{k}": v * (k_scale if k in ("k_a", "k_b") else 1) for k, v in GAINS.items()}
    v_dob["t_final"] = 5.0
    return {
        "fig4": TrialRun(_observer(2.0, np.linspace(0.060, 0.075, 6)), {OBS_T_D: 1.0}),
        "fig5": TrialRun(_observer(12.0, 0.05 * np.asarray(tds)), {"T_ds": tds}),
        C.arm("dobftsmc"): TrialRun(_arm(1.2 / np.log(30), 8.0), v_dob),
        C.arm("ftsmc"): TrialRun(_arm(0.5, 9.0), {}),
        C.arm("anftsmc"): TrialRun(_arm(0.55, 10.0), {}),
        "montecarlo": TrialRun(_arm(0.35, 8.0, trials=5), {}),
    }


CHECKS = C.all_checks({k: r.values for k, r in runs().items()})


@pytest.fixture(scope="module")
def synthetic() -> dict:
    return runs()


@pytest.mark.parametrize("check", CHECKS, ids=[c.claim[:50] for c in CHECKS])
def test_every_rule_fails_when_its_claim_is_broken(check, synthetic) -> None:
    assert check.breaks is not None
    assert mutation_flips(check, synthetic) == (True, False)


def test_every_claim_is_a_check_with_words() -> None:
    assert len(CHECKS) == 19
    for c in CHECKS:
        assert c.rule.words, c.claim
    spread = {c.claim for c in CHECKS if c.spread}
    assert "DOBFTSMC has the lowest IAE on every joint" in spread
    assert all(n.startswith("tables4-6/") for c in CHECKS if c.spread for n in c.needs)


def test_about_1_2_s_is_two_sided() -> None:
    rule = next(c for c in CHECKS if "about 1.2 s" in c.claim).rule
    assert rule.holds(1.2) and rule.holds(1.45) and not rule.holds(1.67)
    assert not rule.holds(0.5)  # too fast is not "approximately 1.2 s" either


def test_input_large_at_first_is_decided_on_the_monte_carlo_trials() -> None:
    check = next(c for c in CHECKS if "comparatively large" in c.claim)
    assert check.needs == ("montecarlo",) and "Fig. 14" in check.source


def test_degenerate_runs_give_a_verdict_not_a_crash() -> None:
    """Errors that never settle and a torque constant throughout: NaN -> does not hold."""
    r = runs()
    for name in (C.arm(c) for c in C.CONTROLLERS):
        ds = r[name].dataset.copy()
        ds["e"] = ds.e * 0 + 0.3
        ds["u"] = ds.u * 0 + 50.0
        ds["f_hat"] = ds.f_hat * 0
        ds["norm_s"] = ds.norm_s * 0 + 1.7
        r[name] = TrialRun(ds, r[name].values)
    frozen = {C.arm(c) for c in C.CONTROLLERS}
    decided = 0
    for check in CHECKS:
        if frozen.issuperset(check.needs) and "sliding phase" not in check.claim:
            assert check.decide(r).holds is False, check.claim  # the values-only claim aside
            decided += 1
    assert decided == 10


def test_claims_distribution_is_data_and_keeps_the_time_grid() -> None:
    from fixedtime.scenarios import space_manipulator as sc
    from fixedtime.scenarios.registry import resolve

    v = resolve(sc.TABLES, "dobftsmc", {})
    rng = np.random.default_rng(0)
    draws = [sc.TABLES.spread(v, rng) for _ in range(200)]
    assert all(set(d) == {"e1_0", "mass_factors", "disturbance_gain"} for d in draws)
    ratio = np.array([np.asarray(d["e1_0"]) / np.asarray(v["e1_0"]) for d in draws])
    lo, hi = sc.SPREAD_E1_SCALE
    assert ratio.min() >= lo and ratio.max() <= hi  # signs kept
    gains = np.array([d["disturbance_gain"] for d in draws])
    assert gains.min() >= sc.SPREAD_DISTURBANCE_GAIN[0]
    assert gains.max() <= sc.SPREAD_DISTURBANCE_GAIN[1]
    assert np.std([d["mass_factors"] for d in draws]) == pytest.approx(sc.SPREAD_MASS_SD, 0.1)
    for d in draws[:3]:
        w = resolve(sc.TABLES, "dobftsmc", d)
        assert (w["dt"], w["t_final"], w["output_dt"]) == (v["dt"], v["t_final"], v["output_dt"])


def _prose(runs: dict) -> str:
    """The report's text with the checks decided on ``runs`` (numbers of the size the
    reproduction gives; the Tables 4-6 run with the scenario's values)."""
    from pathlib import Path

    from fixedtime.report.paper import Reproduction, render_text
    from fixedtime.report.space_manipulator import PAPER, PAPER_VARIANT
    from fixedtime.scenarios import space_manipulator as sc
    from fixedtime.scenarios.registry import resolve

    dob = runs[C.DOB]
    runs = {**runs, C.DOB: TrialRun(dob.dataset, {**resolve(sc.TABLES, "dobftsmc", {}),
                                                  **dob.values})}  # fmt: skip
    regimes = dict(norm_s0=1.74, max_abs_s0=0.95, time_far_small=0.5, share_far_small=0.1,
                   first_below_1=0.5)  # fmt: skip
    variants = (PAPER_VARIANT, "G' analytic", "y_d' exact")
    numbers = {
        "ref_offset": "(0.0, 0.3)",
        "e1_0": "(0.3, -0.3)",
        "observer_bound": 0.708,
        "regimes": regimes,
        "excursion": dict(zip(variants, (0.37, 0.38, 1e-9), strict=True)),
        "iae_sum": dict(zip(variants, (1.42, 1.45, 1.42), strict=True)),
        "printed_itae_over_iae": 0.085,
        "torque_limit": np.inf,
        "limited": False,
        "mc_trials": 30,
        "paper_variant": PAPER_VARIANT,
        "tables": C.TABLE_KEYS,
    }
    claims = [c.decide(runs) for c in C.all_checks({k: r.values for k, r in runs.items()})]
    return render_text(PAPER, Reproduction(PAPER, Path("out"), runs, claims, 0, numbers))


def test_the_sentences_follow_the_verdicts(synthetic) -> None:
    """On the synthetic runs DOBFTSMC wins every table and the report says so; break the
    IAE claim (a larger joint-1 error) and the heading explains the loss, break EC and the
    energy sentence turns."""
    iae, ec = (next(c for c in CHECKS if c.claim == f"DOBFTSMC has the lowest {m} on every joint")
               for m in ("IAE", "EC"))  # fmt: skip
    text = _prose(synthetic)
    assert "### DOBFTSMC wins IAE and ITAE here" in text and "loses" not in text
    assert "and it has the lowest energy on every joint." in text
    lost = _prose(iae.breaks(synthetic))
    assert "### Why DOBFTSMC loses IAE" in lost and "wins IAE and ITAE" not in lost
    no_energy = _prose(ec.breaks(synthetic))
    assert "but it does not have the lowest energy on every joint." in no_energy
    assert "and it has the lowest energy" not in no_energy
