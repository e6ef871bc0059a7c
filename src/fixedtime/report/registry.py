"""Papers by key, registered as scenarios are.

A paper's module registers its :class:`~fixedtime.report.paper.Paper` when imported
(``register_paper(PAPER)``). The built-in papers are found without a list to edit: each
template ``report/templates/<key>.md.j2`` names the module
``fixedtime.report.<key with "-" as "_">``. A plugin file (``fixedtime --plugin FILE``)
registers its own paper the same way (with its own ``Paper.templates`` directory).
:data:`REPRODUCTIONS` maps each key to the module a process imports to reproduce it.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Iterator, Mapping
from types import ModuleType

from fixedtime.report.paper import TEMPLATE_SUFFIX, TEMPLATES, Paper

PAPERS: dict[str, Paper] = {}


def _builtin() -> dict[str, str]:
    keys = sorted(
        p.name.removesuffix(TEMPLATE_SUFFIX) for p in TEMPLATES.glob(f"*{TEMPLATE_SUFFIX}")
    )
    return {k: f"fixedtime.report.{k.replace('-', '_')}" for k in keys}


# paper key -> the module that reproduces it (it registers its Paper when imported)
REPRODUCTIONS: dict[str, str] = _builtin()


def register_paper(paper: Paper, module: str | None = None) -> Paper:
    """Make ``paper`` reproducible by its key; ``module`` (default: the caller's) is what
    a process imports to find it."""
    if module is None:
        caller = inspect.currentframe().f_back  # type: ignore[union-attr]
        module = caller.f_globals["__name__"] if caller is not None else None
    PAPERS[paper.key] = paper
    if module is not None:
        REPRODUCTIONS.setdefault(paper.key, module)
    return paper


def load_paper(key: str) -> tuple[Paper | None, ModuleType]:
    """(the registered Paper or None for a module-only paper, its module)."""
    module = importlib.import_module(REPRODUCTIONS[key])
    return PAPERS.get(key), module


def cold_wall_s(key: str) -> float:
    """The expected cold wall time of reproducing ``key`` (0 if it declares none)."""
    try:
        paper, _ = load_paper(key)
    except (KeyError, ImportError):
        return 0.0
    return paper.cold_wall_s if paper is not None else 0.0


class ColdWalls(Mapping[str, float]):
    """:func:`cold_wall_s` of every registered key, as a mapping."""

    def __getitem__(self, key: str) -> float:
        if key not in REPRODUCTIONS:
            raise KeyError(key)
        return cold_wall_s(key)

    def __iter__(self) -> Iterator[str]:
        return iter(REPRODUCTIONS)

    def __len__(self) -> int:
        return len(REPRODUCTIONS)
