"""Frozen dataclasses that are JAX pytrees.

Blocks (plants, controllers, references, disturbances, actuators) and their parameters
are frozen dataclasses decorated with :func:`pytree_dataclass`. Numeric fields are pytree
leaves, so a batch of trials is the same dataclass with stacked leaves and ``jax.vmap``
maps over it; fields declared with :func:`static_field` (names, sizes, flags, callables)
are part of the tree structure and must agree across a batch.

Construction runs ``__post_init__`` (validation with errors that cite the paper's rule);
JAX's unflattening bypasses ``__init__``, so validation never sees tracers.
"""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

import jax

T = TypeVar("T")

_STATIC = "fixedtime_static"


def static_field(**kwargs: Any) -> Any:
    """A dataclass field kept out of the pytree leaves (structure, not data)."""
    metadata = dict(kwargs.pop("metadata", {}) or {})
    metadata[_STATIC] = True
    return dataclasses.field(metadata=metadata, **kwargs)


def pytree_dataclass(cls: type[T]) -> type[T]:
    """Make ``cls`` a frozen dataclass registered as a JAX pytree."""
    if not dataclasses.is_dataclass(cls) or "__dataclass_fields__" not in cls.__dict__:
        cls = dataclasses.dataclass(frozen=True)(cls)
    fields = [f for f in dataclasses.fields(cls) if f.init]
    data = tuple(f.name for f in fields if not f.metadata.get(_STATIC, False))
    meta = tuple(f.name for f in fields if f.metadata.get(_STATIC, False))

    def flatten_with_keys(obj: Any):
        children = [(jax.tree_util.GetAttrKey(n), getattr(obj, n)) for n in data]
        return children, tuple(getattr(obj, n) for n in meta)

    def flatten(obj: Any):
        return [getattr(obj, n) for n in data], tuple(getattr(obj, n) for n in meta)

    def unflatten(aux: tuple, children: Any) -> Any:
        obj = object.__new__(cls)
        for n, v in zip(data, children, strict=True):
            object.__setattr__(obj, n, v)
        for n, v in zip(meta, aux, strict=True):
            object.__setattr__(obj, n, v)
        return obj

    jax.tree_util.register_pytree_with_keys(cls, flatten_with_keys, unflatten, flatten)
    return cls


def replace(obj: T, **changes: Any) -> T:
    """``dataclasses.replace`` (re-validates): the way to make a variation."""
    return dataclasses.replace(obj, **changes)


def stack(items: list[T]) -> T:
    """Stack a list of same-structure pytrees along a new leading (trial) axis."""
    import jax.numpy as jnp
    import numpy as np

    # on the host first: one device array per leaf, not one per leaf and item
    return jax.tree_util.tree_map(
        lambda *xs: jnp.asarray(np.stack([np.asarray(x) for x in xs])), *items
    )
