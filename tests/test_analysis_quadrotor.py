"""The quadrotor paper's run measures: segments between reference steps, the peak outside
step transients, the observer's recovery time, input chattering."""

from __future__ import annotations

import numpy as np

from fixedtime.analysis.quadrotor import (
    input_chattering,
    peak_outside_steps,
    recovery_time,
    step_segments,
)

T = np.round(np.arange(0.0, 20.0 + 1e-9, 0.01), 10)


def test_step_segments_end_before_the_next_step():
    segs = step_segments(T, [0.0, 2.5, 13.0, 16.5])
    assert segs == [(0.0, 2.49), (2.5, 12.99), (13.0, 16.49), (16.5, 20.0)]
    assert step_segments(T, [0.0, 2.5, 13.0, 16.5], after=10.0) == segs[2:]
    assert step_segments(T, [0.0, 20.0]) == [(0.0, 19.99)]  # no sample after the last step


def test_peak_outside_steps_leaves_out_each_transient():
    x = np.where((T >= 13.0) & (T < 14.0), 5.0, 0.1)
    x[T < 10.0] = 9.0  # before the failure: not counted
    assert peak_outside_steps(T, x, 10.0, [0.0, 13.0], skip=2.0) == 0.1
    assert peak_outside_steps(T, x, 10.0, [0.0, 13.0], skip=0.5) == 5.0
    assert np.isnan(peak_outside_steps(T, x, 10.0, [10.0], skip=11.0))


def test_recovery_time_is_the_last_exit_from_the_band():
    err = np.where((T >= 10.0) & (T < 10.3), 2.0, 0.1)
    assert np.isclose(recovery_time(T, err, 0.5, 10.0, 13.0), 0.3)
    assert recovery_time(T, np.zeros_like(T), 0.5, 10.0, 13.0) == 0.0
    late = np.where(T >= 12.99, 2.0, 0.1)  # fails on the last sample before t1
    assert np.isnan(recovery_time(T, late, 0.5, 10.0, 13.0))
    assert np.isclose(recovery_time(T, late, 0.5, 10.0, 12.5), 0.0)


def test_input_chattering_counts_variation_limits_and_sign_changes():
    t = np.linspace(0.0, 1.0, 1001)
    tau = np.sign(np.sin(2 * np.pi * 5 * t + 0.1))  # 5 Hz bang-bang: 10 sign changes / s
    u = np.c_[np.full_like(t, 30.0), 15.0 * tau, np.zeros((t.size, 2))]
    row = input_chattering(u, t, (30.0, 15.0, 15.0, 15.0))
    assert row["TV u_f [N]"] == 0.0 and row["u_f at limit [%]"] == 100.0
    assert np.isclose(row["TV tau [N m]"], 10 * 30.0) and row["tau at limit [%]"] == 100.0
    assert np.isclose(row["tau sign changes [1/s]"], 10.0 / 3)  # one channel of three
