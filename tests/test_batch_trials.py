"""batch.trials: grid points, seeded draws (a key the user set is not drawn), trials without
a sampler, and the refusal of a sampler that changes the time grid."""

from __future__ import annotations

import numpy as np
import pytest

from batch_support import SYNC, write_plugin
from fixedtime import batch as mc
from fixedtime.settings import SettingError


@pytest.fixture(scope="module")
def plugin(tmp_path_factory) -> str:
    return write_plugin(tmp_path_factory)


def test_grid_point_is_the_cartesian_product():
    grid = {"a": [1, 2], "b": ["x", "y", "z"]}
    points = [mc.grid_point(grid, i) for i in range(mc.grid_size(grid))]
    assert points == [{"a": a, "b": b} for a in (1, 2) for b in ("x", "y", "z")]


def test_a_set_key_is_not_drawn_by_the_sampler():
    """--set mass_scale=1.0 on quadrotor/table3 holds the mass fixed; the rest is drawn."""
    draws = [mc.prepare_trial("quadrotor/table3", "ftdob-nftbs", {}, 7, i) for i in range(3)]
    held = [
        mc.prepare_trial("quadrotor/table3", "ftdob-nftbs", {"mass_scale": 1.0}, 7, i)
        for i in range(3)
    ]
    assert len({d[1]["mass_scale"] for d in draws}) == 3
    assert all(h[1]["mass_scale"] == 1.0 and "mass_scale" not in h[3] for h in held)
    # the other draws are those of the free run (same seed and trial)
    assert [h[1]["inertia_scale"] for h in held] == [d[1]["inertia_scale"] for d in draws]


def test_sampler_changing_time_grid_refused(plugin, tmp_path):
    # t_final not set by the user (a set key would be held fixed), so the sampler draws it
    sync = {**SYNC, "overrides": {"output_dt": 0.01}}
    with pytest.raises(SettingError, match="must share one SimConfig"):
        mc.run_montecarlo("test-mc/timegrid", 4, chunk=2, out_dir=tmp_path / "t", **sync)


def test_no_sampler_trials_identical(plugin, tmp_path):
    res = mc.run_montecarlo("test-mc/nosample", 3, chunk=3, out_dir=tmp_path / "n", **SYNC)
    assert res.manifest["sampler"] is None and "identical" in res.manifest["sampler_note"]
    e = mc.open_trials(res.out_dir)["e"].values
    assert np.array_equal(e[0], e[1]) and np.array_equal(e[0], e[2])
