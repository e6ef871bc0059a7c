"""The UVMS dynamics in scalar form: the simulation's hot path (plants/uvms.py's model).

The vehicle moves in yaw only and both joint axes are parallel to z_B (plants/uvms.py), so
every link velocity lies in the x-y plane of {B} plus the heave w, and heave decouples:
M = blockdiag(M_planar (u, v, r, theta1', theta2'), m_w). Each link COM (and the end
effector) is the mount plus segments of length L at absolute angles phi_1 = theta1,
phi_2 = theta1 + theta2, so positions, Jacobians, their theta-derivatives and their time
derivatives are sums over segments of L (cos, sin) terms (:class:`Point`).

Everything here is written on scalars (Python lists of 0-d arrays): under ``vmap`` each
operation is one contiguous vector over the trials and XLA fuses the whole step into a few
kernels, where the 6 x 6 array forms of plants/uvms.py (kept as the reference: M, dM/dtheta,
C nu, J, J' nu; tested equal here to 1e-12) reduce short, non-minor axes. The same physics:

    p_a = sum_i m_i col_a,i . v_i + diag_a nu_a + rotational terms        (p = M nu)
    C nu = M' nu + [-r p_v, r p_u, 0, u p_v - v p_u, -dT/dtheta1, -dT/dtheta2]
    M' nu = sum_i m_i (col_a,i' . v_i + col_a,i . v_i')  (theta moving, nu held)
    dT/dtheta_j = sum_i m_i v_i . d v_i / d theta_j

with v_i = (u - r Y_i + Jx_i . theta', v + r X_i + Jy_i . theta') the planar velocity of
link COM i and col_a,i its columns (u: (1, 0), v: (0, 1), r: (-Y_i, X_i), theta_k: (Jx_ik,
Jy_ik)).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax.numpy as jnp
from jax import Array

from fixedtime.core.fusion import computed_once
from fixedtime.core.linalg import cholesky_solve

Scalars = list[Any]
PLANAR = (0, 1, 3, 4, 5)  # u, v, r, theta1', theta2' in nu


def _f(x: object) -> Array:
    return jnp.asarray(x, dtype=jnp.float64)


class Point(NamedTuple):
    """A point of the arm in {B} (x-y) with its theta-Jacobian, the Jacobian's
    theta-derivatives dJ[k][j] = d J[k] / d theta_j, and time derivatives at theta'."""

    X: Any
    Y: Any
    Jx: tuple  # (dX/dtheta1, dX/dtheta2)
    Jy: tuple
    dJx: tuple  # dJx[k][j]
    dJy: tuple
    Xd: Any  # X' = Jx . theta'
    Yd: Any
    Jxd: tuple  # Jx[k]'
    Jyd: tuple


def _point(mount: tuple, segs: tuple, cs: tuple, sn: tuple, phid: tuple) -> Point:
    """segs: ((L, s), ...) with s the absolute angle's index (0: theta1, 1: theta1 + theta2);
    joint k moves segment s when k <= s."""
    X = mount[0] + sum(L * cs[s] for L, s in segs)
    Y = mount[1] + sum(L * sn[s] for L, s in segs)

    def tail(k: int, term: Any) -> Any:
        return sum((term(L, s) for L, s in segs if s >= k), _f(0.0))

    Jx = tuple(tail(k, lambda L, s: -L * sn[s]) for k in (0, 1))
    Jy = tuple(tail(k, lambda L, s: L * cs[s]) for k in (0, 1))
    dJx = tuple(tuple(tail(max(k, j), lambda L, s: -L * cs[s]) for j in (0, 1)) for k in (0, 1))
    dJy = tuple(tuple(tail(max(k, j), lambda L, s: -L * sn[s]) for j in (0, 1)) for k in (0, 1))
    Xd = sum(-L * sn[s] * phid[s] for L, s in segs)
    Yd = sum(L * cs[s] * phid[s] for L, s in segs)
    Jxd = tuple(tail(k, lambda L, s: -L * cs[s] * phid[s]) for k in (0, 1))
    Jyd = tuple(tail(k, lambda L, s: -L * sn[s] * phid[s]) for k in (0, 1))
    return Point(X, Y, Jx, Jy, dJx, dJy, Xd, Yd, Jxd, Jyd)


class Kin(NamedTuple):
    """Kinematics at one state: yaw cos/sin, the two link COMs and the end effector."""

    cpsi: Any
    spsi: Any
    links: tuple[Point, Point]
    ee: Point
    mount_z: Any


def kinematics(p: Any, q: Array, nu: Array) -> Kin:
    l1, l2 = _f(p.link_lengths[0]), _f(p.link_lengths[1])
    a1, a2 = _f(p.link_com[0]), _f(p.link_com[1])
    m = (_f(p.mount[0]), _f(p.mount[1]))
    th1, th12 = q[4], q[4] + q[5]
    c1, c12, s1, s12, cpsi, spsi = computed_once(
        jnp.cos(th1), jnp.cos(th12), jnp.sin(th1), jnp.sin(th12), jnp.cos(q[3]), jnp.sin(q[3])
    )
    cs, sn = (c1, c12), (s1, s12)
    phid = (nu[4], nu[4] + nu[5])
    pc1 = _point(m, ((a1, 0),), cs, sn, phid)
    pc2 = _point(m, ((l1, 0), (a2, 1)), cs, sn, phid)
    ee = _point(m, ((l1, 0), (l2, 1)), cs, sn, phid)
    return Kin(cpsi, spsi, (pc1, pc2), ee, _f(p.mount[2]))


def _columns(pt: Point) -> tuple:
    """Planar columns (x, y) of link velocity v_i = L_i nu, in PLANAR order."""
    one, zero = _f(1.0), _f(0.0)
    return ((one, zero), (zero, one), (-pt.Y, pt.X), (pt.Jx[0], pt.Jy[0]), (pt.Jx[1], pt.Jy[1]))


def _inertias(p: Any) -> tuple[Any, Any, Any, Any]:
    """(I1, I2) on the absolute link rates and the joint-rate added inertias (A4, A5)."""
    A = p.added_mass
    I1, I2 = _f(p.I_links[0]), _f(p.I_links[1])
    if p.link_added_inertia == "link":
        return I1 + _f(A[4]), I2 + _f(A[5]), _f(0.0), _f(0.0)
    return I1, I2, _f(A[4]), _f(A[5])


def _diag(p: Any) -> tuple:
    """Vehicle (and joint added) diagonal in PLANAR order, and the heave mass."""
    A, mv = p.added_mass, _f(p.m_vehicle)
    _, _, j4, j5 = _inertias(p)
    heave = mv + _f(A[2]) + _f(p.m_links[0]) + _f(p.m_links[1])
    return (mv + _f(A[0]), mv + _f(A[1]), _f(p.I_vehicle) + _f(A[3]), j4, j5), heave


def _rot(a: int, b: int, I1: Any, I2: Any) -> Any:
    """Rotational inertia entry: link 1 spins at r + theta1', link 2 at r + theta1' + theta2'
    (PLANAR indices 2, 3, 4)."""
    w1, w2 = (2, 3), (2, 3, 4)
    return (I1 if a in w1 and b in w1 else 0.0) + (I2 if a in w2 and b in w2 else 0.0)


def mass_matrix(p: Any, kin: Kin) -> tuple[list[list[Any]], Any]:
    """(M_planar 5 x 5 as nested scalars, heave mass)."""
    diag, heave = _diag(p)
    I1, I2, _, _ = _inertias(p)
    cols = [_columns(pt) for pt in kin.links]
    ms = (_f(p.m_links[0]), _f(p.m_links[1]))
    M = [[None] * 5 for _ in range(5)]
    for a in range(5):
        for b in range(a, 5):
            v = sum(
                m * (c[a][0] * c[b][0] + c[a][1] * c[b][1]) for m, c in zip(ms, cols, strict=True)
            )
            v = v + _rot(a, b, I1, I2) + (diag[a] if a == b else 0.0)
            M[a][b] = M[b][a] = v
    return M, heave


def _planar(x: Any) -> list:
    return [x[i] for i in PLANAR]


def momentum(p: Any, kin: Kin, x: Any) -> list:
    """M x (6 scalars, nu order) without forming M."""
    diag, heave = _diag(p)
    I1, I2, _, _ = _inertias(p)
    xp = _planar(x)
    out = [d * xi for d, xi in zip(diag, xp, strict=True)]
    for m, pt in zip((_f(p.m_links[0]), _f(p.m_links[1])), kin.links, strict=True):
        cols = _columns(pt)
        vx = sum(c[0] * xi for c, xi in zip(cols, xp, strict=True))
        vy = sum(c[1] * xi for c, xi in zip(cols, xp, strict=True))
        for a in range(5):
            out[a] = out[a] + m * (cols[a][0] * vx + cols[a][1] * vy)
    w1, w2 = I1 * (xp[2] + xp[3]), I2 * (xp[2] + xp[3] + xp[4])
    out[2] = out[2] + w1 + w2
    out[3] = out[3] + w1 + w2
    out[4] = out[4] + w2
    return [out[0], out[1], heave * x[2], out[2], out[3], out[4]]


def coriolis(p: Any, kin: Kin, nu: Any) -> list:
    """C(nu) nu (6 scalars): Kirchhoff for the vehicle, Lagrange for the joints."""
    u, v, r, t1, t2 = _planar(nu)
    pm = momentum(p, kin, nu)
    dmv = [_f(0.0)] * 5  # M' nu in PLANAR order
    dT = [_f(0.0), _f(0.0)]
    for m, pt in zip((_f(p.m_links[0]), _f(p.m_links[1])), kin.links, strict=True):
        cols = _columns(pt)
        vx = u - r * pt.Y + pt.Jx[0] * t1 + pt.Jx[1] * t2
        vy = v + r * pt.X + pt.Jy[0] * t1 + pt.Jy[1] * t2
        vdx = -r * pt.Yd + pt.Jxd[0] * t1 + pt.Jxd[1] * t2  # v_i' at fixed nu
        vdy = r * pt.Xd + pt.Jyd[0] * t1 + pt.Jyd[1] * t2
        dcols = (
            (0.0, 0.0),
            (0.0, 0.0),
            (-pt.Yd, pt.Xd),
            (pt.Jxd[0], pt.Jyd[0]),
            (pt.Jxd[1], pt.Jyd[1]),
        )
        for a in range(5):
            dmv[a] = dmv[a] + m * (
                dcols[a][0] * vx + dcols[a][1] * vy + cols[a][0] * vdx + cols[a][1] * vdy
            )
        for j in (0, 1):
            gx = -r * pt.Jy[j] + pt.dJx[0][j] * t1 + pt.dJx[1][j] * t2
            gy = r * pt.Jx[j] + pt.dJy[0][j] * t1 + pt.dJy[1][j] * t2
            dT[j] = dT[j] + m * (vx * gx + vy * gy)
    c = [-r * pm[1], r * pm[0], _f(0.0), u * pm[1] - v * pm[0], -dT[0], -dT[1]]
    d = [dmv[0], dmv[1], _f(0.0), dmv[2], dmv[3], dmv[4]]
    return [a + b for a, b in zip(d, c, strict=True)]


def bias(p: Any, kin: Kin, q: Array, nu: Array) -> list:
    """b = C nu + D nu + g (6 scalars)."""
    lin, quad = p.linear_damping, p.quadratic_damping
    cn = coriolis(p, kin, nu)
    damp = [(_f(lin[i]) + _f(quad[i]) * jnp.abs(nu[i])) * nu[i] for i in range(4)]
    damp += [_f(p.joint_damping[0]) * nu[4], _f(p.joint_damping[1]) * nu[5]]
    out = [a + b for a, b in zip(cn, damp, strict=True)]
    out[2] = out[2] + _f(p.net_weight)
    return out


def solve(M: list[list[Any]], heave: Any, f: Any) -> list:
    """M^-1 f (6 scalars): unrolled Cholesky of the 5 x 5 planar block, heave by division."""
    x = cholesky_solve(M, _planar(f))
    return [x[0], x[1], f[2] / heave, x[2], x[3], x[4]]


def rotate(kin: Kin, x: Any, y: Any) -> tuple[Any, Any]:
    """R(psi) [x, y] (the x-y rows of the yaw rotation)."""
    return kin.cpsi * x - kin.spsi * y, kin.spsi * x + kin.cpsi * y


def jacobian_apply(kin: Kin, x: Any) -> list:
    """J x: [R (x_lin + x_r e_z x r_ee + J_arm x_theta), x_r, x_theta]."""
    ee = kin.ee
    bx = x[0] - x[3] * ee.Y + ee.Jx[0] * x[4] + ee.Jx[1] * x[5]
    by = x[1] + x[3] * ee.X + ee.Jy[0] * x[4] + ee.Jy[1] * x[5]
    ex, ey = rotate(kin, bx, by)
    return [ex, ey, x[2], x[3], x[4], x[5]]


def jacobian_inverse_apply(kin: Kin, x: Any) -> list:
    """J^-1 x: [R^T x_lin - x_r e_z x r_ee - J_arm x_theta, x_r, x_theta]."""
    ee = kin.ee
    bx = kin.cpsi * x[0] + kin.spsi * x[1]
    by = -kin.spsi * x[0] + kin.cpsi * x[1]
    bx = bx + x[3] * ee.Y - ee.Jx[0] * x[4] - ee.Jx[1] * x[5]
    by = by - x[3] * ee.X - ee.Jy[0] * x[4] - ee.Jy[1] * x[5]
    return [bx, by, x[2], x[3], x[4], x[5]]


def jacobian_dot_nu(kin: Kin, nu: Any) -> list:
    """J' nu: d/dt of R (w) at fixed nu, w = [u, v] + r e_z x r_ee + J_arm theta'."""
    ee = kin.ee
    u, v, r, t1, t2 = _planar(nu)
    wx = u - r * ee.Y + ee.Jx[0] * t1 + ee.Jx[1] * t2
    wy = v + r * ee.X + ee.Jy[0] * t1 + ee.Jy[1] * t2
    # w' at fixed nu, plus R' w = R (r e_z x w)
    wdx = -r * ee.Yd + ee.Jxd[0] * t1 + ee.Jxd[1] * t2 - r * wy
    wdy = r * ee.Xd + ee.Jyd[0] * t1 + ee.Jyd[1] * t2 + r * wx
    ex, ey = rotate(kin, wdx, wdy)
    zero = jnp.zeros_like(ex)
    return [ex, ey, zero, zero, zero, zero]


def end_effector(kin: Kin, q: Array) -> list:
    """eta = [p_v + R r_ee, psi, theta1, theta2]."""
    ex, ey = rotate(kin, kin.ee.X, kin.ee.Y)
    return [q[0] + ex, q[1] + ey, q[2] + kin.mount_z, q[3], q[4], q[5]]


def stack(xs: list) -> Array:
    return jnp.stack([jnp.asarray(x, dtype=jnp.float64) for x in xs])
