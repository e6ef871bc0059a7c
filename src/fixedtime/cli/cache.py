"""``fixedtime cache``: the compile cache (JAX's compiled programs and the exported
artifacts of :mod:`fixedtime.sim.programs`).

    fixedtime cache info
    fixedtime cache clear [--older-than D]
"""

from __future__ import annotations

import re
import sys
import time
from pathlib import Path
from typing import Annotated

import typer

cache_app = typer.Typer(no_args_is_help=True, help="Inspect or clear the compile cache.")

_UNITS = {"s": 1, "m": 60, "h": 3600, "d": 86400}


def _root() -> Path | None:
    import jax

    import fixedtime  # noqa: F401 - sets the cache directory

    root = jax.config.jax_compilation_cache_dir
    return Path(root) if root else None


def _seconds(text: str) -> float:
    """``7d``, ``12h``, ``30m``, ``45s`` or a number of days, in seconds."""
    found = re.fullmatch(r"\s*(\d+(?:\.\d*)?)\s*([smhd]?)\s*", text)
    if found is None:
        raise typer.BadParameter(f"{text!r}: a duration such as 7d, 12h, 30m or 45s")
    return float(found.group(1)) * _UNITS[found.group(2) or "d"]


@cache_app.command("info")
def info() -> None:
    """Where the cache is, its entries and their size, by code version."""
    from fixedtime.sim import programs

    root = _root()
    if root is None:
        typer.echo("the compile cache is off (FIXEDTIME_JAX_CACHE is empty)")
        return
    groups: dict[str, list[int]] = {}
    for path, stat in programs.entries(root):
        rel = path.relative_to(root).parts
        group = f"code {rel[1]}" if rel[0] == "programs" and len(rel) == 3 else "XLA (JAX's)"
        count = groups.setdefault(group, [0, 0])
        count[0], count[1] = count[0] + 1, count[1] + stat.st_size
    total = sum(size for _, size in groups.values())
    typer.echo(f"{root}: {sum(n for n, _ in groups.values())} files, {total / 1e6:.1f} MB")
    typer.echo(f"bound {programs.max_bytes() / 1e9:.2f} GB (FIXEDTIME_CACHE_MAX_BYTES)")
    here = programs.directory()
    for group, (n, size) in sorted(groups.items()):
        mark = " (this code)" if here is not None and group == f"code {here.name}" else ""
        typer.echo(f"  {group}{mark}: {n} files, {size / 1e6:.1f} MB")


@cache_app.command("clear")
def clear(
    older_than: Annotated[
        str | None,
        typer.Option("--older-than", help="Only files older than D (7d, 12h, 30m; days)."),
    ] = None,
) -> None:
    """Remove the cache's files (all, or those older than D)."""
    from fixedtime.sim import programs

    root = _root()
    if root is None:
        typer.echo("the compile cache is off (FIXEDTIME_JAX_CACHE is empty)")
        return
    age = None if older_than is None else _seconds(older_than)
    t0 = time.time()
    removed = programs.evict(root, 0 if age is None else sys.maxsize, age)
    for folder in sorted((root / "programs").glob("*"), reverse=True):
        if folder.is_dir() and not any(folder.iterdir()):
            folder.rmdir()
    typer.echo(f"removed {removed} files from {root} in {time.time() - t0:.1f} s")
