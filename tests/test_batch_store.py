"""batch.store: the store's layout, the manifest's counts, metrics.csv and summary.csv,
resume after an interrupted run, and the refusal of a DIR made with other arguments."""

from __future__ import annotations

import json

import pandas as pd
import pytest
import zarr

from batch_support import FIG2, SHORT, SYNC, arrays, assert_same_arrays, run_reference
from fixedtime import batch as mc
from fixedtime.settings import SettingError


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> mc.MonteCarloResult:
    """6 trials of fig2 in chunks of 3, uninterrupted."""
    return run_reference(tmp_path_factory)


def test_counts_metrics_and_summary(reference):
    m = reference.manifest
    c = m["counts"]
    assert c == {"requested": 6, "completed": 6, "diverged": 0, "errored": 0, "pending": 0}
    assert m["chunks_done"] == [0, 1] and m["status"] == "completed"
    assert m["seed"] == 0 and m["chunk_size"] == 3 and m["overrides"] == SHORT
    assert m["scenario"] == FIG2 and m["controller"] == "nsft" and m["versions"]["jax"]
    metrics = pd.read_csv(reference.out_dir / "metrics.csv")
    assert list(metrics["trial"]) == list(range(6))
    assert "iae_e_1 [rad s]" in metrics and "energy_u_1 [N^2 m^2 s]" in metrics
    assert "sample:L_scale_1" in metrics
    summary = pd.read_csv(reference.out_dir / "summary.csv").set_index("metric")
    col = metrics["iae_e_1 [rad s]"]
    assert summary.loc["iae_e_1 [rad s]", "mean"] == pytest.approx(col.mean())
    assert summary.loc["iae_e_1 [rad s]", "std"] == pytest.approx(col.std(ddof=1))
    assert summary.loc["iae_e_1 [rad s]", "p50"] == pytest.approx(col.median())
    ds = mc.open_trials(reference.out_dir)
    assert ds["e"].dims == ("trial", "time", "e_component") and ds.sizes["trial"] == 6
    assert ds["e"].attrs["units"] == "rad"
    assert ds["e"].encoding["chunks"][0] == 3
    samples = [json.loads(s)["L_scale"] for s in ds["sample"].values]
    assert len({tuple(s) for s in samples}) == 6  # each trial perturbed differently


def test_resume_after_interrupt(reference, tmp_path):
    out = tmp_path / "resume"
    part = mc.run_montecarlo(FIG2, 6, chunk=3, out_dir=out, max_chunks=1, **SYNC)
    assert part.manifest["counts"]["pending"] == 3 and part.metrics is None
    assert not (out / "metrics.csv").exists()
    # a chunk half-written when the process died: garbage in its region, not marked done
    zarr.open_array(out / mc.STORE / "e", mode="r+")[3:6] = 123.0
    done = mc.run_montecarlo(FIG2, 6, chunk=3, out_dir=out, **SYNC)
    assert done.manifest["counts"]["completed"] == 6
    assert len(done.manifest["sessions"]) == 2
    assert_same_arrays(arrays(reference.out_dir), arrays(out))
    again = mc.run_montecarlo(FIG2, 6, chunk=3, out_dir=out, **SYNC)  # nothing left to do
    assert again.manifest["chunks_done"] == [0, 1]


def test_mismatched_arguments_refused(reference):
    with pytest.raises(SettingError, match=r"other arguments.*seed: DIR has 0, given 1"):
        mc.run_montecarlo(FIG2, 6, chunk=3, seed=1, out_dir=reference.out_dir, **SYNC)
    with pytest.raises(SettingError, match="chunk"):
        mc.run_montecarlo(FIG2, 6, chunk=2, out_dir=reference.out_dir, **SYNC)
