"""Fuzzy logic systems: singleton fuzzifier, product inference, centre-average defuzzifier.

Formation paper (Zhang, Ye, Liu, Sun, J. Franklin Inst. 2017; it claims *practical
finite-time* convergence, not fixed-time), eq. 41-47 and eq. 87. With M rules "IF x_1 is
A_1^l and ... and x_N is A_N^l THEN z is B^l" the output is (eq. 42, 44-45)::

    z = W xi(X),   xi_l(X) = prod_k mu_{A_k^l}(x_k) / sum_l prod_k mu_{A_k^l}(x_k)

with W (outputs x M) the rule consequents. Rule l uses the l-th fuzzy set on every input
(Sec. 4: seven sets, seven rules), so xi is (M,) whatever the number of inputs. The basis
is computed in log space (a softmax of sum_k log mu_l(x_k)): products of six memberships
reach 1e-80 without underflow, and a membership that is 0 in float64 (a far tail) stays
finite.

The seven memberships of eq. 87 (:class:`FuzzySets`): two sigmoid shoulders at +-pi/4
with slope 5, and five Gaussians centred at -1, -0.5, 0, 0.5, 1 of width 0.25. As printed
the seventh shoulder 1 / (1 + exp(5 (x - pi/4))) decreases like the first (notes G12);
``mu7="mirrored"`` gives the increasing 1 / (1 + exp(-5 (x - pi/4))).

The inputs (eq. 87's garbled "x_k = S_i^k / (|S_i| + 0.0001)", notes G11):
``input_mode="norm"``: x_k = S^k / (||S|| + eps) (direction cosines; the notes'
recommendation), ``"abs"``: x_k = S^k / (|S^k| + eps) (nearly sign(S^k)).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from fixedtime.core.pytree import pytree_dataclass, static_field
from fixedtime.core.validate import positive, require

__all__ = ["FUZZY_INPUTS", "MU7_FORMS", "FuzzySets", "FuzzySystem"]

_SRC = "formation paper, eq. 87"
FUZZY_INPUTS = ("norm", "abs")
MU7_FORMS = ("printed", "mirrored")


@pytree_dataclass
class FuzzySets:
    """The seven fuzzy sets of eq. 87 on one input: mu_1 (sigmoid, 'large negative'),
    mu_2..mu_6 (Gaussians), mu_7 (sigmoid shoulder, printed or mirrored)."""

    centers: tuple[float, ...] = (-1.0, -0.5, 0.0, 0.5, 1.0)  # eq. 87, mu_2..mu_6
    width: float = 0.25  # eq. 87, zeta of eq. 43
    shoulder: float = math.pi / 4  # eq. 87, where mu_1 and mu_7 cross 1/2
    slope: float = 5.0  # eq. 87, sigmoid slope
    mu7: str = static_field(default="printed")  # notes G12: "printed" or "mirrored"

    def __post_init__(self) -> None:
        require(len(self.centers) >= 1, "FuzzySets.centers", "list at least one centre", _SRC)
        positive("FuzzySets.width", self.width, f"{_SRC} (Gaussian width zeta > 0, eq. 43)")
        positive("FuzzySets.slope", self.slope, _SRC)
        require(self.mu7 in MU7_FORMS, "FuzzySets.mu7", f"be one of {MU7_FORMS} (got {self.mu7!r})")

    @property
    def count(self) -> int:
        return len(self.centers) + 2

    def log_memberships(self, x: ArrayLike) -> Array:
        """log mu_l(x), l = 1..M, element-wise: shape x.shape + (M,)."""
        x = jnp.asarray(x, dtype=jnp.float64)[..., None]
        c = jnp.asarray(self.centers, dtype=jnp.float64)
        gauss = -0.5 * ((x - c) / self.width) ** 2
        # log(1 / (1 + exp(z))) = -softplus(z)
        first = -jax.nn.softplus(self.slope * (x + self.shoulder))
        sign = 1.0 if self.mu7 == "printed" else -1.0
        last = -jax.nn.softplus(sign * self.slope * (x - self.shoulder))
        return jnp.concatenate([first, gauss, last], axis=-1)

    def memberships(self, x: ArrayLike) -> Array:
        """mu_l(x) of eq. 87, shape x.shape + (M,)."""
        return jnp.exp(self.log_memberships(x))


@pytree_dataclass
class FuzzySystem:
    """z = W xi(x(S)) (eq. 42-47) on an N-vector S: ``inputs`` maps S to the fuzzy inputs
    (eq. 87), ``basis`` gives xi (M,), ``output(W, S)`` gives W xi."""

    sets: FuzzySets = FuzzySets()
    eps: float = 1e-4  # eq. 87, the 0.0001 in the input's denominator
    input_mode: str = static_field(default="norm")  # notes G11: "norm" or "abs"

    def __post_init__(self) -> None:
        positive("FuzzySystem.eps", self.eps, _SRC)
        require(
            self.input_mode in FUZZY_INPUTS,
            "FuzzySystem.input_mode",
            f"be one of {FUZZY_INPUTS} (got {self.input_mode!r})",
            "notes G11",
        )

    @property
    def rules(self) -> int:
        return self.sets.count

    def inputs(self, S: ArrayLike) -> Array:
        S = jnp.asarray(S, dtype=jnp.float64)
        if self.input_mode == "norm":
            return S / (jnp.sqrt(jnp.sum(S * S, axis=-1, keepdims=True)) + self.eps)
        return S / (jnp.abs(S) + self.eps)

    def basis_of_inputs(self, x: ArrayLike) -> Array:
        """xi(x) of eq. 45, shape (M,) for x of shape (N,): rule l's firing strength
        prod_k mu_l(x_k), normalised over the rules."""
        logs = jnp.sum(self.sets.log_memberships(x), axis=-2)  # (M,)
        return jax.nn.softmax(logs, axis=-1)

    def basis(self, S: ArrayLike) -> Array:
        return self.basis_of_inputs(self.inputs(S))

    def output(self, W: ArrayLike, S: ArrayLike) -> Array:
        """W xi(S) (eq. 44): W is (outputs, M)."""
        return jnp.asarray(W) @ self.basis(S)
