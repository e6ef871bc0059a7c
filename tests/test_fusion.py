"""core/fusion.computed_once: exact, differentiable, and a fusion boundary XLA keeps."""

from __future__ import annotations

import re

import jax
import jax.numpy as jnp
import numpy as np

from fixedtime.core.fusion import computed_once
from fixedtime.core.pytree import stack
from fixedtime.scenarios.registry import prepare
from fixedtime.sim import loop as sim_loop


def test_values_pass_unchanged_and_gradients_through():
    x = np.random.default_rng(0).normal(size=(4, 50)) * 1e3
    out = jax.jit(lambda v: jnp.stack(computed_once(*v)))(x)
    np.testing.assert_array_equal(np.asarray(out), x)  # exact, not close
    g = jax.grad(lambda a: computed_once(jnp.sin(a), jnp.cos(a))[0] * 3.0)(0.7)
    assert g == 3.0 * np.cos(0.7)


def _trig_ops_in_step(loop, x0, cfg) -> int:
    """sin/cos instructions inside the compiled loop body (all fused kernels)."""
    lowered = sim_loop._simulate_batch_jit.lower(loop, jnp.asarray(x0), cfg)
    txt = lowered.compile().as_text()
    comps = {c.split("\n", 1)[0].split(" ")[0].lstrip("%"): c for c in re.split(r"\n(?=\S)", txt)}
    body = next(m.group(1) for m in re.finditer(r"while\(.*?body=%?([\w.\-]+)", txt))
    calls = re.findall(r"calls=%?([\w.\-]+)", comps[body])
    return sum(len(re.findall(r" (?:sine|cosine)\(", comps.get(c, ""))) for c in calls)


def test_uvms_step_computes_its_trig_once_per_use():
    """One RK4 step (4 stages) needs sin/cos of 3 angles (plant and model share them),
    of the reference and of the disturbance: a few dozen ops. Without the boundary XLA
    recomputed them in every consumer kernel (264 ops in one step)."""
    exp = prepare("uvms/table3", "ftdo-ismc", {"t_final": 0.01, "output_dt": 0.01})[3]
    loop = stack([exp.loop] * 4)
    n = _trig_ops_in_step(loop, np.stack([exp.x0] * 4), exp.config)
    assert n <= 80, n
