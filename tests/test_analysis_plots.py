"""A run's figures (analysis.plots): one PNG per signal present, one panel per component,
drawn without pyplot and without switching the caller's matplotlib backend."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import xarray as xr

from fixedtime.analysis.plots import plot_run, plot_signal


def _run(trials: int | None = None) -> xr.Dataset:
    t = np.linspace(0.0, 1.0, 11)
    shape = (len(t), 2) if trials is None else (trials, len(t), 2)
    dims = ("time", "e_component") if trials is None else ("trial", "time", "e_component")
    e = xr.DataArray(np.ones(shape), dims=dims, attrs={"units": "rad"})
    return xr.Dataset({"e": e}, coords={"time": t, "e_component": ["q1", "q2"]})


def _png_size(path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def test_plot_run_writes_a_png_per_present_signal(tmp_path):
    paths = plot_run({"a": _run(), "b": _run(trials=3)}, tmp_path / "out", title="x")
    assert paths == [tmp_path / "out" / "e.png"]  # no "u" in the runs: no u.png
    assert not (tmp_path / "out" / "u.png").exists()
    # 7 in wide, 2.2 in per component panel + 0.6 in, at 120 dpi
    assert _png_size(paths[0]) == (840, round((2.2 * 2 + 0.6) * 120))


def test_one_panel_per_component(tmp_path):
    ds = _run().isel(e_component=0, drop=True)  # a scalar signal: one panel
    path = plot_signal({"a": ds}, "e", tmp_path / "e.png")
    assert _png_size(path) == (840, round((2.2 + 0.6) * 120))


def test_import_and_plot_keep_the_callers_backend_and_pyplot_state(tmp_path):
    code = (
        "import matplotlib\n"
        "matplotlib.use('pdf')\n"
        "import matplotlib.pyplot as plt\n"
        "import numpy as np, xarray as xr\n"
        "from fixedtime.analysis.plots import plot_run\n"
        "ds = xr.Dataset({'e': ('time', np.zeros(3))}, coords={'time': np.arange(3.0)})\n"
        f"plot_run({{'a': ds}}, {str(tmp_path)!r})\n"
        "print(matplotlib.get_backend(), plt.get_fignums())\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300
    )
    assert proc.stdout.split() == ["pdf", "[]"]
    assert (tmp_path / "e.png").is_file()
