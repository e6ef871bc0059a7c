"""fixedtime: fixed-time robust control with disturbance observers.

Importing the package switches JAX to float64 (every computation in the toolkit is
double precision), enables JAX's persistent compilation cache, so a scenario is
compiled once per machine rather than once per process, and gives XLA one CPU device per
usable core, over which batched simulations are split (``FIXEDTIME_HOST_DEVICES=1``
turns that off).
"""

from __future__ import annotations

import os


def usable_cores() -> int:
    """CPU cores this process may use (its affinity where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def _host_devices() -> int:
    """XLA host devices: the usable cores (FIXEDTIME_HOST_DEVICES overrides; 1 disables)."""
    if "FIXEDTIME_HOST_DEVICES" in os.environ:
        return max(1, int(os.environ["FIXEDTIME_HOST_DEVICES"]))
    return usable_cores()


# One XLA host device per usable core, so that batched simulations (simulate_batch) are
# split across the cores; XLA reads the flag when its CPU backend starts. A user's own
# device-count flag wins. USER_XLA_FLAGS keeps what the user gave (a Monte Carlo worker
# starts from it, not from ours); a child process inherits it beside our XLA_FLAGS.
USER_XLA_FLAGS = os.environ.setdefault("FIXEDTIME_USER_XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))
if "xla_force_host_platform_device_count" not in os.environ.get("XLA_FLAGS", ""):
    _n = _host_devices()
    if _n > 1:
        os.environ["XLA_FLAGS"] = (
            os.environ.get("XLA_FLAGS", "") + f" --xla_force_host_platform_device_count={_n}"
        ).strip()

import jax  # noqa: E402

__version__ = "0.1.0"

jax.config.update("jax_enable_x64", True)
_cache = os.environ.get(
    "FIXEDTIME_JAX_CACHE", os.path.join(os.path.expanduser("~"), ".cache", "fixedtime", "jax")
)
if _cache:
    jax.config.update("jax_compilation_cache_dir", _cache)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.1)
