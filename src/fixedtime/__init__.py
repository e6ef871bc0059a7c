"""fixedtime: fixed-time robust control with disturbance observers.

Importing the package switches JAX to float64 (every computation in the toolkit is
double precision) and enables JAX's persistent compilation cache
(``FIXEDTIME_JAX_CACHE``, default ``~/.cache/fixedtime/jax``; empty disables it), so a
program is compiled once per machine rather than once per process. XLA keeps its one
CPU device: every batch is one program on one device (``fixedtime.sim.loop``).
"""

from __future__ import annotations

import os

import jax


def usable_cores() -> int:
    """CPU cores this process may use (its affinity where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


__version__ = "0.1.0"

jax.config.update("jax_enable_x64", True)
_cache = os.environ.get(
    "FIXEDTIME_JAX_CACHE", os.path.join(os.path.expanduser("~"), ".cache", "fixedtime", "jax")
)
if _cache:
    jax.config.update("jax_compilation_cache_dir", _cache)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.1)
