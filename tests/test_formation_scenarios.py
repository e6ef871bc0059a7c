"""The formation paper's scenarios: initial states of eq. 82 under both readings, the
ablation batch, the Monte Carlo sampler, refusals, and the follower axis of the results.
(Full runs are in tests/test_reproduce_formation.py, marked slow.)"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import fixedtime  # noqa: F401  (float64)
from fixedtime.core.validate import ParameterError
from fixedtime.scenarios import formation as fm
from fixedtime.scenarios.registry import get_scenario, prepare
from fixedtime.settings import SettingError
from fixedtime.sim.loop import SimOutput
from fixedtime.sim.results import to_dataset

pytestmark = pytest.mark.filterwarnings("ignore:VirtualLeader.chi0")

THETA0_DEG = (42.18, 66.45, 98.42, 33.46)  # notes Sec. 4.3, independent of the convention


@jax.jit
def _measure(plant, x):
    return plant.measure(0.0, x, None)


@pytest.mark.parametrize("reading", fm.READINGS)
def test_initial_states_of_eq82(reading):
    _, _, _, exp = prepare("formation/figs3-6", None, {"initial_reading": reading})
    y = _measure(exp.loop.plant, jnp.asarray(exp.x0))
    theta = np.degrees(np.linalg.norm(np.asarray(y.eta)[:, :3], axis=-1))
    np.testing.assert_allclose(theta, THETA0_DEG, atol=0.01)
    rel = np.asarray(y.chi_rel)[:, :3, 3]
    np.testing.assert_allclose(rel, fm.R0_PRINTED, atol=1e-6)
    V = np.asarray(y.V_rel)
    if reading == "text-attitudes":
        np.testing.assert_allclose(V, 0.0, atol=1e-6)
    else:  # the printed velocities fit these attitudes to their 4-5 printed digits
        assert np.abs(V[:, 3:]).max() < 0.3 and np.abs(V[:, :3]).max() < 1e-5
        # and S1's omega_x = 9e-6 rad/s exactly as printed
        assert float(np.asarray(y.V)[0, 0]) == pytest.approx(9e-6, abs=1e-12)


def test_ablation_is_one_batch_of_data_variants():
    _, _, values, exp = prepare("formation/ablation")
    assert exp.batched and exp.trial_labels == fm.VARIANTS
    c = exp.loop.controller
    lab = {k: i for i, k in enumerate(fm.VARIANTS)}
    np.testing.assert_array_equal(np.asarray(c.fuzzy), [k != "no-fuzzy" for k in fm.VARIANTS])
    np.testing.assert_array_equal(
        np.asarray(c.consensus), [k != "no-consensus" for k in fm.VARIANTS]
    )
    scale = np.asarray(c.delays.scale)
    assert scale[lab["no-delays"]] == 0 and scale[lab["delay-x4"]] == 4
    # stacked leaves: the trial axis is the last of the nested tuples' array
    A = np.moveaxis(np.asarray(c.topology.adjacency), -1, 0)  # (variants, breakpoints, n, n)
    assert A[lab["no-links"]].max() == 0
    assert A[lab["fixed-topology"]].min(axis=0).sum() == 12
    assert 0 < A[lab["paper"]].mean() < 1


def test_monte_carlo_sampler_keeps_the_grid_and_builds():
    sc = get_scenario("formation/montecarlo")
    rng = np.random.default_rng(3)
    for _ in range(3):
        over = sc.sample({k: p.value for k, p in sc.params.items()}, rng)
        assert not {"t_final", "dt", "output_dt", "control_dt"} & set(over)
        _, _, _, exp = prepare("formation/montecarlo", None, over)
        d = exp.loop.controller.delays
        assert 0.1 - 1e-9 <= d.min_delay() and d.max_delay() <= 1.55 + 1e-9
    sp = sc.spread({k: p.value for k, p in sc.params.items()}, rng)
    prepare("formation/figs3-6", None, sp)


@pytest.mark.parametrize(
    ("over", "exc", "words"),
    [
        ({"relative_positions0": [[2, 2, 2]] * 3}, SettingError, "one entry per follower"),
        ({"history_length": 100}, ParameterError, "history buffer"),
        ({"delay_mean": 0.1}, ParameterError, "be >= 0 at all times"),
        ({"inertia_uncertainty": [0.3, 0.4, -0.99, 0.4]}, None, None),
        ({"nftsm.p": 11}, ParameterError, "1 < p/q < g/h < 2"),
        ({"euler_angles": [[math.pi, 3.2, 0]] * 4}, SettingError, "euler_angles"),
        ({"euler_angles": [[math.pi, math.pi, math.pi]] * 4}, ParameterError, r"\(-pi, pi\)"),
        ({"euler_sequences": [[3, 1, 4]] * 4}, SettingError, "euler_sequences"),
        ({"euler_sequences": [[3, 1.5, 3]] * 4}, SettingError, "axes 1, 2 or 3"),
        ({"euler_sequences": [[3, 1, 3]] * 3}, SettingError, "one entry per follower"),
        ({"inertia": [22.0, -20.0, 23.0]}, ParameterError, "no negative or zero principal"),
        ({"inertia": [1.0, 1.0, 5.0]}, ParameterError, "triangle inequality"),
        ({"topology_shifts": [[0.0] * 4] * 3}, SettingError, "one per follower"),
        ({"topology_shifts": [[0.0] * 3] * 4}, SettingError, "topology_shifts"),
    ],
)
def test_bad_input_is_refused_before_any_run(over, exc, words):
    if exc is None:
        prepare("formation/figs3-6", None, over)  # a light but valid follower
        return
    with pytest.raises(exc, match=words):
        prepare("formation/figs3-6", None, over)


@pytest.mark.parametrize("axes", [(3, 1, 3), (3, 2, 1), (1, 2, 3), (2, 3, 2)])
def test_euler_sequences_agree_with_scipy(axes):
    """E = R_a R_b R_c about the moving body axes (intrinsic, active): SciPy's upper-case
    (intrinsic) ``from_euler`` of the same axes; the defaults are the notes' G18 reading."""
    from scipy.spatial.transform import Rotation

    from fixedtime.scenarios.formation import EULER_SEQUENCES, euler_rotation

    angles = (0.4, -1.1, 2.3)
    seq = "".join("XYZ"[a - 1] for a in axes)
    ref = Rotation.from_euler(seq, angles).as_matrix()
    np.testing.assert_allclose(euler_rotation(angles, axes), ref, rtol=0, atol=1e-15)
    assert EULER_SEQUENCES == ((1, 3, 3),) + ((3, 1, 3),) * 3
    s1 = Rotation.from_euler("XZ", angles[:2]).as_matrix()  # S1's printed 1-3
    np.testing.assert_allclose(euler_rotation((*angles[:2], 0.0), (1, 3, 3)), s1, atol=1e-15)


def test_an_euler_sequence_changes_that_follower_alone():
    base = prepare("formation/figs3-6", None, {"t_final": 0.2})[3]
    seqs = [[1, 3, 3], [3, 1, 3], [3, 2, 3], [3, 1, 3]]
    other = prepare("formation/figs3-6", None, {"t_final": 0.2, "euler_sequences": seqs})[3]
    x0, x1 = np.asarray(base.x0), np.asarray(other.x0)
    changed = [
        not np.array_equal(a, b)
        for a, b in zip(np.split(x0, 5)[1:], np.split(x1, 5)[1:], strict=True)
    ]
    assert changed == [False, False, True, False]


def test_results_carry_a_follower_dimension():
    _, _, _, exp = prepare("formation/figs3-6", None, {"t_final": 0.2})
    T = 3
    sig = {
        "eta": jnp.zeros((T, 4, 6)),
        "theta": jnp.zeros((T, 4)),
        "delays": jnp.zeros((T, 4, 4)),
        "u": jnp.zeros((T, 24)),
        "u_applied": jnp.zeros((T, 24)),
    }
    out = SimOutput(jnp.arange(T) * 0.1, sig, jnp.asarray(0), jnp.asarray(0.2), ())
    ds = to_dataset(out, exp.loop, exp.config)
    assert ds["eta"].dims == ("time", "follower", "eta_component")
    assert list(ds["follower"].values) == [1, 2, 3, 4]
    assert ds["theta"].dims == ("time", "follower")
    assert ds["delays"].dims == ("time", "follower", "neighbour")
    ds = fm.with_wrenches(ds, {})
    assert ds["torque"].dims == ("time", "follower", "torque_component")
    assert ds["force_cmd"].dims == ("time", "follower", "force_cmd_component")
