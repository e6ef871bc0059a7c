"""Space manipulator scenarios (space-manipulator-dobftsmc, Sec. 4): every scenario
prepares, a short tables4-6 run, the Sec. 4.3 disturbance and its truncation, the sampler."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fixedtime.batch import trial_sample
from fixedtime.disturbances.space import (
    dropped_amplitude,
    kept_terms,
    sec4_disturbance,
    sec43_disturbance,
    weierstrass,
)
from fixedtime.references.space import initial_joints, space_reference
from fixedtime.runner import simulate_experiment
from fixedtime.scenarios import space_manipulator as sc
from fixedtime.scenarios.registry import controllers_for, get_scenario, prepare, resolve

SCENARIOS = (
    "space-manipulator/fig4",
    "space-manipulator/fig5",
    "space-manipulator/tables4-6",
    "space-manipulator/montecarlo",
)


@pytest.mark.parametrize("scenario_id", SCENARIOS)
def test_every_scenario_and_controller_prepares(scenario_id):
    scenario = get_scenario(scenario_id)
    for name in controllers_for(scenario):
        _, _, _, exp = prepare(scenario_id, name)
        n = len(exp.loop.plant.state_names) if not exp.batched else exp.x0.shape[1]
        assert exp.x0.shape[-1] == n


def test_observer_batches_cover_the_printed_cases():
    _, _, v4, e4 = prepare("space-manipulator/fig4")
    assert e4.batched and len(e4.trial_labels) == 6
    np.testing.assert_array_equal(np.asarray(e4.loop.controller.x_hat0), v4["x_hat0s"])
    _, _, v5, e5 = prepare("space-manipulator/fig5")
    np.testing.assert_array_equal(
        np.asarray(e5.loop.controller.gains.T_d), (0.5, 1.5, 3.0, 5.0, 8.0, 10.0)
    )
    assert np.all(np.asarray(e5.loop.controller.x_hat0) == 2.0)


def test_model_is_nine_tenths_of_the_true_masses():
    _, _, v, exp = prepare("space-manipulator/tables4-6", "dobftsmc")
    true = np.asarray(exp.loop.plant.params.masses)
    model = np.asarray(exp.loop.controller.model.params.masses)
    np.testing.assert_allclose(model, 0.9 * true, rtol=1e-15)
    np.testing.assert_allclose(true, (100, 4.25, 7, 7, 4.25, 4.25, 4.25, 4.25))


@pytest.mark.slow  # moved from the default run: it kept that run near 15 min
def test_short_tables_run_ftsmc():
    _, _, v, exp = prepare("space-manipulator/tables4-6", "ftsmc", {"t_final": 0.2})
    ds = simulate_experiment(exp)
    assert str(ds.exit_status.values) == "completed"
    np.testing.assert_allclose(ds.e.values[0], v["e1_0"], atol=1e-12)
    # the logged disturbance is Sec. 4's d(t)
    t = ds.time.values
    np.testing.assert_allclose(ds.d.values[:, 1], 0.03 * np.sin(2 * t), atol=1e-15)
    np.testing.assert_allclose(ds.d.values[:, 6], 0.02 * np.sin(3 * t), atol=1e-15)
    metrics = get_scenario("space-manipulator/tables4-6").metrics(ds, v)
    for key in ("iae", "itae", "energy"):
        assert (metrics.metric == key).sum() == 7
    # f_true after the run equals eq. (10) evaluated directly at one sample
    f = sc.lumped_truth(*(ds[k].values[None, :3] for k in ("q", "qdot", "u_applied", "d")),
                        [sc.plant_params(v)], sc.model_params(v))  # fmt: skip
    assert f.shape == (1, 3, 7) and np.isfinite(f).all()


@pytest.mark.slow  # moved from the default run: it kept that run near 15 min
def test_run_logs_f_true_beside_f_hat(tmp_path):
    """`fixedtime run` of tables4-6 writes f_true (eq. 10, from the true plant) next to the
    observer's f_hat; after T_d = 0.5 s the estimate has converged onto it (Theorem 2)."""
    import xarray as xr

    from fixedtime.runner import run

    res = run("space-manipulator/tables4-6", "dobftsmc", {"t_final": 1.0}, tmp_path / "r")
    ds = xr.open_dataset(tmp_path / "r" / "timeseries.nc")
    assert ds.f_true.attrs["units"] == "rad/s^2" and ds.f_true.shape == ds.f_hat.shape
    err = np.linalg.norm(ds.f_true.values - ds.f_hat.values, axis=-1)
    scale = np.linalg.norm(ds.f_true.values, axis=-1).max()
    late = ds.time.values >= 0.8
    assert err[late].max() < 0.1 * scale
    assert err[0] > 3 * err[late].max()  # it was not there from the start
    assert res.dataset.f_true.shape == ds.f_true.shape


def test_sec4_disturbance_values():
    d = sec4_disturbance()
    t = 0.7
    want = [0.03 * math.sin(t), 0.03 * math.sin(2 * t), 0.01 * math.sin(t),
            0.01 * math.sin(2 * t), 0.02 * math.sin(t), 0.01 * math.sin(3 * t),
            0.02 * math.sin(3 * t)]  # fmt: skip
    np.testing.assert_allclose(np.asarray(d(t)), want, atol=1e-16)


def test_sec43_disturbance_values():
    g, t = -1.7, 1.3
    d = sec43_disturbance(g)
    phi = float(d.phi(t))
    want = g * np.array([0.03 * math.cos(t), 0.01 * math.cos(2 * t), 0.01 * math.sin(2 * t),
                         0.03 * math.sin(t), 0.02 + 0.01 * phi, 0.01 * phi, 0.01])  # fmt: skip
    np.testing.assert_allclose(np.asarray(d(t)), want, atol=1e-16)


def test_weierstrass_truncation_at_nyquist():
    # dt = 1 ms: 6^4 dt = 1.296 <= pi < 6^5 dt = 7.776, so r = 0..4 are kept
    assert kept_terms(200, 6.0, 1e-3, math.pi) == 5
    assert kept_terms(200, 6.0, 1e-4, math.pi) == 6
    assert kept_terms(3, 6.0, 1e-9, math.pi) == 4  # never more than N + 1
    bound = dropped_amplitude(200, 6.0, 0.7, 5)
    direct = sum(6.0 ** (-0.7 * r) for r in range(5, 201))
    assert bound == pytest.approx(direct, rel=1e-12)
    assert 2.6e-3 < bound < 2.7e-3
    phi = weierstrass(200, 6.0, 0.7, 1e-3, math.pi)
    assert phi.dropped == pytest.approx(bound, rel=1e-12)
    # the untruncated sum differs from ours by at most the bound, and is not far inside it
    gaps = []
    for t in (0.1, 0.37, 1.0, 2.5, 4.99):
        full = math.fsum(6.0 ** (-0.7 * r) * math.sin(6.0**r * t) for r in range(201))
        gaps.append(abs(full - float(phi(t))))
        assert gaps[-1] <= bound + 1e-15
    assert max(gaps) > 0.1 * bound


def test_sampler_perturbs_only_the_plant_masses():
    scenario = get_scenario("space-manipulator/montecarlo")
    values = resolve(scenario, "dobftsmc", {})
    samples = [trial_sample(scenario, values, 0, i) for i in range(3)]
    assert all(set(s) == {"mass_factors", "disturbance_gain"} for s in samples)
    assert samples[0] != samples[1]
    assert samples[0] == trial_sample(scenario, values, 0, 0)  # reproducible
    _, _, v0, base = prepare("space-manipulator/montecarlo", "dobftsmc")
    _, _, v1, pert = prepare("space-manipulator/montecarlo", "dobftsmc", samples[0])
    true0, true1 = (np.asarray(e.loop.plant.params.masses) for e in (base, pert))
    np.testing.assert_allclose(true1, true0 * np.asarray(samples[0]["mass_factors"]))
    assert not np.allclose(true1, true0)
    # the controller's model, the inertias, the reference and the initial state are untouched
    np.testing.assert_array_equal(
        np.asarray(pert.loop.controller.model.params.masses),
        np.asarray(base.loop.controller.model.params.masses),
    )
    assert pert.loop.plant.params.inertias == base.loop.plant.params.inertias
    np.testing.assert_array_equal(pert.x0, base.x0)
    assert float(pert.loop.disturbance.gain) == samples[0]["disturbance_gain"]


def test_reference_and_initial_state():
    ref = space_reference()
    q0, qd0 = initial_joints(ref)
    np.testing.assert_allclose(q0 - np.asarray(ref.trajectory(0.0).q), sc.ref_space.INITIAL_ERROR)
    assert np.all(np.abs(q0 - np.asarray(ref.trajectory(0.0).q)) <= 0.5)
    np.testing.assert_array_equal(qd0, 0.0)


def test_f_true_of_a_chunk_equals_each_trial_alone_bit_for_bit():
    """The Monte Carlo chunk's ``derive_trials`` gives exactly what ``derive`` gives on
    each trial alone, each trial with its own sampled true masses."""
    import dataclasses

    import xarray as xr

    from fixedtime.batch.simulate import derived_trials

    rng = np.random.default_rng(1)
    logs = {k: rng.normal(size=(3, 40, 7)) for k in ("q", "qdot", "u_applied", "d")}
    ds = xr.Dataset({k: (("trial", "time", "joint"), a) for k, a in logs.items()})
    scenario, _, v, _ = prepare("space-manipulator/montecarlo", "dobftsmc", {})
    values = [{**v, **scenario.sample(v, rng)} for _ in range(3)]
    alone = dataclasses.replace(scenario, derive_trials=None)  # the trial-by-trial path
    got, want = derived_trials(scenario, ds, values, 2), derived_trials(alone, ds, values, 2)
    np.testing.assert_array_equal(got.f_true.values, want.f_true.values)
    # each trial's own plant: trial 0's log under trial 1's masses gives another f_true
    other = sc.with_f_true(ds.isel(trial=[0]), values[1]).f_true.values[0]
    assert not np.array_equal(got.f_true.values[0], other)
