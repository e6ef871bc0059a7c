"""Head-to-head: the arm paper's closed loop in fixedtime and in the tools a user would
otherwise pick.

One loop, arm-admittance/fig2 (2-link arm of Sec. IV, q(0) = [1.1, 1.5], q_r = [0.6, 1.7],
exact model, no disturbance, 50 N m per-joint saturation), 20 s at 1 kHz RK4, under two
laws: the Feng-Yu-Man TSM (``tsm``) and the paper's non-singular fixed-time SMC
(``nsft``, eq. 17-27). Ours is built through the public scenario API (``prepare`` then
``simulate`` / ``simulate_batch``), exactly what a user runs. The peers, written here:

* python-control 0.10: a discrete-time ``control.nlsys`` whose update is the same RK4
  step, run by ``control.input_output_response`` (fixed step, the same loop);
* OpenSMC 2.0: its ``Simulator`` (fixed-step RK4, the control computed once a step and
  held). OpenSMC's laws are single-input (they read x[0], x[1]), so the law is ours,
  written as an OpenSMC ``Controller``, on the arm written as an OpenSMC ``Plant``. Since
  its loop holds u over a step, it is compared with ours in sampled mode at
  control_dt = dt (same semantics);
* SciPy ``solve_ivp`` with a fixed-step RK4 ``OdeSolver`` class (the same loop), and
  ``solve_ivp``'s default RK45 at its default tolerances (what a user gets; it crawls on
  the switching laws, so it runs under a wall-clock budget and reports how far it got);
* a NumPy step loop (RK4, the law re-evaluated at every stage, as ours);
* a numba ``@njit`` loop of the same equations, scalar arithmetic; and 1000 trials (the
  true arm's L perturbed per trial, the model nominal, as ``simulate_batch`` gets them)
  with ``prange`` on all cores.

Before any timing each implementation's q(t) is compared with ours on the output grid:
fixed-step ones to 1e-8 rad (with the chattering rule of ``CHATTER_BOUND``), RK45 to its
tolerance rtol max|q| + atol; a mismatch exits non-zero. Prints a table, then one JSON
line, and writes benchmarks/results/peers.json (see benchrecord.py). ``--profile``
instead prints where our loop's time goes.

    .venv/bin/python benchmarks/bench_peers.py [--trials 1000] [--laws tsm,nsft]
        [--t-final 20] [--output-dt 0.01] [--rk45-budget 60] [--skip-slow] [--profile]
        [--results DIR]
"""

from __future__ import annotations

import argparse
import datetime
import functools
import importlib.util
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np

FIXED_STEP_TOL = 1e-8  # rad, max |q - q_ours| over the output grid, fixed-step peers
# A law that switches on sign(s) (and sig^0.5(s)) chatters at 1 kHz: float64 rounding can
# flip a sign at one step, and q then differs by about one step's switching (TSM:
# K dt^2 = 2e-5 rad), not more. Such a trial may differ up to CHATTER_BOUND; a single
# trial only if one ulp of q(0) moves our own q(t) beyond 1e-8 (then float64 does not
# fix q to 1e-8), a batch in at most MAX_FLIPS of its trials.
CHATTER_BOUND = 1e-4  # rad
MAX_FLIPS = 0.1  # observed: 1 of 1000 (tsm), 37-49 of 1000 (nsft, model != plant)
RTOL, ATOL = 1e-3, 1e-6  # solve_ivp's defaults: the adaptive RK45 rows use them
SCENARIO = "arm-admittance/fig2"


def have(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


# --------------------------------------------------------------------------- the problem
@dataclass(frozen=True)
class Problem:
    """Everything the peers need, read from the scenario's resolved keys (so it follows
    the registry's defaults)."""

    law: str
    L: tuple[float, ...]  # the true arm (= the controller's model: exact model)
    g: float
    q0: tuple[float, float]
    qdot0: tuple[float, float]
    q_r: tuple[float, float]
    limit: float
    dt: float
    t_final: float
    output_dt: float
    gains: dict

    @property
    def n_steps(self) -> int:
        return round(self.t_final / self.dt)

    @property
    def every(self) -> int:
        return round(self.output_dt / self.dt)

    @property
    def x0(self) -> np.ndarray:
        return np.array([*self.q0, *self.qdot0], float)

    @property
    def times(self) -> np.ndarray:
        return self.output_dt * np.arange(self.n_steps // self.every + 1)


def problem(law: str, t_final: float, output_dt: float) -> Problem:
    from fixedtime.scenarios.registry import prepare

    _, _, v, _ = prepare(SCENARIO, law, {"t_final": t_final, "output_dt": output_dt})
    assert v["disturbance"] == "none" and float(v["model_scale"]) == 1.0
    assert tuple(v["L_scale"]) == (1.0,) * 5
    gains = {k.split(".", 1)[1]: v[k] for k in v if k.startswith(f"{law}.")}
    if law == "tsm":
        assert gains["switching"] == "sign"
    return Problem(
        law=law,
        L=tuple(float(x) for x in v["L"]),
        g=float(v["g"]),
        q0=tuple(v["q0"]),
        qdot0=tuple(v["qdot0"]),
        q_r=tuple(v["q_r"]),
        limit=float(v["torque_limit"]),
        dt=float(v["dt"]),
        t_final=float(v["t_final"]),
        output_dt=float(v["output_dt"]),
        gains=gains,
    )


def nsft_constants(g: dict) -> tuple[float, ...]:
    """(theta, rho, alpha, phi, psi, ln theta, beta1, beta2) of eq. 17-25."""
    th, rho = float(g["theta"]), float(g["rho"])
    lt = math.log(th)
    den = rho - th * lt
    return th, rho, float(g["alpha"]), (-1.0 - lt) / den, th ** (2 * rho - 2) / den, lt


# --------------------------------------------------------------------- NumPy (reference)
def numpy_parts(p: Problem) -> tuple[Callable, Callable]:
    """(mcg, law) in NumPy arrays, the way a user writes them: mcg(q, q') = (M, C, G) of
    eq. 1, law(q, q', M, C, G) = tau before the 50 N m clip."""
    L1, L2, L3, L4, L5 = p.L
    grav, qr = p.g, np.asarray(p.q_r, float)

    def mcg(q, qd):
        c2, s2 = np.cos(q[1]), np.sin(q[1])
        c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
        M = np.array([[L1 + L2 + 2 * L3 * c2, L2 + L3 * c2], [L2 + L3 * c2, L2]])
        C = np.array([[-L3 * qd[1] * s2, -L3 * (qd[0] + qd[1]) * s2], [L3 * qd[0] * s2, 0.0]])
        G = np.array([L4 * grav * c1 + L5 * grav * c12, L5 * grav * c12])
        return M, C, G

    def sig(x, a):
        return np.sign(x) * np.abs(x) ** a

    if p.law == "nsft":
        th, rho, alpha, phi, psi, lt = nsft_constants(p.gains)
        K1, K2, K3, K4, K5, K6 = (
            np.asarray(p.gains[k], float) for k in ("K1", "K2", "K3", "K4", "K5", "K6")
        )
        b1, b2 = float(p.gains["beta1"]), float(p.gains["beta2"])

        def law(q, qd, M, C, G):  # eq. 17-27, q_r constant, tau_e = 0
            e, edot = qr - q, -qd
            ax = np.abs(e)
            inside = ax <= th
            ex = np.exp(ax * lt)
            h = np.where(inside, phi * sig(e, rho + 1) + psi * ex * e, sig(e, rho))
            hp_in = (rho + 1) * phi * ax**rho + psi * (1 + ax * lt) * ex
            hp = np.where(inside, hp_in, rho * np.maximum(ax, th) ** (rho - 1))
            offset = K1 * h + K2 * sig(e, alpha)  # eta (eq. 23)
            rate = (K1 * hp + alpha * K2 * ax ** (alpha - 1)) * edot  # eta'
            s = edot + offset  # S (eq. 20)
            tau0 = K3 * sig(s, b1) + K4 * sig(s, b2)
            tau1 = K5 * s + K6 * np.sign(s)
            return M @ rate + C @ offset + G + tau0 + tau1

    else:
        pp, qq, beta = int(p.gains["p"]), int(p.gains["q"]), float(p.gains["beta"])
        K = np.asarray(p.gains["K"], float)

        def law(q, qd, M, C, G):  # Feng-Yu-Man, e = q - q_r
            e, edot = q - qr, qd
            s = e + sig(edot, pp / qq) / beta
            a = -beta * (qq / pp) * sig(edot, 2 - pp / qq)
            return M @ a + C @ qd + G - M @ (K * np.sign(s))

    return mcg, law


def numpy_field(p: Problem) -> Callable[[np.ndarray], np.ndarray]:
    """x' of the closed loop (law, clip, plant eq. 1), x = [q1, q2, q1', q2']."""
    mcg, law = numpy_parts(p)
    lim = p.limit

    def field(x):
        q, qd = x[:2], x[2:]
        M, C, G = mcg(q, qd)
        tau = np.clip(law(q, qd, M, C, G), -lim, lim)
        return np.concatenate([qd, np.linalg.solve(M, tau - C @ qd - G)])

    return field


def rk4(f, x, h):
    k1 = f(x)
    k2 = f(x + h / 2 * k1)
    k3 = f(x + h / 2 * k2)
    k4 = f(x + h * k3)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def run_numpy(p: Problem) -> np.ndarray:
    """The NumPy step loop: q on the output grid, (n_out, 2)."""
    f, x, h = numpy_field(p), p.x0.copy(), p.dt
    out = np.empty((p.n_steps // p.every + 1, 2))
    out[0] = x[:2]
    for k in range(1, p.n_steps + 1):
        x = rk4(f, x, h)
        if k % p.every == 0:
            out[k // p.every] = x[:2]
    return out


# ------------------------------------------------------------------------------ ours
def ours_experiment(p: Problem):
    from fixedtime.scenarios.registry import prepare

    _, _, _, exp = prepare(SCENARIO, p.law, {"t_final": p.t_final, "output_dt": p.output_dt})
    return exp


def ours_sampled_config(cfg):
    """Our loop with the control held over each RK4 step (OpenSMC's semantics)."""
    from fixedtime.sim.loop import SimConfig

    return SimConfig(
        t_final=cfg.t_final, dt=cfg.dt, output_dt=cfg.output_dt, mode="sampled", control_dt=cfg.dt
    )


def run_ours(p: Problem, sampled: bool = False) -> Callable[[], np.ndarray]:
    import jax

    from fixedtime.sim.loop import simulate

    exp = ours_experiment(p)
    cfg = ours_sampled_config(exp.config) if sampled else exp.config

    def go(x0=exp.x0):
        out = simulate(exp.loop, x0, cfg)
        return np.asarray(jax.block_until_ready(out.signals["q"]))

    return go


# ---------------------------------------------------------------------------- SciPy
def scipy_rk4_solver():
    """Classical RK4 at a fixed step as a SciPy ``OdeSolver`` (``solve_ivp(method=...)``
    takes a solver class): the same loop inside SciPy's solver interface."""
    from scipy.integrate import DenseOutput, OdeSolver

    class Linear(DenseOutput):
        def __init__(self, t_old, t, y_old, y):
            super().__init__(t_old, t)
            self.y_old, self.dy = y_old, y - y_old

        def _call_impl(self, t):
            w = (np.asarray(t) - self.t_old) / (self.t - self.t_old)
            return self.y_old[:, None] + self.dy[:, None] * np.atleast_1d(w)

    class RK4(OdeSolver):
        def __init__(self, fun, t0, y0, t_bound, vectorized=False, h=1e-3, **extraneous):
            super().__init__(fun, t0, y0, t_bound, vectorized)
            self.h, self.k, self.start = h, 0, t0
            self.y_old = None

        def _step_impl(self):
            t, y, h, f = self.t, self.y, self.h, self.fun
            k1 = f(t, y)
            k2 = f(t + h / 2, y + h / 2 * k1)
            k3 = f(t + h / 2, y + h / 2 * k2)
            k4 = f(t + h, y + h * k3)
            self.y_old = y
            self.y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            self.k += 1
            self.t = min(self.start + self.k * h, self.t_bound)
            return True, None

        def _dense_output_impl(self):
            return Linear(self.t_old, self.t, self.y_old, self.y)

    return RK4


def run_scipy(p: Problem) -> np.ndarray:
    """solve_ivp with the fixed-step RK4 solver class; q at every step, then the grid."""
    from scipy.integrate import solve_ivp

    f = numpy_field(p)
    sol = solve_ivp(lambda t, x: f(x), (0.0, p.t_final), p.x0, method=scipy_rk4_solver(), h=p.dt)
    assert sol.success and sol.y.shape[1] == p.n_steps + 1, sol.message
    return sol.y[:2, :: p.every].T


class Budget(Exception):
    pass


def run_scipy_rk45(p: Problem, budget: float) -> tuple[np.ndarray | None, dict]:
    """solve_ivp's default RK45 at its default tolerances (rtol 1e-3, atol 1e-6), what a
    user gets; stopped after ``budget`` wall seconds (the switching laws make it crawl)."""
    from scipy.integrate import solve_ivp

    f, t_start, reached = numpy_field(p), time.perf_counter(), [0.0]

    def rhs(t, x):
        if time.perf_counter() - t_start > budget:
            raise Budget
        reached[0] = max(reached[0], t)
        return f(x)

    try:
        sol = solve_ivp(rhs, (0.0, p.t_final), p.x0, method="RK45", t_eval=p.times)
    except Budget:
        return None, {"reached_s": reached[0], "budget_s": budget}
    return sol.y[:2].T, {"nfev": int(sol.nfev)}


# ------------------------------------------------------------------- python-control
def run_python_control(p: Problem) -> np.ndarray:
    """Discrete-time nlsys whose update is the RK4 step of the same closed loop."""
    import control

    f, h = numpy_field(p), p.dt
    sys_d = control.nlsys(
        lambda t, x, u, params: rk4(f, x, h),
        None,
        inputs=0,
        states=4,
        outputs=4,
        dt=h,
        name="arm_closed_loop",
    )
    T = h * np.arange(p.n_steps + 1)
    resp = control.input_output_response(sys_d, T, 0.0, p.x0)
    return np.asarray(resp.states)[:2, :: p.every].T


# --------------------------------------------------------------------------- OpenSMC
def run_opensmc(p: Problem) -> np.ndarray:
    """OpenSMC's Simulator (RK4, u computed once a step and held), the arm of eq. 1 as an
    OpenSMC ``Plant`` and our law as an OpenSMC ``Controller``.

    OpenSMC's own ``TwoLinkArm`` has the same structure (physical parameters m1 = 4.08,
    lc1 = 0.5, I1 = 0.88, m2 = 1, l1 = 1, lc2 = 0.87, I2 = 0.0031 give the lumped L), but
    it sums M in another order: a 1-ulp different M, which the sign-switching TSM turns
    into 7e-5 rad after 20 s (so does ours with L1 moved by one ulp), so the check could
    not hold to 1e-8 rad (``CHATTER_BOUND``). Its speed is the same (within 10 %)."""
    from opensmc.core import Controller, Plant
    from opensmc.simulator import Simulator

    mcg, law = numpy_parts(p)
    lim = p.limit

    class PaperArm(Plant):
        def __init__(self):
            super().__init__(n_states=4, n_inputs=2, n_outputs=2, name="PaperArm")

        def dynamics(self, t, x, u, d=None):
            q, qd = x[:2], x[2:]
            M, C, G = mcg(q, qd)
            return np.concatenate([qd, np.linalg.solve(M, u - C @ qd - G)])

    class PaperLaw(Controller):
        def compute(self, t, x, xref, plant=None, **kw):
            q, qd = x[:2], x[2:]
            return np.clip(law(q, qd, *mcg(q, qd)), -lim, lim), {}

    res = Simulator(dt=p.dt, T=p.t_final, method="rk4").run(PaperLaw(), PaperArm(), x0=p.x0)
    return res["x"][:: p.every, :2]


# ----------------------------------------------------------------------------- numba
@functools.cache
def numba_kernels():
    """The numba loop (compiled at the first call): one trial, and a prange batch."""
    import numba as nb

    @nb.njit(cache=False, fastmath=False, inline="always")
    def sig(x, a):
        if x > 0:
            return x**a
        if x < 0:
            return -((-x) ** a)
        return 0.0

    @nb.njit(inline="always")
    def sgn(x):
        return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)

    @nb.njit(inline="always")
    def field(x, Lm, L, grav, lim, qr, law, c, out):
        """Closed-loop x': the law with the model Lm, the plant with L."""
        q1, q2, w1, w2 = x[0], x[1], x[2], x[3]
        L1, L2, L3, L4, L5 = Lm[0], Lm[1], Lm[2], Lm[3], Lm[4]
        c2, s2 = math.cos(q2), math.sin(q2)
        c1, c12 = math.cos(q1), math.cos(q1 + q2)
        m11, m12, m22 = L1 + L2 + 2 * L3 * c2, L2 + L3 * c2, L2
        C11, C12, C21 = -L3 * w2 * s2, -L3 * (w1 + w2) * s2, L3 * w1 * s2
        G1, G2 = L4 * grav * c1 + L5 * grav * c12, L5 * grav * c12
        if law == 1:  # nsft; c = [th, rho, alpha, phi, psi, lt, b1, b2, K1.., K6..]
            th, rho, alpha, phi, psi, lt, b1, b2 = c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]
            v0 = 0.0
            v1 = 0.0
            r0 = 0.0
            r1 = 0.0
            t0 = 0.0
            t1 = 0.0
            for j in range(2):
                e = qr[j] - (q1 if j == 0 else q2)
                edot = -(w1 if j == 0 else w2)
                ax = abs(e)
                if ax <= th:
                    ex = math.exp(ax * lt)
                    h = phi * sig(e, rho + 1) + psi * ex * e
                    hp = (rho + 1) * phi * ax**rho + psi * (1 + ax * lt) * ex
                else:
                    h = sig(e, rho)
                    hp = rho * ax ** (rho - 1)
                K1, K2, K3 = c[8 + j], c[10 + j], c[12 + j]
                K4, K5, K6 = c[14 + j], c[16 + j], c[18 + j]
                off = K1 * h + K2 * sig(e, alpha)
                rate = (K1 * hp + alpha * K2 * ax ** (alpha - 1)) * edot
                s = edot + off
                tsw = K3 * sig(s, b1) + K4 * sig(s, b2) + K5 * s + K6 * sgn(s)
                if j == 0:
                    v0, r0, t0 = off, rate, tsw
                else:
                    v1, r1, t1 = off, rate, tsw
            u1 = m11 * r0 + m12 * r1 + C11 * v0 + C12 * v1 + G1 + t0
            u2 = m12 * r0 + m22 * r1 + C21 * v0 + G2 + t1
        else:  # tsm; c = [p/q, beta, K1, K2]
            r, beta = c[0], c[1]
            s1 = q1 - qr[0] + sig(w1, r) / beta
            s2_ = q2 - qr[1] + sig(w2, r) / beta
            a1 = -beta / r * sig(w1, 2 - r) - c[2] * sgn(s1)
            a2 = -beta / r * sig(w2, 2 - r) - c[3] * sgn(s2_)
            u1 = m11 * a1 + m12 * a2 + C11 * w1 + C12 * w2 + G1
            u2 = m12 * a1 + m22 * a2 + C21 * w1 + G2
        u1 = min(max(u1, -lim), lim)
        u2 = min(max(u2, -lim), lim)
        L1, L2, L3, L4, L5 = L[0], L[1], L[2], L[3], L[4]  # the true arm
        m11, m12, m22 = L1 + L2 + 2 * L3 * c2, L2 + L3 * c2, L2
        C11, C12, C21 = -L3 * w2 * s2, -L3 * (w1 + w2) * s2, L3 * w1 * s2
        G1, G2 = L4 * grav * c1 + L5 * grav * c12, L5 * grav * c12
        b1_ = u1 - (C11 * w1 + C12 * w2) - G1
        b2_ = u2 - C21 * w1 - G2
        # Gauss-Jordan without pivoting (the order of fixedtime.core.linalg.solve_spd)
        r01, rb0 = m12 / m11, b1_ / m11
        p22, pb2 = m22 - m12 * r01, b2_ - m12 * rb0
        a2_ = pb2 / p22
        a1_ = rb0 - r01 * a2_
        out[0], out[1], out[2], out[3] = w1, w2, a1_, a2_

    @nb.njit
    def trial(x0, Lm, L, grav, lim, qr, law, c, dt, n, every, qs):
        x = x0.copy()
        k1, k2, k3, k4 = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
        y = np.empty(4)
        qs[0, 0], qs[0, 1] = x[0], x[1]
        for k in range(1, n + 1):
            field(x, Lm, L, grav, lim, qr, law, c, k1)
            for i in range(4):
                y[i] = x[i] + dt / 2 * k1[i]
            field(y, Lm, L, grav, lim, qr, law, c, k2)
            for i in range(4):
                y[i] = x[i] + dt / 2 * k2[i]
            field(y, Lm, L, grav, lim, qr, law, c, k3)
            for i in range(4):
                y[i] = x[i] + dt * k3[i]
            field(y, Lm, L, grav, lim, qr, law, c, k4)
            for i in range(4):
                x[i] = x[i] + dt / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i])
            if k % every == 0:
                qs[k // every, 0], qs[k // every, 1] = x[0], x[1]

    @nb.njit(parallel=True)
    def batch(x0s, Lm, Ls, grav, lim, qr, law, c, dt, n, every, qs):
        for i in nb.prange(x0s.shape[0]):
            trial(x0s[i], Lm, Ls[i], grav, lim, qr, law, c, dt, n, every, qs[i])

    return trial, batch


def numba_args(p: Problem) -> tuple:
    if p.law == "nsft":
        th, rho, alpha, phi, psi, lt = nsft_constants(p.gains)
        c = [th, rho, alpha, phi, psi, lt, float(p.gains["beta1"]), float(p.gains["beta2"])]
        for k in ("K1", "K2", "K3", "K4", "K5", "K6"):
            c += [float(v) for v in p.gains[k]]
        law = 1
    else:
        r = int(p.gains["p"]) / int(p.gains["q"])
        c, law = [r, float(p.gains["beta"]), *map(float, p.gains["K"])], 0
    return (p.g, p.limit, np.asarray(p.q_r, float), law, np.asarray(c, float))


def run_numba(p: Problem, kernels) -> np.ndarray:
    trial, _ = kernels
    g, lim, qr, law, c = numba_args(p)
    qs = np.empty((p.n_steps // p.every + 1, 2))
    L = np.asarray(p.L, float)
    trial(p.x0, L, L, g, lim, qr, law, c, p.dt, p.n_steps, p.every, qs)
    return qs


def run_numba_batch(p: Problem, kernels, x0s: np.ndarray, Ls: np.ndarray) -> np.ndarray:
    """Trials of the true arm Ls[i] (the model stays the nominal p.L), prange over trials."""
    _, batch = kernels
    g, lim, qr, law, c = numba_args(p)
    qs = np.empty((len(x0s), p.n_steps // p.every + 1, 2))
    batch(x0s, np.asarray(p.L, float), Ls, g, lim, qr, law, c, p.dt, p.n_steps, p.every, qs)
    return qs


# ------------------------------------------------------------------------ batch (ours)
def ours_batch(p: Problem, trials: int):
    """``trials`` arm trials, the true arm's L perturbed (the scenario's sampler), stacked
    for simulate_batch; returns (go, x0s, Ls)."""
    import jax

    from fixedtime.core.pytree import stack
    from fixedtime.core.seeding import trial_generators
    from fixedtime.scenarios.registry import get_scenario, prepare
    from fixedtime.sim.loop import simulate_batch

    over = {"t_final": p.t_final, "output_dt": p.output_dt}
    sample = get_scenario(SCENARIO).sample
    loops, x0s, Ls = [], [], []
    for g in trial_generators(0, trials):
        _, _, _, e = prepare(SCENARIO, p.law, {**over, **sample({}, g)})
        loops.append(e.loop)
        x0s.append(e.x0)
        Ls.append(e.loop.plant.params.L)
    batch, x0s = stack(loops), np.stack(x0s)
    cfg = e.config

    def go(x0s=x0s):
        out = simulate_batch(batch, x0s, cfg)
        return np.asarray(jax.block_until_ready(out.signals["q"]))

    return go, x0s, np.asarray(Ls, float)


def ulp_spread(go: Callable, x0: np.ndarray, q: np.ndarray) -> np.ndarray:
    """How far rounding alone moves this loop's q(t): max |q(x0') - q(x0)| over x0' = x0
    with both angles moved one ulp up, then one ulp down (per trial if batched).

    A law that switches on sign(s) at a sample can turn a 1-ulp difference into a
    different sign at some step, and q then differs by about the chattering amplitude
    (1e-5 rad for the TSM at 1 kHz): no implementation whose arithmetic is not
    bit-identical to ours can be checked closer than that."""
    out = np.zeros(q.shape[:-2])
    for direction in (np.inf, -np.inf):
        x1 = np.array(x0, float)
        x1[..., :2] = np.nextafter(x1[..., :2], direction)
        out = np.maximum(out, np.max(np.abs(go(x1) - q), axis=(-2, -1)))
    return out


# ----------------------------------------------------------------------------- profile
def jax_scalar_loop(p: Problem, with_jit: bool = False):
    """The numba loop's equations in jax.numpy, one lax.scan of RK4 steps with the law
    re-evaluated at every stage, no logging and no checks: what XLA makes of this loop
    written for it (a bound for our generic block loop on the same compiler)."""
    import jax
    import jax.numpy as jnp

    L1, L2, L3, L4, L5 = p.L
    grav, lim = p.g, p.limit
    qr = jnp.asarray(p.q_r)

    def sig(x, a):
        ax = jnp.abs(x)
        safe = jnp.where(ax == 0, 1.0, ax)
        return jnp.where(ax == 0, 0.0, jnp.sign(x) * safe**a)

    if p.law == "nsft":
        th, rho, alpha, phi, psi, lt = nsft_constants(p.gains)
        K1, K2, K3, K4, K5, K6 = (
            jnp.asarray(p.gains[k], float) for k in ("K1", "K2", "K3", "K4", "K5", "K6")
        )
        b1 = float(p.gains["beta1"])

        def accel(e, edot):  # (eta', eta, tau0 + tau1) per joint
            ax = jnp.abs(e)
            inside = ax <= th
            ex = jnp.exp(ax * lt)
            h = jnp.where(inside, phi * sig(e, rho + 1) + psi * ex * e, sig(e, rho))
            hp_in = (rho + 1) * phi * sig(ax, rho) + psi * (1 + ax * lt) * ex
            hp = jnp.where(inside, hp_in, rho * jnp.maximum(ax, th) ** (rho - 1))
            off = K1 * h + K2 * sig(e, alpha)
            rate = (K1 * hp + alpha * K2 * sig(ax, alpha - 1)) * edot
            s = edot + off
            sw = K3 * sig(s, b1) + K4 * s * jnp.abs(s) + K5 * s + K6 * jnp.sign(s)
            return rate, off, sw

    def field(x):
        q1, q2, w1, w2 = x[0], x[1], x[2], x[3]
        c2, s2 = jnp.cos(q2), jnp.sin(q2)
        c1, c12 = jnp.cos(q1), jnp.cos(q1 + q2)
        m11, m12, m22 = L1 + L2 + 2 * L3 * c2, L2 + L3 * c2, L2
        C11, C12, C21 = -L3 * w2 * s2, -L3 * (w1 + w2) * s2, L3 * w1 * s2
        G1, G2 = L4 * grav * c1 + L5 * grav * c12, L5 * grav * c12
        if p.law == "nsft":
            rate, off, sw = accel(qr - x[:2], -x[2:])
            u1 = m11 * rate[0] + m12 * rate[1] + C11 * off[0] + C12 * off[1] + G1 + sw[0]
            u2 = m12 * rate[0] + m22 * rate[1] + C21 * off[0] + G2 + sw[1]
        else:
            r, beta = int(p.gains["p"]) / int(p.gains["q"]), float(p.gains["beta"])
            K = [float(k) for k in p.gains["K"]]
            s = x[:2] - qr + sig(x[2:], r) / beta
            a = -beta / r * sig(x[2:], 2 - r) - jnp.asarray(K) * jnp.sign(s)
            u1 = m11 * a[0] + m12 * a[1] + C11 * w1 + C12 * w2 + G1
            u2 = m12 * a[0] + m22 * a[1] + C21 * w1 + G2
        u1, u2 = jnp.clip(u1, -lim, lim), jnp.clip(u2, -lim, lim)
        b1_, b2_ = u1 - C11 * w1 - C12 * w2 - G1, u2 - C21 * w1 - G2
        det = m11 * m22 - m12 * m12
        return jnp.stack([w1, w2, (m22 * b1_ - m12 * b2_) / det, (m11 * b2_ - m12 * b1_) / det])

    h, every = p.dt, p.every

    def step(x, _):
        k1 = field(x)
        k2 = field(x + h / 2 * k1)
        k3 = field(x + h / 2 * k2)
        k4 = field(x + h * k3)
        return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), None

    def outer(x, _):
        x, _ = jax.lax.scan(step, x, None, length=every)
        return x, x[:2]

    @jax.jit
    def run(x0):
        _, qs = jax.lax.scan(outer, x0, None, length=p.n_steps // every)
        return jnp.concatenate([x0[None, :2], qs])

    x0 = jnp.asarray(p.x0)
    go = lambda: np.asarray(jax.block_until_ready(run(x0)))  # noqa: E731
    return (go, run) if with_jit else go


def profile_ours(p: Problem, repeat: int) -> dict[str, float]:
    """Where one trial's time goes: our loop with the logging changed, with the law
    replaced by zero torque (the plant, the actuator and the loop), the controller's law
    alone in a bare scan, our RK4 step in a bare scan (no checks, freeze or logging), and
    the kernel count of the compiled step."""
    import jax
    import jax.numpy as jnp

    from fixedtime.scenarios.registry import prepare
    from fixedtime.sim.loop import _continuous_step, _evaluate, initial_state, simulate

    out: dict[str, float] = {}

    def ours(controller: str, output_dt: float) -> float:
        over = {"t_final": p.t_final, "output_dt": output_dt}
        _, _, _, e = prepare(SCENARIO, controller, over)
        fn = lambda: jax.block_until_ready(simulate(e.loop, e.x0, e.config).signals["q"])  # noqa: E731
        fn()
        return timed(fn, repeat)[0]

    out["loop, log every 10 ms"] = ours(p.law, 0.01)
    out["loop, log every 1 ms (scenario default)"] = ours(p.law, 1e-3)
    out["loop, log once (t_final)"] = ours(p.law, p.t_final)
    out["passive controller (plant + loop), log every 10 ms"] = ours("passive", 0.01)

    exp = ours_experiment(p)
    loop, cfg = exp.loop, exp.config
    n = p.n_steps
    state0 = initial_state(loop, exp.x0)

    @jax.jit
    def law_only(state):  # 4 law evaluations a step, state nudged so nothing is hoisted
        def body(x, k):
            t = k * cfg.dt
            _, _, ua, _, _ = _evaluate(loop, t, x, (), ())
            return x.at[2:].add(1e-12 * ua), None

        return jax.lax.scan(body, state[0], jnp.arange(4 * n))[0]

    @jax.jit
    def bare_steps(state):  # the step counter carried
        def body(c, _):
            s, k = c
            t = k * cfg.dt
            return (_continuous_step(loop, cfg, t, t + cfg.dt, s)[0], k + 1), None

        return jax.lax.scan(body, (state, jnp.asarray(0)), None, length=n)[0][0]

    @jax.jit
    def bare_steps_xs(state):  # the step index scanned over, as loop.py's inner scan does
        def body(s, k):
            t = k * cfg.dt
            return _continuous_step(loop, cfg, t, t + cfg.dt, s)[0], None

        return jax.lax.scan(body, state, jnp.arange(n))[0]

    for name, fn in (
        ("law alone (controller + actuator, 4 per step), bare scan", law_only),
        ("our RK4 step in a bare scan (no checks, no log)", bare_steps),
        ("  same, scanning over arange(20000) for the step index", bare_steps_xs),
    ):
        jax.block_until_ready(fn(state0))
        out[name] = timed(lambda fn=fn: jax.block_until_ready(fn(state0)), repeat)[0]
    scalar, run_scalar = jax_scalar_loop(p, with_jit=True)
    out["the same equations in jax.numpy, scalar style, bare scan"] = timed(_warm(scalar), repeat)[
        0
    ]
    # kernels of one compiled RK4 step (thunks XLA's CPU runtime dispatches per step)
    for name, hlo in (
        ("ours", bare_steps.lower(state0).compile().as_text()),
        ("scalar style", run_scalar.lower(jnp.asarray(p.x0)).compile().as_text()),
    ):
        for op, n_op in _count_kernels(hlo).items():
            out[f"kernels per step, {name}: {op}"] = float(n_op)
    return out


def _warm(fn):
    fn()
    return fn


def _count_kernels(hlo: str) -> dict[str, int]:
    """Ops of the innermost while body of compiled HLO text that run as their own kernel
    (thunk) each iteration: fusions, dots and the rest (tuple plumbing not counted)."""
    import re

    blocks = {m.group(1): m.start() for m in re.finditer(r"^%([\w.\-]+) \(", hlo, re.M)}
    bodies = re.findall(r"body=%([\w.\-]+)", hlo)
    if not bodies:
        return {}
    start = blocks[bodies[-1]]
    text = hlo[start : hlo.index("\n}", start)]
    counts: dict[str, int] = {}
    for line in text.splitlines()[1:]:
        m = re.search(r"\s([a-z][\w-]*)\(", line.split("=", 1)[-1])
        if m and m.group(1) not in ("parameter", "get-tuple-element", "tuple", "constant"):
            counts[m.group(1)] = counts.get(m.group(1), 0) + 1
    return counts


# ------------------------------------------------------------------------------ timing
def load() -> float:
    return round(os.getloadavg()[0], 2)


def timed(fn, repeat: int) -> tuple[float, float, object]:
    """(best wall seconds, 1-min load before the first run, last result)."""
    ld, best, res = load(), math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = fn()
        best = min(best, time.perf_counter() - t0)
    return best, ld, res


def check(name: str, q: np.ndarray, ref: np.ndarray, tol, failures: list) -> float:
    """max |q - ref| (per trial when batched) against tol (a number, or one per trial)."""
    q = np.asarray(q)
    if q.shape != ref.shape:
        failures.append(f"{name}: q has shape {q.shape}, ours {ref.shape}")
        return math.inf
    err = np.max(np.abs(q - ref), axis=(-2, -1))
    bad = ~(err <= tol)
    if err.ndim:  # a batch: all within tol, at most MAX_FLIPS of them beyond 1e-8
        flips = int(np.sum(err > FIXED_STEP_TOL))
        check.flips[name] = flips
        if flips > MAX_FLIPS * err.size:
            failures.append(f"{name}: {flips} of {err.size} trials beyond {FIXED_STEP_TOL:g}")
    if np.any(bad):
        worst = int(np.argmax(np.where(bad, err - tol, -np.inf))) if err.ndim else 0
        e, t = np.ravel(err)[worst], np.ravel(np.broadcast_to(tol, err.shape))[worst]
        where = f" (trial {worst}, {int(np.sum(bad))} trials)" if err.ndim else ""
        failures.append(f"{name}: max |q - q_ours| = {e:.3g} rad > {t:.3g}{where}")
    return float(np.max(err))


check.flips = {}  # batch name -> trials beyond 1e-8 (within CHATTER_BOUND)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=1000)
    ap.add_argument("--laws", default="tsm,nsft")
    ap.add_argument("--t-final", type=float, default=20.0)
    ap.add_argument("--output-dt", type=float, default=0.01)
    ap.add_argument("--repeat", type=int, default=5, help="runs of the fast paths (best)")
    ap.add_argument("--rk45-budget", type=float, default=60.0, help="wall s for RK45, 0: skip")
    ap.add_argument("--skip-slow", action="store_true", help="no pure-Python peers")
    ap.add_argument("--profile", action="store_true", help="only: where our loop's time goes")
    from benchrecord import Record, add_results_option  # a sibling: the tests load this alone

    add_results_option(ap)
    args = ap.parse_args()
    if args.profile:
        return run_profile(args)
    rec = Record("peers", "Head to head: the arm loop in other tools (`benchmarks/bench_peers.py`)")

    import jax

    import fixedtime  # noqa: F401  (host devices, x64)

    missing = {
        pkg: f"{pkg} is not installed (make bench installs the bench extra)"
        for pkg in ("control", "opensmc", "numba")
        if not have(pkg)
    }
    kernels = numba_kernels() if "numba" not in missing else None
    for mod in ("scipy.integrate", "control", "opensmc.simulator", "opensmc.core"):
        if mod.split(".")[0] not in missing:
            importlib.import_module(mod)  # import time stays out of the timings
    rows: list[tuple] = []  # (law, implementation, s/trajectory, load, max|dq|, tol, note)
    failures: list[str] = []
    times: dict[str, dict[str, float]] = {}
    notes: dict[str, dict] = {}
    labels: dict[tuple[str, str], tuple[str, float, str]] = {}
    for law in args.laws.split(","):
        p = problem(law, args.t_final, args.output_dt)
        T = times.setdefault(law, {})

        def row(name, key, fn, repeat, ref, tol, per=1, _T=T, _law=law):
            sec, ld, q = timed(fn, repeat)
            n_bad = len(failures)
            err = check(f"{_law}/{name}", q, ref, tol, failures)
            ok = len(failures) == n_bad
            flips = check.flips.get(f"{_law}/{name}")
            note = "" if flips is None else f"{flips} trials beyond 1e-8 rad (chatter flips)"
            rows.append((_law, name, sec / per, ld, err, float(np.max(tol)), ok, note))
            _T[key] = sec / per
            labels[(_law, key)] = (name, err, note)
            return q

        # ours first: the reference trajectories, compiled outside the timing
        go, go_s = run_ours(p), run_ours(p, sampled=True)
        q_ours, q_ours_s = go(), go_s()
        # fixed-step tolerance: 1e-8 rad, or twice what one ulp of q(0) moves our own q(t)
        spread, spread_s = ulp_spread(go, p.x0, q_ours), ulp_spread(go_s, p.x0, q_ours_s)
        tol = CHATTER_BOUND if spread > FIXED_STEP_TOL else FIXED_STEP_TOL
        tol_s = CHATTER_BOUND if spread_s > FIXED_STEP_TOL else FIXED_STEP_TOL
        notes.setdefault(law, {}).update(
            {"ulp_spread_rad": float(spread), "ulp_spread_u_held_rad": float(spread_s)}
        )
        row("fixedtime simulate (lax.scan)", "ours", go, args.repeat, q_ours, 0.0)
        row("fixedtime simulate, u held a step", "ours_sampled", go_s, args.repeat, q_ours_s, 0.0)
        if kernels is not None:
            run_numba(p, kernels)  # compile
            row(
                "numba @njit loop",
                "numba",
                partial(run_numba, p, kernels),
                args.repeat,
                q_ours,
                tol,
            )
        if not args.skip_slow:
            row("NumPy step loop (RK4)", "numpy", partial(run_numpy, p), 1, q_ours, tol)
            row(
                "SciPy solve_ivp, RK4 OdeSolver (fixed dt)",
                "scipy",
                partial(run_scipy, p),
                1,
                q_ours,
                tol,
            )
            if "control" not in missing:
                row(
                    "python-control nlsys (dt), RK4 update",
                    "python_control",
                    partial(run_python_control, p),
                    1,
                    q_ours,
                    tol,
                )
            if "opensmc" not in missing:
                row(
                    "OpenSMC Simulator (RK4, u held a step)",
                    "opensmc",
                    partial(run_opensmc, p),
                    1,
                    q_ours_s,
                    tol_s,
                )
            if args.rk45_budget > 0:
                name = "SciPy solve_ivp RK45, default rtol/atol"
                ld, t0 = load(), time.perf_counter()
                q, info = run_scipy_rk45(p, args.rk45_budget)
                sec = time.perf_counter() - t0
                if q is None:  # stalled: not a mismatch, no result to compare
                    note = f"stopped at t = {info['reached_s']:.3g} s after {sec:.0f} s"
                    rows.append((law, name, math.nan, ld, math.nan, math.nan, True, note))
                    notes.setdefault(law, {})["scipy_rk45"] = {**info, "wall_s": sec}
                else:
                    tol_a = RTOL * float(np.max(np.abs(q_ours))) + ATOL
                    n_bad = len(failures)
                    err = check(f"{law}/{name}", q, q_ours, tol_a, failures)
                    ok = len(failures) == n_bad
                    rows.append((law, name, sec, ld, err, tol_a, ok, f"nfev {info['nfev']}"))
                    T["scipy_rk45"] = sec
        if args.trials > 1:
            go_b, x0s, Ls = ours_batch(p, args.trials)
            t0 = time.perf_counter()
            q_b = go_b()  # compile and first run
            T["ours_batch_first_call_s"] = time.perf_counter() - t0
            row(
                f"fixedtime simulate_batch, {args.trials} trials",
                "ours_batch",
                go_b,
                1,
                q_b,
                0.0,
                per=args.trials,
            )
            if kernels is not None:
                run_numba_batch(p, kernels, x0s[:2], Ls[:2])  # compile
                row(
                    f"numba prange, {args.trials} trials",
                    "numba_batch",
                    partial(run_numba_batch, p, kernels, x0s, Ls),
                    1,
                    q_b,
                    CHATTER_BOUND,
                    per=args.trials,
                )

    # ----------------------------------------------------------------------- report
    print(
        f"{SCENARIO}, {args.t_final:g} s at dt = 1 ms (RK4), q logged every {args.output_dt:g} s;"
        f" {os.cpu_count()} cores, {jax.device_count()} XLA CPU device(s)"
    )
    for why in missing.values():
        print(f"  not run: {why}")
    head = f"{'law':<5} {'implementation':<44} {'ms/traj':>10} {'load':>6}"
    print(f"{head} {'max|dq| rad':>12} {'checked to':>10}")
    for law, name, sec, ld, err, tol, ok, note in rows:
        flag = "" if ok else "  MISMATCH"
        print(
            f"{law:<5} {name:<44} {sec * 1e3:10.2f} {ld:6.2f} {err:12.2e} {tol:10.1e}{flag}  {note}"
        )
    for law, n in notes.items():
        print(
            f"{law}: one ulp of q(0) moves our q(t) by "
            + ", ".join(
                f"{k[len('ulp_spread') : -len('_rad')].strip('_') or 'one trial'} {v:.2g}"
                for k, v in n.items()
                if k.startswith("ulp_spread")
            )
            + " rad"
        )
    ratios: dict[str, dict[str, float]] = {}
    for law, T in times.items():
        r = {
            f"ratio_vs_{k}": T["ours"] / T[k]
            for k in ("python_control", "scipy", "numpy")
            if k in T
        }
        if "scipy_rk45" in T:
            r["ratio_vs_scipy_rk45"] = T["ours"] / T["scipy_rk45"]
        if "opensmc" in T:  # like for like: both hold u over a step
            r["ratio_vs_opensmc"] = T["ours_sampled"] / T["opensmc"]
        if "numba" in T:
            r["ratio_vs_numba"] = T["ours"] / T["numba"]
        if "numba_batch" in T:
            r["ratio_vs_numba_batch"] = T["ours_batch"] / T["numba_batch"]
        ratios[law] = r
        print(f"{law}: " + ", ".join(f"{k} = {v:.3g}" for k, v in r.items()))
    print("ratio = our time / theirs per trajectory: < 1 is faster; 0.01 is 100x faster")
    for f in failures:
        print("MISMATCH", f)
    record = {
        "bench": "peers",
        "scenario": SCENARIO,
        "t_final": args.t_final,
        "dt": 1e-3,
        "output_dt": args.output_dt,
        "trials": args.trials,
        "seconds_per_trajectory": times,
        "ratios": ratios,
        "ratio_is": "ours / peer, seconds per trajectory",
        "notes": notes,
        "load_per_row": {f"{r[0]}/{r[1]}": r[3] for r in rows},
        "loadavg_end": os.getloadavg(),
        "cores": os.cpu_count(),
        "xla_devices": jax.device_count(),
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "machine": f"{platform.node()} {platform.machine()} {_cpu_model()}",
        "python": platform.python_version(),
        "versions": _versions(),
        "not_run": missing,
        "mismatches": failures,
        "batch_trials_beyond_1e-8": check.flips,
        "check_rule": {
            "fixed_step_rad": FIXED_STEP_TOL,
            "chatter_bound_rad": CHATTER_BOUND,
            "max_flip_fraction": MAX_FLIPS,
        },
    }
    add_figures(rec, times, labels)
    rec.write(args.results, record)
    print(json.dumps(record))
    return 1 if failures else 0


OURS = {"numba_batch": "ours_batch", "opensmc": "ours_sampled"}


def add_figures(rec, times: dict, labels: dict) -> None:
    """ms a trajectory per law and implementation; each peer beside ours (peer / ours: how
    many times our time it takes), OpenSMC beside ours with u held a step as it holds it."""
    for law, T in times.items():
        for key, sec in T.items():
            if key == "ours_batch_first_call_s":
                rec.figure(f"{law}/{key}", "fixedtime simulate_batch, first call (compile)",
                           sec, "s", table=law)  # fmt: skip
                continue
            name, err, note = labels.get((law, key), (key, math.nan, ""))
            vs = None if key.startswith("ours") else f"{law}/{OURS.get(key, 'ours')}"
            text = note or (f"max abs(q - ours) {err:.2g} rad" if np.isfinite(err) else "")
            rec.figure(f"{law}/{key}", name, sec * 1e3, "ms", table=law, vs=vs, note=text)


def run_profile(args) -> int:
    import jax

    import fixedtime  # noqa: F401

    res = {}
    for law in args.laws.split(","):
        p = problem(law, args.t_final, args.output_dt)
        ld = load()
        res[law] = {**profile_ours(p, args.repeat), "load_before": ld}
        q_scalar, q = jax_scalar_loop(p)(), run_ours(p)()
        res[law]["max |dq| rad, scalar style vs ours"] = float(np.max(np.abs(q_scalar - q)))
        print(f"{law}: where one trial's {args.t_final:g} s go (load {ld})")
        for k, v in res[law].items():
            unit = "" if k.startswith(("kernels", "load", "max")) else " ms"
            val = f"{v:10.3g}" if unit == "" else f"{v * 1e3:10.2f}"
            print(f"  {k:<62} {val}{unit}")
    print(
        json.dumps(
            {
                "bench": "peers-profile",
                "profile_s": res,
                "cores": os.cpu_count(),
                "xla_devices": jax.device_count(),
                "loadavg_end": os.getloadavg(),
                "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            }
        )
    )
    return 0


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for pkg in ("jax", "numpy", "scipy", "numba", "control", "opensmc"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            pass
    return out


if __name__ == "__main__":
    sys.exit(main())
