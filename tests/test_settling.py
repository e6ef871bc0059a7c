"""Exact settling times (quadrature and core-RK4 simulation) against the papers' bounds."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

import fixedtime  # noqa: F401  (float64)
from fixedtime import bounds as ft
from fixedtime.analysis import settling as st
from fixedtime.cli.bound import register
from fixedtime.core.pytree import pytree_dataclass

X0 = np.logspace(-6, 6, 13)
AGREE_RTOL = 1e-8  # simulation (dtau = 1e-2) vs quadrature; measured ~1e-10

PARAMS = {
    "sm-theorem1": [{}, {"m0": 21, "n0": 5, "p0": 11, "q0": 13, "c1": 3.0, "c2": 0.2}],
    "sm-ftss1": [{}, {"c1": 0.2, "c2": 4.0}],
    "sm-ftss2": [{}, {"m0": 11, "n0": 9, "c1": 0.1, "c2": 5.0}],
    "sm-observer": [{}, {"T_d": 3.0, "delta_d": 0.7, "n": 7, "k_d": 0.1}],
    "sm-sliding": [{}, {"p1": 13, "q1": 15, "k_a": 0.1, "k_b": 2.0, "s_m": 3.0}],
    "sm-reaching": [{}, {"p2": 11, "q2": 17, "gamma3": 0.0}],
    "arm-lemma1": [{}, {"gamma1": 0.9, "gamma2": 1.2}, {"varpi": 0.5, "eps": 0.3}],
    "arm-T1": [{}, {"eig": "max", "beta1": 0.2, "beta2": 3.0}],
    "arm-T2": [{}, {"K1": 0.5, "K2": 0.2, "rho": 0.3, "alpha": 1.1, "theta": 0.01}],
    "uvms-lemma1": [{}, {"p": 1, "q": 9, "r": 11, "k1": 0.5, "k2": 3.0}],
    "quad-lemma1": [{}, {"k": 0.7, "p": 0.3, "q": 2.5, "mu": 2.0, "eps": 0.9}],
}
CASES = [(n, kw) for n, kws in PARAMS.items() for kw in kws]


def _ids(case):
    return case[0] + ("" if not case[1] else "-" + "-".join(f"{k}{v}" for k, v in case[1].items()))


@pytest.mark.parametrize("case", CASES, ids=[_ids(c) for c in CASES])
def test_measured_below_bound_and_methods_agree(case):
    name, kw = case
    s = ft.SYSTEMS[name](**kw)
    lev = st.stop_level(s)
    sim = st.settling_time_simulated(s, X0)
    quad = st.settling_time_quadrature(s, X0, level=lev)
    np.testing.assert_allclose(sim, quad, rtol=AGREE_RTOL, atol=1e-14)
    # the time spent below the simulation's stop level is negligible
    true = st.settling_time_quadrature(s, X0)
    np.testing.assert_allclose(true, quad, rtol=1e-9, atol=1e-12)
    assert np.all(np.diff(quad) >= 0)  # monotone in |x0|
    assert np.max(sim) <= s.bound()
    if name == "sm-observer":  # eq. (28), x0-dependent
        assert np.all(sim <= np.asarray(s.bound_x0(X0)))
    if name == "sm-reaching":  # our derived supremum is itself a bound
        assert np.max(sim) <= s.bound_derived()


def test_verify_bound_shape_is_json():
    res = st.verify_bound(ft.SmTheorem1(), X0)
    assert set(res) == {
        "bound",
        "printed_bound",
        "settling_times",
        "max_settling_time",
        "holds",
        "label",
    }
    assert res["label"] == "bound" and res["printed_bound"] == res["bound"]
    assert json.loads(json.dumps(res)) == res
    assert res["holds"] is True and len(res["settling_times"]) == X0.size
    assert res["max_settling_time"] == max(t for _, t in res["settling_times"])
    q = st.verify_bound(ft.SmTheorem1(), X0, method="quadrature")
    assert q["max_settling_time"] == pytest.approx(res["max_settling_time"], rel=1e-8)


def test_theorem1_tight_as_sa_to_zero():
    """With N -> 1 (s_a = 1e-6) and x0 = 1e6, the settling time is within 1% of eq. (12)."""
    s = ft.SmTheorem1(s_a=1e-6)
    T = st.settling_time_simulated(s, [1e6])[0]
    assert s.bound() * 0.99 < T <= s.bound()
    tail = s.bound() - st.settling_time_quadrature(ft.SmTheorem1(s_a=1e-12), 1e6)
    assert 0 < tail < 1e-6 * s.bound()


def test_remark2_theorem1_faster_than_ftss():
    x0 = np.concatenate([np.logspace(-6, 6, 25), [0.999, 1.0, 1.001]])
    for kw in ({}, {"m0": 15, "n0": 13, "p0": 9, "q0": 11, "c1": 0.3, "c2": 3.0}):
        t1 = st.settling_time_quadrature(ft.SmTheorem1(**kw), x0)
        f1 = st.settling_time_quadrature(ft.SmFTSS1(**kw), x0)
        f2 = st.settling_time_quadrature(ft.SmFTSS2(**kw), x0)
        assert np.all(t1 < f1) and np.all(t1 < f2)


def test_pure_power_closed_form():
    """y' = -k1 y^{p/q} (k2 negligible): T = y0^{1-p/q} / (k1 (1-p/q)) in closed form."""
    s = ft.UvmsLemma1(k2=1e-300)  # y' = -k1 y^{3/5}: T = y0^{2/5} / (k1 * 2/5)
    y0 = np.logspace(-6, 2, 9)
    np.testing.assert_allclose(st.settling_time_simulated(s, y0), y0**0.4 / 0.4, rtol=1e-9)


def test_observer_eq28_exact_when_linear_term_vanishes():
    """n = 1, l_k k_d -> 0: V' is exactly the right side of eq. (27), so T = eq. (28)."""
    s = ft.SmObserver(k_d=1e-12)
    np.testing.assert_allclose(
        st.settling_time_simulated(s, X0), np.asarray(s.bound_x0(X0)), rtol=1e-9
    )


def test_arm_t2_band_closed_form_pieces():
    """Settling to |e| = theta: compare to the integral computed independently."""
    from scipy import integrate

    s = ft.ArmT2()
    e0 = 50.0
    want = integrate.quad(lambda e: 1 / (s.K1 * e**s.rho + s.K2 * e**s.alpha), s.theta, e0)[0]
    assert st.settling_time_simulated(s, [e0])[0] == pytest.approx(want, rel=1e-9)
    assert st.settling_time_simulated(s, [0.1, -0.2])[0] == 0.0


def test_lyapunov_states_must_be_nonnegative():
    with pytest.raises(ValueError, match="V >= 0"):
        st.settling_time_quadrature(ft.ArmLemma1(), -1.0)


def test_plot_writes_png(tmp_path):
    res = st.verify_bound(ft.ArmT2(), X0[::3], method="quadrature")
    path = tmp_path / "t2.png"
    st.plot_settling(res, path, title="arm-T2")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# --------------------------------------------------------------------------- CLI
@pytest.fixture
def app():
    a = typer.Typer()
    register(a)

    @a.command()
    def noop() -> None:  # a second command keeps "bound" a sub-command, as in the main app
        pass

    return a


def test_cli_json(app, tmp_path):
    r = CliRunner().invoke(
        app,
        [
            "bound",
            "sm-sliding",
            "--set",
            "k_a=1.5",
            "--json",
            "--points",
            "4",
            "--out",
            str(tmp_path),
        ],
    )
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    assert {"bound", "settling_times", "max_settling_time", "holds", "label"} <= set(res)
    assert res["corrected_bound"] == pytest.approx(res["bound"])  # n = 1: the same
    assert len(res["settling_times"]) == 4 and res["holds"] is True
    assert res["bound"] == pytest.approx(ft.SmSliding(k_a=1.5).bound())
    assert (tmp_path / "sm-sliding.png").exists()


def test_cli_summary_and_list(app, tmp_path):
    r = CliRunner().invoke(app, ["bound", "--list"])
    assert r.exit_code == 0
    for name, cls in ft.SYSTEMS.items():
        assert name in r.stdout and " ".join(cls.keys) in r.stdout
    r = CliRunner().invoke(app, ["bound", "arm-T2", "--points", "3", "--out", str(tmp_path)])
    assert r.exit_code == 0 and "bound: 0.888889 s" in r.stdout and "holds" in r.stdout


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["bound", "sm-nope"], "unknown system 'sm-nope'; valid names: sm-theorem1"),
        (["bound", "sm-theorem1", "--set", "c3=1"], "valid keys: c1, c2, m0"),
        (["bound", "sm-theorem1", "--set", "p0=5"], "q0/2 < p0 < q0"),
        (["bound", "sm-theorem1", "--set", "c1"], "KEY=VALUE"),
    ],
)
def test_cli_refusals(app, args, needle, monkeypatch):
    def boom(*a, **k):  # refusals happen before any computation
        raise AssertionError("computed")

    monkeypatch.setattr(st, "verify_bound", boom)
    r = CliRunner().invoke(app, args)
    assert r.exit_code != 0
    assert needle in r.output
    assert math.isfinite(r.exit_code)


# --------------------------------------------------------------------------- n-dim systems
SLOW_N = {"ss_m": 1e-9, "gamma3": 0.0}  # reaching with N -> 1, gamma3 = 0: what T_r assumes


def test_label_rule_can_fail():
    """A deliberately wrong bound (half of eq. 12) is labelled "not a bound (as printed)"."""

    @pytree_dataclass
    class Wrong(ft.SmTheorem1):
        def bound(self) -> float:
            return 0.5 * super().bound()

    res = st.verify_bound(Wrong(), X0, method="quadrature")
    assert res["holds"] is False and res["label"] == "not a bound (as printed)"
    assert st.verify_bound(ft.SmTheorem1(), X0, method="quadrature")["label"] == "bound"


@pytest.mark.parametrize(
    ("system", "k"),
    [(ft.SmSliding(n=7), 1), (ft.SmSliding(n=7), 7), (ft.SmReaching(n=7, **SLOW_N), 7)],
)
def test_vector_simulation_matches_ray_quadrature(system, k):
    """On an invariant ray the n-dim simulation equals the exact radial quadrature."""
    ray = ft.InvariantRay(system=system, k=k)
    r0 = np.array([0.3, 0.9, 1.5, 40.0, 1e5])
    X = r0[:, None] * np.asarray(ray.direction())
    sim = st.settling_time_simulated_vec(system, X)
    quad = st.settling_time_quadrature(ray, r0, level=st.stop_level(system))
    np.testing.assert_allclose(sim, quad, rtol=1e-8)


@pytest.mark.slow  # moved from the default run: it kept that run near 15 min
@pytest.mark.parametrize(
    "system", [ft.SmSliding(n=7), ft.SmReaching(n=7, **SLOW_N)], ids=["sliding", "reaching"]
)
def test_printed_one_joint_bound_fails_on_7_joints_corrected_holds(system):
    """From 0.5 rad on every joint (||e|| = 1.32) the 7-joint sliding motion takes longer
    than eq. (44); over 40 directions (all equal, axis, 38 random) x 5 decades the
    corrected bound holds and the label says the printed one is not a bound."""
    rng = np.random.default_rng(7)
    D = np.vstack([st.default_directions(7), rng.standard_normal((30, 7))])
    res = st.verify_bound(system, st.initial_vectors(7, np.logspace(-2, 6, 5), D))
    assert res["label"] == "not a bound (as printed)" and res["holds"] is False
    assert res["corrected_holds"] is True
    assert res["printed_bound"] < res["max_settling_time"] <= res["corrected_bound"]
    assert json.loads(json.dumps(res)) == res and res["dim"] == 7
    T = st.settling_time_simulated_vec(system, np.full((1, 7), 0.5))[0]
    assert T > system.bound() if isinstance(system, ft.SmSliding) else T > 0


def test_reaching_printed_holds_at_table2_gains_only_through_N_and_gamma3():
    """At Table 2's N(s) (up to 1.5x) and gamma3 = 0.4 the 7-joint reaching stays under the
    printed T_r; the proof uses neither, and without them the printed value fails."""
    X = st.initial_vectors(7, [1e3], st.default_directions(7, n_random=4))
    fast = st.verify_bound(ft.SmReaching(n=7), X)
    assert fast["label"] == "bound"
    slow = st.verify_bound(ft.SmReaching(n=7, **SLOW_N), X)
    assert slow["label"] == "not a bound (as printed)" and slow["corrected_holds"]


def test_cli_n_dim_says_not_a_bound(app, tmp_path):
    r = CliRunner().invoke(
        app, ["bound", "sm-sliding", "--set", "n=7", "--points", "2", "--out", str(tmp_path)]
    )
    assert r.exit_code == 0, r.output
    assert "[not a bound (as printed)]" in r.stdout
    assert "corrected bound: 5.32696 s (holds)" in r.stdout
    r = CliRunner().invoke(
        app,
        ["bound", "sm-sliding", "--set", "n=7", "--json", "--points", "2", "--out", str(tmp_path)],
    )
    res = json.loads(r.stdout)
    assert res["label"] == "not a bound (as printed)" and res["corrected_holds"] is True
    assert len(res["initial_states"]) == 2 * 10 and len(res["initial_states"][0]) == 7
