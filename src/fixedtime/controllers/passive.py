"""Passive: zero input, for any plant (the open-loop baseline of every comparison)."""

from __future__ import annotations

from typing import Any

import jax.numpy as jnp
from jax import Array

from fixedtime.controllers.contract import StatelessController
from fixedtime.core.pytree import pytree_dataclass, static_field
from fixedtime.core.validate import require

__all__ = ["Passive"]


@pytree_dataclass
class Passive(StatelessController):
    """u = 0 of size ``input_dim``; stateless (z = ()), no signals."""

    input_dim: int = static_field()

    def __post_init__(self) -> None:
        require(int(self.input_dim) >= 1, "input_dim", f"be >= 1 (got {self.input_dim})")

    def output(self, t: Array, z: tuple, y: Any, ref: Any) -> tuple[Array, dict[str, Array]]:
        return jnp.zeros(int(self.input_dim)), {}
