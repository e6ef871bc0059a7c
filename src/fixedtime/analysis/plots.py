"""A run's figures: time series of one or several runs overlaid, one panel per component.

Drawn on :class:`matplotlib.figure.Figure` objects (no pyplot state, no backend switch):
``fixedtime run``, a Monte Carlo trial's replay and ``fixedtime compare`` write them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import xarray as xr
from matplotlib.figure import Figure


def _components(da: xr.DataArray) -> list[tuple[str, xr.DataArray]]:
    extra = [d for d in da.dims if d not in ("time", "trial")]
    if not extra:
        return [("", da)]
    dim = extra[0]
    # a named axis (e.g. a formation's ``follower``) says so in the panel's label
    name = (lambda c: str(c)) if dim.endswith("_component") else (lambda c: f"{dim} {c}")
    return [(name(c), da.sel({dim: c})) for c in da[dim].values]


def plot_signal(
    runs: Mapping[str, xr.Dataset],
    signal: str,
    path: str | Path,
    title: str = "",
    styles: Sequence[str] = ("-", "--", "-.", ":"),
) -> Path:
    """Overlay ``signal`` of every run (label -> dataset), one panel per component;
    batched runs draw every trial thin."""
    first = next(iter(runs.values()))[signal]
    comps = _components(first)
    fig = Figure(figsize=(7, 2.2 * len(comps) + 0.6))
    axes = fig.subplots(len(comps), 1, sharex=True, squeeze=False)[:, 0]
    unit = first.attrs.get("units", "")
    for i, (label, ds) in enumerate(runs.items()):
        for ax, (cname, _) in zip(axes, comps, strict=True):
            da = dict(_components(ds[signal]))[cname]
            style = styles[i % len(styles)]
            if "trial" in da.dims:
                for k in range(da.sizes["trial"]):
                    ax.plot(
                        ds.time,
                        da.isel(trial=k),
                        style,
                        lw=0.7,
                        color=f"C{i}",
                        label=label if k == 0 else None,
                    )
            else:
                ax.plot(ds.time, da, style, lw=1.3, color=f"C{i}", label=label)
            ax.set_ylabel(f"{signal}{('_' + cname) if cname else ''} [{unit}]")
            ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    if title:
        axes[0].set_title(title)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path


def plot_run(
    runs: Mapping[str, xr.Dataset],
    out_dir: str | Path,
    title: str = "",
    signals: Sequence[str] = ("e", "u"),
) -> list[Path]:
    """``<signal>.png`` in ``out_dir`` for each of ``signals`` present in the runs."""
    out = []
    for s in signals:
        if all(s in ds for ds in runs.values()):
            out.append(plot_signal(runs, s, Path(out_dir) / f"{s}.png", title))
    return out
