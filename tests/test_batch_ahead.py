"""batch.ahead and the store's layout wait: a program compiled elsewhere runs only the
calls it takes, and a worker writes only once the driver has laid out the store."""

from __future__ import annotations

import threading
import time

import jax
import numpy as np

from batch_support import FIG2, SHORT
from fixedtime.batch.ahead import _first_lanes
from fixedtime.batch.store import MANIFEST, wait_for_layout
from fixedtime.batch.trials import monte_carlo_args, prepare_trial
from fixedtime.sim import loop as sim_loop


def _lanes(n: int, batch: int, t_final: float = SHORT["t_final"]):
    a = monte_carlo_args(FIG2, n, batch=batch, overrides={**SHORT, "t_final": t_final})
    exps = [
        prepare_trial(a.scenario, a.controller, a.overrides, a.seed, i, a.grid, a.model)[2]
        for i in range(n)
    ]
    return (*_first_lanes(exps, batch), exps[0].config)


def test_an_adopted_program_runs_only_the_calls_it_takes():
    lp, xs, cfg = _lanes(4, 4)
    ref = sim_loop.simulate_batch(lp, xs, cfg, split=False)
    compiled = Counting(sim_loop.compile_batch(lp, xs, cfg)[0])
    try:
        assert sim_loop.adopt_program(compiled, lp, xs, cfg)
        assert sim_loop.has_program(lp, xs, cfg)
        wider, wider_x, _ = _lanes(8, 8)
        assert not sim_loop.has_program(wider, wider_x, cfg)  # other shapes
        _, _, longer = _lanes(4, 4, t_final=0.4)
        assert not sim_loop.has_program(lp, xs, longer)  # another SimConfig
        assert not sim_loop.adopt_program(compiled, wider, wider_x, cfg)
        out = sim_loop.simulate_batch(lp, xs, cfg, split=False)
        sim_loop.simulate_batch(wider, wider_x, cfg, split=False)
        assert compiled.calls == 1  # the 4-lane call only
        leaves = zip(jax.tree_util.tree_leaves(out), jax.tree_util.tree_leaves(ref), strict=True)
        for a, b in leaves:
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    finally:
        sim_loop._LOADED.clear()


class Counting:
    """A compiled program that counts its calls."""

    def __init__(self, compiled) -> None:
        self.compiled, self.calls = compiled, 0
        self.in_tree, self.args_info = compiled.in_tree, compiled.args_info

    def __call__(self, *args):
        self.calls += 1
        return self.compiled(*args)


def test_a_worker_waits_for_the_layout(tmp_path):
    assert not wait_for_layout(tmp_path, timeout=0.1)
    threading.Timer(0.2, (tmp_path / MANIFEST).touch).start()
    t0 = time.perf_counter()
    assert wait_for_layout(tmp_path, timeout=10.0)
    assert time.perf_counter() - t0 >= 0.15
