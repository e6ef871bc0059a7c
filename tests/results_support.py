"""Two results trees compared number by number: every NetCDF time series, Zarr store and
CSV table under both (wall-time columns and the documents aside). Empty: the same results."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from fixedtime.batch import open_trials


def same_values(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal shapes and values, NaN equal to NaN (floats)."""
    if a.shape != b.shape:
        return False
    if a.dtype.kind in "fc":
        return bool(np.array_equal(a, b, equal_nan=True))
    return bool(np.array_equal(a, b))


def _datasets(a: xr.Dataset, b: xr.Dataset, name: str) -> list[str]:
    diffs = []
    for var in sorted(set(a.variables) | set(b.variables)):
        if var not in a.variables or var not in b.variables:
            diffs.append(f"{name}: {var} only in one")
        elif "wall" not in var and not same_values(a[var].values, b[var].values):
            diffs.append(f"{name}: {var} differs")
    return diffs


def _tables(a: Path, b: Path, name: str) -> list[str]:
    fa, fb = pd.read_csv(a), pd.read_csv(b)
    keep = [c for c in fa.columns if "wall" not in c.lower()]
    if list(fa.columns) != list(fb.columns):
        return [f"{name}: columns differ"]
    try:
        pd.testing.assert_frame_equal(fa[keep], fb[keep], check_exact=True)
    except AssertionError as exc:
        return [f"{name}: {str(exc).splitlines()[0]}"]
    return []


def result_differences(a: Path, b: Path) -> list[str]:
    """What differs between results trees ``a`` and ``b`` (paths relative to each)."""

    def results(root: Path) -> set[Path]:
        return {
            p.relative_to(root)
            for p in root.rglob("*")
            if p.suffix in (".nc", ".csv") or p.name == "trials.zarr"
        }

    files, files_b = results(a), results(b)
    diffs = [f"{p}: only in one tree" for p in sorted(files ^ files_b)]
    for rel in sorted(files & files_b):
        name = str(rel)
        if "metrics.d" in rel.parts:
            continue  # the per-chunk parts of metrics.csv
        if rel.suffix == ".csv":
            diffs += _tables(a / rel, b / rel, name)
        elif rel.suffix == ".nc":
            with xr.open_dataset(a / rel) as da, xr.open_dataset(b / rel) as db:
                diffs += _datasets(da.load(), db.load(), name)
        else:
            with open_trials(a / rel.parent) as da, open_trials(b / rel.parent) as db:
                diffs += _datasets(da.load(), db.load(), name)
    return diffs
