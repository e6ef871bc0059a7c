"""The shared base of the theorems' fixed-time stable systems and their settling-time bounds.

Each system is a frozen :func:`~fixedtime.core.pytree.pytree_dataclass` subclass of
:class:`FixedTimeSystem` holding the paper's parameters (field names are the paper's
symbols in ASCII), with

* ``rhs(x)``: the scalar vector field in ``jax.numpy`` (element-wise, piecewise laws via
  ``jnp.where`` / ``jnp.sign``, never Python ``if`` on values);
* ``bound()``: the theorem's settling-time bound as a float (docstring names the
  equation);
* ``target``: the level the state must reach; 0 for exact fixed-time systems, the
  residual radius for practical ones (a settling time is the first time ``|x|`` reaches
  ``target``);
* class metadata ``name``, ``paper``, ``equation``, ``keys``, ``state`` (``"odd"``: an odd
  vector field, any real ``x0``, settling depends on ``|x0|`` only; ``"lyapunov"``: the
  state is a Lyapunov function value ``V >= 0``, initial states must be positive) and
  ``kinks`` (values of ``|x|`` where the field is not smooth; quadrature splits there).

This module holds that base, the parameter checks and closed forms the papers share,
:class:`InvariantRay` (an n-dim system's radial motion) and the registry by name
(:data:`SYSTEMS`, :func:`register`, :func:`make_system`) that ``fixedtime bound`` lists.
Every gap-filling decision (garbled equations, missing defaults) is listed in
``docs/assumptions.md (fixed_time)``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar, TypeVar

import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from fixedtime.core import validate as v
from fixedtime.core.pytree import pytree_dataclass, static_field


# --------------------------------------------------------------------------- closed forms
def one_minus_log1p_over(u: float) -> float:
    """1 - ln(1 + u) / u, accurate also for small u (series)."""
    if u < 1e-4:
        return u / 2 - u * u / 3 + u**3 / 4
    return 1.0 - math.log1p(u) / u


def vector_norm(x: ArrayLike) -> Array:
    """Euclidean norm over the last axis, kept as a trailing axis of length 1."""
    x = jnp.asarray(x)
    return jnp.sqrt(jnp.sum(x * x, axis=-1, keepdims=True))


def lemma1_factor(n: int, w: float) -> float:
    """Lemma 1, eq. (2), v_j >= 0: sum v_j^w >= n^{1-w} (sum v_j)^w for w > 1, and
    sum v_j^w >= (sum v_j)^w (factor 1) for 0 < w <= 1. Returns the factor."""
    return float(n) ** (1.0 - w) if w > 1 else 1.0


def hyp2f1_1_a_ap1(a: float, z: float) -> float:
    """2F1(1, a; a + 1; -z) for 0 < a < 1, z >= 0 (closed form of the FTSS2 supremum).

    z <= 2: Pfaff transform (1+z)^{-1} 2F1(1, 1; a+1; z/(1+z)), a series of ratio <= 2/3.
    z > 2: a [pi z^{-a} / sin(pi a) - sum_k (-1)^k z^{-k-1} / (k + 1 - a)], from
    a int_0^1 t^{a-1} / (1 + z t) dt = a (int_0^inf - int_1^inf), ratio <= 1/2.
    """
    if z <= 2.0:
        y = z / (1.0 + z)
        term, total, k = 1.0, 1.0, 0
        while abs(term) > 1e-17 * abs(total) and k < 10_000:
            k += 1
            term *= k / (a + k) * y
            total += term
        return total / (1.0 + z)
    total, k, term = 0.0, 0, 1.0
    while abs(term) > 1e-17 and k < 10_000:
        term = (-1.0) ** k * z ** (-k - 1) / (k + 1 - a)
        total += term
        k += 1
    return a * (math.pi * z ** (-a) / math.sin(math.pi * a) - total)


# --------------------------------------------------------------------------- base
class FixedTimeSystem:
    """Behaviour shared by the systems below (no state; metadata are class attributes)."""

    name: ClassVar[str] = ""
    paper: ClassVar[str] = ""
    equation: ClassVar[str] = ""
    keys: ClassVar[tuple[str, ...]] = ()
    state: ClassVar[str] = "odd"
    kinks: ClassVar[tuple[float, ...]] = ()

    @property
    def target(self) -> float:
        """Level that counts as settled (0: exact fixed-time convergence)."""
        return 0.0

    @property
    def dim(self) -> int:
        """Dimension of the state the bound is about (1: the scalar field ``rhs``)."""
        return 1

    def rhs(self, x: ArrayLike) -> Array:  # pragma: no cover - overridden
        raise NotImplementedError

    def field(self, x: ArrayLike, switch: ArrayLike | None = None) -> Array:
        """The ``dim``-dimensional vector field on the last axis of ``x`` (systems with
        ``dim > 1``); ``switch`` overrides sgn(||x|| - 1) where exponents switch on a norm."""
        raise NotImplementedError(f"{self.name} has no vector form")

    def bound(self) -> float:  # pragma: no cover - overridden
        raise NotImplementedError

    def corrected_bound(self) -> float | None:
        """Our corrected bound where the printed one fails (None: none needed)."""
        return None

    def params(self) -> dict[str, Any]:
        """The parameters as a plain dict (JSON-friendly)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}  # type: ignore[arg-type]

    def _check_types(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            val = getattr(self, f.name)
            if isinstance(f.default, str):
                v.require(isinstance(val, str), f.name, f"be a string (got {val!r})", self.name)
            else:
                ok = not isinstance(val, (str, bool, type(None)))
                v.require(ok, f.name, f"be a real number (got {val!r})", self.name)


def check_odd_exponents(src: str, **kw: Any) -> None:
    """Refuse any keyword value that is not a positive odd integer (``src`` names the rule)."""
    for k, val in kw.items():
        v.odd_positive_integer(k, val, src)


def check_dim(n: Any, src: str) -> None:
    """Refuse a dimension ``n`` that is not a positive integer (``src`` names the rule)."""
    ok = not isinstance(n, bool) and float(n).is_integer() and n >= 1
    v.require(ok, "n", f"be a positive integer (got {n})", src)


@pytree_dataclass
class InvariantRay(FixedTimeSystem):
    """The radial motion r = ||x|| of an n-dim system (``dim > 1``, field odd in every
    component and symmetric under permutations, as eq. 38 and 42) along the invariant ray
    x = r d, d = (1, ..., 1, 0, ..., 0)/sqrt(k) with k equal nonzero components:
    r' = d . field(r d). Its settling time is the n-dim one from x0 = r0 d, exactly (scalar
    quadrature, no simulation)."""

    system: Any = None  # a FixedTimeSystem with dim > 1 and field()
    k: int = static_field(default=1)  # number of equal nonzero components, 1..dim

    name: ClassVar[str] = "invariant-ray"
    equation: ClassVar[str] = "radial speed of an n-dim field on a k-equal-components ray"
    kinks: ClassVar[tuple[float, ...]] = (1.0,)

    def direction(self) -> Array:
        n = self.system.dim
        return jnp.where(jnp.arange(n) < self.k, 1.0 / math.sqrt(self.k), 0.0)

    def rhs(self, x: ArrayLike) -> Array:
        r = jnp.asarray(x)
        d = self.direction()
        return jnp.sum(self.system.field(r[..., None] * d) * d, axis=-1)

    def bound(self) -> float:
        return float(self.system.bound())


S = TypeVar("S", bound=FixedTimeSystem)

SYSTEMS: dict[str, type] = {}


def register(cls: type[S]) -> type[S]:
    """Class decorator: add a system to :data:`SYSTEMS` under ``cls.name`` (the names of
    ``fixedtime bound``); a name registered twice is refused."""
    if cls.name in SYSTEMS:
        raise ValueError(f"system name {cls.name!r} is registered twice")
    SYSTEMS[cls.name] = cls
    return cls


def make_system(name: str, **params: Any) -> FixedTimeSystem:
    """Build a registered system by name; unknown names are refused with the choices."""
    if name not in SYSTEMS:
        raise KeyError(f"unknown system {name!r}; valid: {', '.join(SYSTEMS)}")
    return SYSTEMS[name](**params)
