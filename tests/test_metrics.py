"""Metrics against closed forms, the trapezoid's O(h^2) order, and xarray/NumPy agreement."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from scipy.optimize import brentq

from fixedtime.analysis import metrics as M

A = 0.7  # decay rate of the exponential test signal, 1/s


def grid(t0: float, t1: float, h: float) -> np.ndarray:
    return np.linspace(t0, t1, round((t1 - t0) / h) + 1)


# ------------------------------------------------------------------ integrals, closed form
def test_exponential_iae_itae_ise_closed_form() -> None:
    T = 6.0
    t = grid(0.0, T, 1e-3)
    e = np.exp(-A * t)
    assert M.iae(e, t) == pytest.approx((1 - np.exp(-A * T)) / A, rel=1e-7)
    itae_exact = (1 - np.exp(-A * T) * (1 + A * T)) / A**2
    assert M.itae(e, t) == pytest.approx(itae_exact, rel=1e-7)
    assert M.ise(e, t) == pytest.approx((1 - np.exp(-2 * A * T)) / (2 * A), rel=1e-6)
    # |.| matters: a negative error has the same IAE / ITAE
    assert M.iae(-e, t) == pytest.approx(M.iae(e, t), rel=0)
    assert M.itae(-3 * e, t) == pytest.approx(3 * itae_exact, rel=1e-7)


def test_sine_over_whole_periods() -> None:
    w, n = 2.0, 3  # rad/s, periods
    T = n * 2 * np.pi / w
    t = np.linspace(0.0, T, 24_001)
    e = np.sin(w * t)
    assert M.iae(e, t) == pytest.approx(2 * T / np.pi, rel=1e-6)  # = 4 n / w
    # sum over half periods k of pi (2k + 1) / w^2, k = 0 .. 2n-1
    assert M.itae(e, t) == pytest.approx(4 * np.pi * n**2 / w**2, rel=1e-6)
    assert M.ise(e, t) == pytest.approx(T / 2, rel=1e-6)


def test_constant_energy_exact_on_off_grid_window() -> None:
    t = grid(0.0, 10.0, 0.1)
    u = np.full((t.size, 2), [3.0, -2.0])
    np.testing.assert_allclose(M.energy(u, t), [90.0, 40.0], rtol=1e-12)
    np.testing.assert_allclose(
        M.energy(u, t, t_start=1.234, t_end=7.891), np.array([9.0, 4.0]) * 6.657, rtol=1e-12
    )


def test_ramp_window_edges_are_interpolated_exactly() -> None:
    t = grid(0.0, 1.0, 0.1)
    e = 2.0 * t  # piecewise linear, so the trapezoid is exact given exact edge values
    t1, t2 = 0.33, 0.77  # not on the grid
    assert M.iae(e, t, t_start=t1, t_end=t2) == pytest.approx(t2**2 - t1**2, rel=1e-12)
    # a ramp through zero at a sample: |e| has its kink on the grid, still exact
    assert M.iae(e - 1.0, t) == pytest.approx(0.5, rel=1e-12)
    # ITAE of the ramp int 2 t^2 dt: trapezoid error is exactly (b - a) h^2 / 6 * f''/2
    h = 0.1
    exact = 2 * (1.0**3) / 3
    assert M.itae(e, t) == pytest.approx(exact + 2 * h**2 / 6, rel=1e-12)


@pytest.mark.parametrize("metric", [M.iae, M.itae, M.ise])
def test_trapezoid_converges_second_order(metric) -> None:
    T = 5.0
    exact = {
        M.iae: (1 - np.exp(-A * T)) / A,
        M.itae: (1 - np.exp(-A * T) * (1 + A * T)) / A**2,
        M.ise: (1 - np.exp(-2 * A * T)) / (2 * A),
    }[metric]
    hs = np.array([0.1, 0.05, 0.025, 0.0125])
    errs = []
    for h in hs:
        t = grid(0.0, T, h)
        errs.append(abs(metric(np.exp(-A * t), t) - exact))
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert 1.9 < slope < 2.1


def test_itae_time_origin() -> None:
    t = grid(0.0, 20.0, 1e-3)
    e = np.where(t < 10, 1.0, np.exp(-A * (t - 10)))
    rel = M.itae(e, t, t_start=10, time_origin="window")
    iae_w = M.iae(e, t, t_start=10)
    assert rel == pytest.approx((1 - np.exp(-A * 10) * (1 + A * 10)) / A**2, rel=1e-6)
    assert M.itae(e, t, t_start=10) == pytest.approx(rel + 10 * iae_w, rel=1e-12)
    with pytest.raises(ValueError):
        M.itae(e, t, time_origin="start")


def test_windows_add_up_and_are_validated() -> None:
    t = grid(0.0, 10.0, 0.01)
    e = np.sin(3 * t) * np.exp(-0.2 * t)
    whole = M.iae(e, t)
    assert M.iae(e, t, t_end=5.0) + M.iae(e, t, t_start=5.0) == pytest.approx(whole, rel=1e-13)
    assert M.iae(e, t, t_start=0.0, t_end=10.0) == whole
    with pytest.raises(ValueError, match="exceeds"):
        M.iae(e, t, t_end=10.5)
    with pytest.raises(ValueError, match="empty"):
        M.iae(e, t, t_start=4.0, t_end=4.0)
    with pytest.raises(ValueError, match="increasing"):
        M.iae(e, t[::-1])


def test_nan_propagates() -> None:
    t = grid(0.0, 1.0, 0.1)
    e = np.ones_like(t)
    e[7] = np.nan
    assert np.isnan(M.iae(e, t))
    assert M.iae(e, t, t_end=0.5) == pytest.approx(0.5)
    # a run that diverged (NaN tail) has not settled, and its peak is unknown
    d = np.exp(-t)
    d[-3:] = np.nan
    assert np.isnan(M.settling_time(d, t, band=0.5))
    assert np.isnan(M.peak_abs(d, t)) and np.isnan(M.overshoot(d, t, target=0.0))


# ---------------------------------------------------------- quadrotor eq. 31 mean square
def test_windowed_mean_square_eq31() -> None:
    t = grid(0.0, 20.0, 5e-3)
    pos = np.tile([1.0, 2.0, -2.0], (t.size, 1))
    np.testing.assert_allclose(
        M.windowed_mean_square(pos, t, t_start=5, t_end=10), [1.0, 4.0, 4.0], rtol=1e-12
    )
    # |e_p|_avg sums the squared x, y, z errors: 1 + 4 + 4
    assert M.windowed_mean_square(
        pos, t, t_start=5, t_end=10, sum_components=True
    ) == pytest.approx(9.0, rel=1e-12)
    # divides by the window length: exp decay over 10-20 s, closed form
    e = np.exp(-A * t)
    exact = (np.exp(-2 * A * 10) - np.exp(-2 * A * 20)) / (2 * A) / 10
    assert M.windowed_mean_square(e, t, t_start=10, t_end=20) == pytest.approx(exact, rel=1e-5)
    # mean of the square, not of |e|: a sine over whole periods gives A^2 / 2
    s = 0.3 * np.sin(2 * np.pi * t)
    assert M.windowed_mean_square(s, t, t_start=5, t_end=10) == pytest.approx(0.045, rel=1e-6)


# ----------------------------------------------------------------------- settling time
def test_settling_of_exponential() -> None:
    t = grid(0.0, 20.0, 1e-3)
    e = np.exp(-A * t)
    for b in (0.1, 0.02, 1e-3):
        assert M.settling_time(e, t, band=b) == pytest.approx(np.log(1 / b) / A, abs=1e-6)
    # relative band: 5 % of the initial value, wherever it starts
    assert M.settling_time(4 * e, t, band=0.05, relative=True) == pytest.approx(
        np.log(20) / A, abs=1e-6
    )
    # settled from the start, and never settled
    assert M.settling_time(e, t, band=2.0) == 0.0
    assert np.isnan(M.settling_time(np.sin(t), t, band=0.5))


def test_settling_crossing_interpolated_linearly() -> None:
    t = np.array([0.0, 1.0, 2.0, 3.0])
    x = np.array([1.0, 1.0, 0.5, 0.0])
    assert M.settling_time(x, t, band=0.75) == 1.5
    # sign change inside the segment: the line from 2 to -0.5 leaves |x| > 1 at 0.4
    x2 = np.array([2.0, 2.0, -0.5, 0.0])
    assert M.settling_time(x2, t, band=1.0) == pytest.approx(1.4, rel=1e-12)
    # Euclidean norm on the straight segment (1, 0) -> (0, 0.5): root of a quadratic
    v = np.array([[1.0, 0.0], [0.0, 0.5]])
    s = (2 - np.sqrt(4 - 4 * 1.25 * 0.64)) / 2.5
    assert M.settling_time(v, [0.0, 1.0], band=0.6, norm=True) == pytest.approx(s, rel=1e-12)


def test_settling_norm_and_per_component() -> None:
    t = grid(0.0, 20.0, 1e-3)
    v = np.exp(-A * t)[:, None] * np.array([0.6, 0.8])
    b = 0.01
    assert M.settling_time(v, t, band=b, norm=True) == pytest.approx(np.log(1 / b) / A, abs=1e-6)
    np.testing.assert_allclose(
        M.settling_time(v, t, band=b), np.log(np.array([0.6, 0.8]) / b) / A, atol=1e-6
    )


def test_leaving_the_band_later_moves_the_settling_time() -> None:
    t = grid(0.0, 15.0, 1e-3)

    def f(t):
        return np.exp(-t) + 0.3 * np.maximum(0.0, 1 - np.abs(t - 6.0))

    b = 0.1
    early = M.settling_time(np.exp(-t), t, band=b)
    late = M.settling_time(f(t), t, band=b)
    assert early == pytest.approx(np.log(10), abs=1e-6)
    assert late == pytest.approx(brentq(lambda s: f(s) - b, 6.0, 7.0), abs=1e-6)
    assert late > 6.6


def test_settling_in_a_window_and_min_hold() -> None:
    t = grid(0.0, 20.0, 1e-3)
    e = np.where(t < 10, 1.0, np.exp(-A * (t - 10)))
    # measured from the window start (e.g. the actuator failure at 10 s)
    assert M.settling_time(e, t, band=0.02, t_start=10) == pytest.approx(np.log(50) / A, abs=1e-6)
    late = np.exp(-0.2 * t)  # enters 0.02 at 19.56 s, 0.44 s before the record ends
    assert M.settling_time(late, t, band=0.02) == pytest.approx(np.log(50) / 0.2, abs=1e-6)
    assert np.isnan(M.settling_time(late, t, band=0.02, min_hold=1.0))


# ------------------------------------------------------------------- step-like responses
def second_order_step(t: np.ndarray, zeta: float, wn: float) -> np.ndarray:
    wd = wn * np.sqrt(1 - zeta**2)
    return 1 - np.exp(-zeta * wn * t) * (
        np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t)
    )


@pytest.mark.parametrize("zeta", [0.2, 0.5, 0.7])
def test_overshoot_of_second_order_step(zeta: float) -> None:
    t = grid(0.0, 40.0, 1e-3)
    y = second_order_step(t, zeta, 2.0)
    mp = np.exp(-np.pi * zeta / np.sqrt(1 - zeta**2))
    assert M.overshoot(y, t, target=1.0) == pytest.approx(mp, rel=1e-5)
    assert M.overshoot(y, t) == pytest.approx(mp, rel=1e-5)  # target = final value
    assert M.overshoot(3 * y, t, target=3.0) == pytest.approx(3 * mp, rel=1e-5)
    assert M.overshoot(3 * y, t, target=3.0, percent=True) == pytest.approx(100 * mp, rel=1e-5)
    # the same response as an error decaying to zero, from below
    assert M.overshoot(y - 1, t, target=0.0, percent=True) == pytest.approx(100 * mp, rel=1e-5)


def test_overshoot_none_and_undefined() -> None:
    t = grid(0.0, 10.0, 1e-2)
    assert M.overshoot(1 - np.exp(-t), t, target=1.0) == 0.0
    assert np.isnan(M.overshoot(np.sin(t), t, target=0.0))  # starts on the target


def test_peak_and_total_variation() -> None:
    u = np.array([[1.0, -3.0], [2.0, 0.5], [-1.5, 0.0]])
    t = [0.0, 1.0, 2.0]
    np.testing.assert_array_equal(M.peak_abs(u, t), [2.0, 3.0])
    np.testing.assert_array_equal(M.total_variation(u, t), [4.5, 4.0])
    # a sampled sine whose peaks are samples: exactly 4 A per period, at any such rate
    amp, periods = 2.5, 3
    for per in (8, 40, 400):
        ts = np.linspace(0.0, periods, periods * per + 1)
        tv = M.total_variation(amp * np.sin(2 * np.pi * ts), ts)
        assert tv == pytest.approx(4 * amp * periods, rel=1e-12)


# ----------------------------------------------------------------------------- xarray
def make_dataset(with_trial: bool = True) -> xr.Dataset:
    t = grid(0.0, 20.0, 5e-3)
    gains = np.array([1.0, 2.0, 0.5])[:, None, None]
    base = np.stack([np.exp(-A * t), -np.exp(-2 * A * t) * np.cos(t)], axis=-1)
    e = gains * base[None]
    u = gains * np.stack([np.sin(t), 2 + 0 * t], axis=-1)[None]
    if not with_trial:
        e, u = e[0], u[0]
    dims = (("trial",) if with_trial else ()) + ("time",)
    ds = xr.Dataset(
        {
            "e": (dims + ("e_component",), e, {"units": "rad"}),
            "u": (dims + ("u_component",), u, {"units": "N m"}),
            "s": (dims, e[..., 0]),
        },
        coords={"time": t, "e_component": ["q1", "q2"], "u_component": ["tau1", "tau2"]},
    )
    return ds.assign_coords(trial=[10, 11, 12]) if with_trial else ds


CALLS = [
    (M.iae, {}),
    (M.itae, {"t_start": 2.5, "time_origin": "window"}),
    (M.ise, {"t_end": 7.3}),
    (M.energy, {}),
    (M.windowed_mean_square, {"t_start": 5, "t_end": 10}),
    (M.settling_time, {"band": 0.02}),
    (M.overshoot, {"target": 0.0}),
    (M.peak_abs, {"t_start": 1.0}),
    (M.total_variation, {}),
]


@pytest.mark.parametrize(("metric", "kw"), CALLS)
def test_xarray_keeps_trial_and_components_and_equals_numpy(metric, kw) -> None:
    ds = make_dataset()
    da = ds["e"].transpose("e_component", "trial", "time")  # time need not come first
    res = metric(da, **kw)
    assert set(res.dims) == {"trial", "e_component"}
    assert list(res["trial"].values) == [10, 11, 12]
    assert list(res["e_component"].values) == ["q1", "q2"]
    for i in range(3):
        ref = metric(ds["e"].values[i], ds["time"].values, **kw)
        np.testing.assert_array_equal(res.sel(trial=10 + i).transpose("e_component").values, ref)


def test_xarray_component_reductions() -> None:
    ds = make_dataset()
    st = M.settling_time(ds["e"], band=0.05, norm=True)
    assert st.dims == ("trial",)
    for i in range(3):
        ref = M.settling_time(ds["e"].values[i], ds["time"].values, band=0.05, norm=True)
        assert st.values[i] == ref
    ms = M.windowed_mean_square(ds["e"], t_start=5, t_end=10, sum_components=True)
    assert ms.dims == ("trial",)
    per = M.windowed_mean_square(ds["e"], t_start=5, t_end=10).sum("e_component")
    np.testing.assert_allclose(ms.values, per.values, rtol=1e-14)
    # a scalar-per-time signal with a trial dim: trial is not taken for a component
    assert M.component_dim(ds["s"]) is None
    assert M.settling_time(ds["s"], band=0.05, norm=True).dims == ("trial",)
    with pytest.raises(TypeError):
        M.iae(ds["e"], ds["time"].values)
    with pytest.raises(TypeError):
        M.iae(ds["e"].values[0])


def test_metrics_table() -> None:
    ds = make_dataset()
    windows = {"5-10 s": (5.0, 10.0), "10-20 s": (10.0, 20.0)}
    df = M.metrics_table(ds, error=["e", "s"], control="u", band=0.05, windows=windows)
    assert list(df.columns) == ["metric", "signal", "component", "trial", "window", "value", "unit"]
    row = df.query("metric == 'iae' and signal == 'e' and component == 'q2'")
    row = row.query("trial == 11 and window == '10-20 s'")
    assert len(row) == 1
    expect = M.iae(ds["e"], t_start=10.0, t_end=20.0).sel(trial=11, e_component="q2")
    assert row["value"].item() == float(expect)
    units = df.groupby(["metric", "signal"])["unit"].first()
    assert units["iae", "e"] == "rad s"
    assert units["itae", "e"] == "rad s^2"
    assert units["mean_square", "e"] == "rad^2"
    assert units["energy", "u"] == "N^2 m^2 s"
    assert units["peak_abs", "u"] == "N m"
    assert units["overshoot_percent", "e"] == "%"
    s_units = df.query("signal == 's' and metric not in ['settling_time', 'overshoot_percent']")
    assert s_units["unit"].isna().all()  # no attrs: unknown, not invented
    norms = df.query("metric == 'settling_time' and component == 'norm'")
    assert len(norms) == 3 * 2  # trials x windows, for e only (s has no components)
    assert set(df["window"]) == set(windows)
    # without a trial dim there is no trial column
    df1 = M.metrics_table(make_dataset(with_trial=False), error="e", control=None)
    assert "trial" not in df1.columns
    assert set(df1["metric"]) == {"iae", "itae", "ise", "mean_square", "overshoot"} | {
        "overshoot_percent"
    }


def test_unit_algebra() -> None:
    assert M._unit("N m", 2, 1) == "N^2 m^2 s"
    assert M._unit("rad", 1, 1) == "rad s"
    assert M._unit("m/s", 1, 1) == "m"
    assert M._unit("m/s", 2, 1) == "m^2 s^-1"
    assert M._unit("1", 1, 2) == "s^2"
    assert M._unit(None, 1, 1) is None


def test_chattering_metrics_closed_form() -> None:
    """sin(2 pi f t) changes sign 2 f times a second; clip(2 sin, -1, 1) sits at its limit
    two thirds of the time (|sin| >= 1/2); a DataArray call keeps the other dims."""
    t = np.linspace(0.0, 2.0, 20001)
    u = np.sin(2 * np.pi * 5.0 * t + 0.1)
    assert M.sign_changes_per_second(u, t) == pytest.approx(10.0)
    sat = np.clip(2 * u, -1.0, 1.0)
    assert M.fraction_at_limit(sat, 1.0, t) == pytest.approx(2 / 3, abs=1e-3)
    both = np.c_[sat, 0.5 * sat]
    np.testing.assert_allclose(M.fraction_at_limit(both, [1.0, 0.5], t), [2 / 3] * 2, atol=1e-3)
    assert M.fraction_at_limit(both, [1.0, 1.0], t)[1] == 0.0
    da = xr.DataArray(np.stack([u, -u]), dims=("trial", "time"), coords={"time": t})
    np.testing.assert_allclose(M.sign_changes_per_second(da).values, [10.0, 10.0])
