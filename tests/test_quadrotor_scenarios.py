"""Quadrotor scenarios (Sec. 4): build, run short, event grid, eq. 30-31 windows, sampler."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fixedtime.batch import trial_sample
from fixedtime.disturbances.quadrotor import QuadrotorFig3Disturbance, translational_bound
from fixedtime.runner import scenario_metrics, simulate_experiment
from fixedtime.scenarios.quadrotor import mean_square_errors
from fixedtime.scenarios.registry import get_scenario, prepare
from fixedtime.sim.loop import _grid_time

SHORT = {"t_final": 0.3, "output_dt": 0.01}
IDS = ("quadrotor/table1", "quadrotor/fig6", "quadrotor/table3", "quadrotor/table4")


@pytest.mark.parametrize("sid", IDS)
def test_prepares_in_sampled_mode(sid):
    _, _, v, exp = prepare(sid, None, SHORT)
    assert exp.config.mode == "sampled" and exp.config.control_dt == v["control_dt"] == 5e-3
    assert exp.loop.controller.sample_time == v["control_dt"]


def test_batched_cases_table1_and_fig6():
    _, _, _, exp = prepare("quadrotor/table1", "nftbs", {**SHORT, "case": "all"})
    assert exp.batched and len(exp.trial_labels) == 4
    xi = np.asarray(exp.loop.controller.eta.xi1)  # (channel, case)
    np.testing.assert_array_equal(xi[0], [2.0, 4.0, 5.0, 8.0])
    _, _, _, exp6 = prepare("quadrotor/fig6", "nftbs", {**SHORT, "case": "all"})
    np.testing.assert_array_equal(exp6.x0[:, 0], [-2.0, -1.0, 2.0, 3.0])
    ds = simulate_experiment(exp6)
    assert (ds.exit_status.values == "completed").all()
    assert ds.sizes["trial"] == 4


def test_failure_event_lands_on_grid_at_10s():
    _, _, v, exp = prepare("quadrotor/table3")
    cfg = exp.config
    assert cfg.mode == "sampled" and 10.0 in cfg.events
    k = round(10.0 / cfg.step)
    assert float(_grid_time(cfg, k)) == 10.0
    act = exp.loop.actuator
    u = np.array([40.0, 20.0, -20.0, 1.0])
    np.testing.assert_allclose(act(10.0 - cfg.step, u), [30.0, 15.0, -15.0, 1.0])
    np.testing.assert_allclose(act(10.0, u), [15.0, 7.5, -7.5, 0.5])
    # the 200 Hz grid too
    _, _, _, exp200 = prepare("quadrotor/table3", None, {"control_dt": 0.005})
    assert float(_grid_time(exp200.config, 2000)) == 10.0


def test_metric_windows_eq30_31():
    import xarray as xr

    t = np.linspace(0.0, 20.0, 2001)
    e = np.zeros((t.size, 4))
    e[:, 0] = np.where(t < 10.0, 0.1, 0.3)  # m
    e[:, 3] = math.radians(2.0)  # 2 deg yaw error
    ds = xr.Dataset({"e": (("time", "e_component"), e)}, coords={"time": t})
    m = mean_square_errors(ds, {"5-10 s": (5.0, 10.0), "10-20 s": (10.0, 20.0)})
    get = lambda metric, w: float(m[(m.metric == metric) & (m.window == w)].value.iloc[0])  # noqa: E731
    assert get("e_p_avg", "10-20 s") == pytest.approx(0.09, rel=1e-3)
    assert get("e_p_avg", "5-10 s") == pytest.approx(0.01, rel=2e-2)  # edge sample 0.3
    assert get("e_psi_avg", "5-10 s") == pytest.approx(4.0, rel=1e-9)  # deg^2
    assert set(m.unit) == {"m^2", "deg^2"}


def test_sampler_perturbs_only_the_plant():
    sc = get_scenario("quadrotor/table3")
    _, _, nominal, _ = prepare("quadrotor/table3")
    s = trial_sample(sc, nominal, seed=7, trial=3)
    assert s == trial_sample(sc, nominal, seed=7, trial=3)
    assert 0.9 <= s["mass_scale"] <= 1.1 and 0.9 <= s["inertia_scale"] <= 1.1
    assert all(0 <= p <= 2 * math.pi for p in s["d_sin_phase"] + s["d_rho_phase"])
    _, _, _, exp = prepare("quadrotor/table3", None, s)
    _, _, _, exp0 = prepare("quadrotor/table3")
    plant, ctrl = exp.loop.plant.params, exp.loop.controller.params
    assert plant.m == pytest.approx(0.8 * s["mass_scale"])
    assert np.asarray(plant.J)[2, 2] == pytest.approx(7e-3 * s["inertia_scale"])
    assert ctrl == exp0.loop.controller.params  # the controller keeps the nominal model
    assert exp.loop.disturbance.sin_phase == tuple(s["d_sin_phase"])


def test_disturbance_inside_observer_bound():
    d = QuadrotorFig3Disturbance()
    assert translational_bound(d) / 0.8 < 15.0  # D_bar_eta of the translational FTDO
    w = d(np.float64(30.0))
    assert np.all(np.abs(np.asarray(w.d_eta)) <= np.abs(d.sin_amp) + np.abs(d.const) + d.ramp_cap)


def test_metrics_hook_table3_short():
    sc, _, v, exp = prepare("quadrotor/table3", None, {"t_final": 10.5})
    ds = simulate_experiment(exp)
    assert str(ds.exit_status.values) == "completed"
    for var in ("e", "u", "u_applied", "d_hat_eta", "d_eta", "d_rho", "u_bar_eta"):
        assert var in ds and np.isfinite(ds[var].values).all(), var
    m = scenario_metrics(sc, ds, v)
    assert set(m.window) == {"5-10 s"}  # the 10-20 s window needs t_final >= 20
    assert np.isfinite(m.value).all()


def test_derive_splits_inputs_and_logs_the_true_total_disturbance():
    """thrust/torque as commanded and applied; d_true = Sec. 3's Delta (failure included)
    next to d_hat; under a model error it is the true q'' minus the model's b."""
    from fixedtime.observers.quadrotor_ftdo import (
        true_rotational_disturbance,
        true_translational_disturbance,
    )
    from fixedtime.plants.quadrotor import QuadrotorDisturbance
    from fixedtime.scenarios.quadrotor import _plant_params, with_inputs_and_truth

    sc, _, v, exp = prepare("quadrotor/table3", None, {"t_final": 10.5})
    ds = with_inputs_and_truth(simulate_experiment(exp), v)
    np.testing.assert_array_equal(ds.thrust.values, ds.u_applied.values[:, 0])
    np.testing.assert_array_equal(ds.torque_cmd.values, ds.u.values[:, 1:4])
    assert ds.thrust.attrs["units"] == "N" and ds.torque.attrs["units"] == "N m"
    P = _plant_params(v)
    for k in (50, 700, 1040):  # before and after the failure at 10 s
        x = np.concatenate([ds[n].values[k] for n in ("position", "velocity", "euler", "omega")])
        w = QuadrotorDisturbance(ds.d_eta.values[k], ds.d_rho.values[k])
        ua, u = ds.u_applied.values[k], ds.u.values[k]
        want_eta = true_translational_disturbance(x, ua, ds.u_bar_eta.values[k], w, P)
        want_rho = true_rotational_disturbance(x, ua, u, w, P)
        np.testing.assert_allclose(ds.d_true_eta.values[k], want_eta, atol=1e-9)
        np.testing.assert_allclose(ds.d_true_rho.values[k], want_rho, atol=1e-7)
    after = ds.time.values >= 10.3
    truth = ds.d_true_eta.values[after]
    err = ds.d_hat_eta.values[after] - truth
    assert np.sqrt(np.mean(np.sum(err**2, axis=1))) < 0.1 * np.abs(truth).max()
    # a 10 % heavier vehicle than the model, no disturbance: the thrust buys 10 % less
    # acceleration than the model says, Delta_z = -0.1 (g + z''), mean -0.981 m/s^2
    over = {"t_final": 5.0, "mass_scale": 1.1, "disturbance": "none"}
    _, _, v2, exp2 = prepare("quadrotor/table3", None, over)
    ds2 = with_inputs_and_truth(simulate_experiment(exp2), v2)
    late = ds2.time.values >= 2.0
    np.testing.assert_allclose(ds2.d_true_eta.values[late, 2].mean(), -0.981, rtol=0.02)


def test_derive_of_a_chunk_equals_each_trial_alone_bit_for_bit():
    """The Monte Carlo chunk's ``derive_trials`` (inputs split once, truth trial by trial
    with each trial's own plant) gives exactly what ``derive`` gives on each trial alone."""
    import dataclasses

    import xarray as xr

    from fixedtime.batch.simulate import derived_trials

    sc, _, v, exp = prepare("quadrotor/table3", "ftdob-nftbs", {"t_final": 0.5})
    ds = simulate_experiment(exp)
    rng = np.random.default_rng(0)
    values = [{**v, **sc.sample(v, rng)} for _ in range(3)]
    chunk = xr.concat([ds] * 3, dim="trial").transpose("trial", ...)
    alone = dataclasses.replace(sc, derive_trials=None)  # the trial-by-trial path
    got, want = derived_trials(sc, chunk, values, 2), derived_trials(alone, chunk, values, 2)
    for name in ("d_true_eta", "d_true_rho", "thrust", "torque_cmd"):
        assert got[name].dims == want[name].dims
        np.testing.assert_array_equal(got[name].values, want[name].values)
    d = got.d_true_eta.values
    assert not np.array_equal(d[0], d[1])  # each trial's own sampled vehicle


def test_table4_set_point_keys_are_validated_before_the_run():
    from fixedtime.core.validate import ParameterError

    with pytest.raises(ParameterError, match="times must increase strictly"):
        prepare("quadrotor/table4", None, {"step_times": [0.0, 5.0, 3.0, 9.0]})
    with pytest.raises(ParameterError, match="yaws must have 4 values"):
        prepare("quadrotor/table4", None, {"step_yaws": [0.0, 0.5]})
    _, _, v, exp = prepare("quadrotor/table4", None, {"step_times": [0.0, 4.0, 11.0, 15.0]})
    assert exp.loop.reference.times == (0.0, 4.0, 11.0, 15.0) == tuple(v["step_times"])
