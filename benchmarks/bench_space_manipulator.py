"""Time one 20 s trial of the free-floating space manipulator at dt = 1 ms (RK4).

Ours: the plant block under ``jax.lax.scan`` (``fixedtime.sim.integrators.integrate``),
jitted, timed after compilation, with the fast path (composite rigid bodies + Newton-Euler,
the default) and the reference path (Jacobian Schur complement + automatic
differentiation, ``SpaceManipulator(method="reference")``); a batch of trials under
``jax.vmap`` (per-trial time); and ``dynamics_terms`` alone per call. Baseline:
Pinocchio's ``aba`` on the 13-DoF free-flyer model of the same bodies, RK4 from a Python
loop. Same smooth torque, zero momentum. Wall-clock and process CPU times are printed
with the load average, since the machine is often shared.

Run: ``python benchmarks/bench_space_manipulator.py [--t-end 20] [--repeat 3]
[--batch 16] [--skip-reference] [--results DIR]``. Writes
benchmarks/results/space-manipulator.json (see benchrecord.py).
"""

from __future__ import annotations

import argparse
import os
import time

import jax
import jax.numpy as jnp
import numpy as np
from benchrecord import Record, add_results_option

import fixedtime  # noqa: F401  (float64)
from fixedtime.plants import space_manipulator as sm
from fixedtime.sim.integrators import integrate

DT = 1e-3
Q0 = np.array([0.3, -0.4, 0.5, 0.8, -0.6, 0.7, -0.2])


def torque(t, xp=jnp):
    k = xp.arange(1, 8)
    return 0.5 * xp.sin(0.7 * k * t + 0.3 * k) + 0.2


def _load() -> str:
    return "load {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def _timed(fn, *args) -> tuple[float, float, object]:
    t0, c0 = time.perf_counter(), time.process_time()
    out = jax.block_until_ready(fn(*args))
    return time.perf_counter() - t0, time.process_time() - c0, out


def ours(t_end: float, repeat: int, method: str, batch: int = 0) -> dict:
    """Compile time, best wall / CPU time of one call after compilation, final state."""
    plant = sm.SpaceManipulator(method=method)
    n = int(round(t_end / DT))
    d = jnp.zeros(7)
    f = lambda t, x: plant.dynamics(t, x, torque(t), d)
    trial = lambda x0: integrate(f, x0, 0.0, DT, n)[1][-1]
    x0 = sm.initial_state(Q0)
    if batch:
        trial = jax.vmap(trial)
        q0s = Q0 + 0.05 * np.random.default_rng(0).normal(size=(batch, 7))
        x0 = jax.vmap(sm.initial_state)(jnp.asarray(q0s))
    t0 = time.perf_counter()
    run = jax.jit(trial).lower(x0).compile()
    compile_s = time.perf_counter() - t0
    first, _, xf = _timed(run, x0)
    wall, cpu = np.inf, np.inf
    for _ in range(repeat):
        w, c, xf = _timed(run, x0)
        wall, cpu = min(wall, w), min(cpu, c)
    per = max(batch, 1)
    return {"compile": compile_s, "first": first, "wall": wall / per, "cpu": cpu / per, "xf": xf}


def per_call(method: str, n: int = 4000) -> float:
    """Wall time of one ``dynamics_terms`` (H, C qdot) call inside a scan, microseconds."""
    terms = sm.dynamics_terms if method == "fast" else sm.reference_dynamics_terms
    p = sm.SpaceManipulatorParams()

    def body(c, _):
        q, qd = c
        H, b = terms(p, q, qd)
        eps = 1e-12 * (jnp.sum(H) + jnp.sum(b))
        return (q + 1e-4 + eps, qd - eps), None

    run = jax.jit(lambda q, qd: jax.lax.scan(body, (q, qd), None, length=n)[0])
    args = (jnp.asarray(Q0), 0.1 * jnp.ones(7))
    jax.block_until_ready(run(*args))
    return min(_timed(run, *args)[0] for _ in range(3)) / n * 1e6


def pinocchio_trial(t_end: float) -> tuple[float, float, np.ndarray]:
    import pinocchio as pin

    p = sm.SpaceManipulatorParams()

    def tensor(i6):
        a, b, c, d, e, f = i6
        return np.array([[a, d, e], [d, b, f], [e, f, c]])

    model = pin.Model()
    model.gravity.setZero()
    jid = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    model.appendBodyToJoint(
        jid, pin.Inertia(p.masses[0], np.zeros(3), tensor(p.inertias[0])), pin.SE3.Identity()
    )
    placement = np.asarray(p.b[0])
    for i in range(7):
        joint = pin.JointModelRevoluteUnaligned(np.asarray(p.axes[i], dtype=float))
        jid = model.addJoint(jid, joint, pin.SE3(np.eye(3), placement), f"joint_{i + 1}")
        inertia = pin.Inertia(p.masses[i + 1], np.asarray(p.a[i]), tensor(p.inertias[i + 1]))
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        placement = np.asarray(p.a[i]) + np.asarray(p.b[i + 1])
    data = model.createData()
    zeros6 = np.zeros(6)

    def deriv(t, s):
        qp, v = s[:14].copy(), s[14:]
        qp[3:7] /= np.linalg.norm(qp[3:7])
        x, y, z, w = qp[3:7]
        R = pin.Quaternion(w, x, y, z).toRotationMatrix()
        a = pin.aba(model, data, qp, v, np.concatenate([zeros6, torque(t, np)]))
        om = v[3:6]
        vec = np.array([x, y, z])
        dquat = 0.5 * np.concatenate([w * om + np.cross(vec, om), [-vec @ om]])
        return np.concatenate([R @ v[:3], dquat, v[6:], a])

    s = np.concatenate([[0, 0, 0, 0, 0, 0, 1.0], Q0, np.zeros(13)])
    n = int(round(t_end / DT))
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(n):
        t = k * DT
        k1 = deriv(t, s)
        k2 = deriv(t + DT / 2, s + DT / 2 * k1)
        k3 = deriv(t + DT / 2, s + DT / 2 * k2)
        k4 = deriv(t + DT, s + DT * k3)
        s = s + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return time.perf_counter() - t0, time.process_time() - c0, s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--t-end", type=float, default=20.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--batch", type=int, default=16, help="trials under vmap (0: skip)")
    ap.add_argument("--skip-reference", action="store_true", help="skip the slow AD path")
    add_results_option(ap)
    args = ap.parse_args()
    rec = Record(
        "space-manipulator",
        "Space manipulator, 20 s at 1 kHz RK4 (`benchmarks/bench_space_manipulator.py`)",
    )
    n = int(round(args.t_end / DT))
    print(f"space manipulator, {args.t_end:g} s at dt = {DT:g} s ({n} RK4 steps)")
    print(f"  start: {_load()} on {os.cpu_count()} CPUs")
    fast = ours(args.t_end, args.repeat, "fast")
    ref = None if args.skip_reference else ours(args.t_end, 1, "reference")
    vm = ours(args.t_end, 1, "fast", args.batch) if args.batch else None
    t_pin, c_pin, s_pin = pinocchio_trial(args.t_end)
    calls = {m: per_call(m) for m in (("fast",) if ref is None else ("fast", "reference"))}
    row = "  {:<40s} {:>9s} {:>9s} {:>10s}"
    print(row.format("", "wall [s]", "CPU [s]", "compile [s]"))
    line = lambda name, r: print(
        row.format(name, f"{r['wall']:.3f}", f"{r['cpu']:.3f}", f"{r['compile']:.1f}")
    )
    line("fixedtime fast path (CRBA + RNEA)", fast)
    if ref is not None:
        line("fixedtime reference path (Schur + AD)", ref)
    if vm is not None:
        line(f"fixedtime fast path, vmap {args.batch}, per trial", vm)
    print(row.format("Pinocchio aba, Python loop", f"{t_pin:.3f}", f"{c_pin:.3f}", "-"))
    print(f"  ratio Pinocchio / fast path:      {t_pin / fast['wall']:6.1f} (wall)")
    if ref is not None:
        print(f"  ratio reference / fast path:      {ref['wall'] / fast['wall']:6.1f} (wall)")
    for m, us in calls.items():
        print(f"  dynamics_terms per call ({m}): {us:8.2f} us (inside a scan)")
    xf = np.asarray(fast["xf"])
    print(f"  final joint angles vs Pinocchio: {np.abs(xf[:7] - s_pin[7:14]).max():.1e} rad")
    if ref is not None:
        print(f"  final state fast vs reference:   {np.abs(xf - np.asarray(ref['xf'])).max():.1e}")
    print(f"  target: one trial < 1 s -> {'met' if fast['wall'] < 1.0 else 'NOT met'}")
    print(f"  end: {_load()}")
    t = f"the plant alone under a smooth torque, {args.t_end:g} s at dt = {DT:g} s"
    rec.figure("fast_s", "fast path (composite rigid bodies + Newton-Euler), one trial",
               fast["wall"], "s", table=t, note="target < 1 s")  # fmt: skip
    rec.figure("fast_cpu_s", "fast path, process CPU time", fast["cpu"], "s", table=t)
    rec.figure("fast_compile_s", "fast path, compile", fast["compile"], "s", table=t)
    if ref is not None:
        rec.figure("reference_s", "reference path (Schur complement + autodiff C q')",
                   ref["wall"], "s", table=t, vs="fast_s")  # fmt: skip
        rec.figure("reference_cpu_s", "reference path, process CPU time", ref["cpu"], "s",
                   table=t, vs="fast_cpu_s")  # fmt: skip
    if vm is not None:
        rec.figure("batch_per_trial_s", f"fast path, {args.batch} trials under `vmap`, per "
                   "trial", vm["wall"], "s", table=t, vs="fast_s")  # fmt: skip
        rec.figure("batch_per_trial_cpu_s", "fast path under `vmap`, process CPU time a trial",
                   vm["cpu"], "s", table=t, vs="fast_cpu_s")  # fmt: skip
    rec.figure("pinocchio_s", "Pinocchio `aba` (13-DoF free flyer) from a Python loop", t_pin,
               "s", table=t, vs="fast_s")  # fmt: skip
    rec.figure("pinocchio_cpu_s", "Pinocchio, process CPU time", c_pin, "s", table=t,
               vs="fast_cpu_s")  # fmt: skip
    for m, us in calls.items():
        rec.figure(f"dynamics_terms_{m}_us", f"`dynamics_terms` ({m}) per call, in a scan", us,
                   "us", table=t)  # fmt: skip
    rec.figure("vs_pinocchio_rad", "final joint angles: max abs difference from Pinocchio",
               float(np.abs(xf[:7] - s_pin[7:14]).max()), "rad", table=t)  # fmt: skip
    rec.write(args.results, {"t_end": args.t_end, "repeat": args.repeat, "batch": args.batch})


if __name__ == "__main__":
    main()
