"""Paper reproductions by key: each regenerates figures and tables and checks claims.

The papers are registered (:mod:`fixedtime.report.registry`); a paper that is a
:class:`~fixedtime.report.paper.Paper` runs through the one driver
:func:`fixedtime.report.paper.reproduce`.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from fixedtime.report import registry as _registry
from fixedtime.report.claims import Summary

# paper key -> the module that reproduces it: papers are registered (report/registry.py)
REPRODUCTIONS: dict[str, str] = _registry.REPRODUCTIONS


class ReproductionInterrupted(KeyboardInterrupt):
    """Ctrl-C during a reproduction: which paper, and what it was doing (``more``: the
    other papers interrupted with it, as ``(paper, doing)``, when they ran in parallel)."""

    def __init__(self, paper: str, doing: str, more: tuple[tuple[str, str], ...] = ()) -> None:
        super().__init__(paper, doing, more)
        self.paper, self.doing, self.more = paper, doing, tuple(more)

    @property
    def what(self) -> str:
        return "; ".join(f"{p}, while {d}" for p, d in ((self.paper, self.doing), *self.more))


def reproduce_paper(
    key: str,
    out_dir: str | Path,
    mode: str = "simulate",
    progress: bool = False,
    claims_trials: int | None = None,
    bar: bool | None = None,
) -> Summary:
    """Reproduce paper ``key`` into ``out_dir`` (``mode``: simulate, replay the saved runs,
    or resume: simulate only what is not saved), then write its ``summary.json``.
    ``claims_trials``: N of the claims distribution (default
    :data:`~fixedtime.report.spread.CLAIMS_TRIALS`; a replay reuses the saved N);
    ``bar``: progress as a bar or as lines (default: a bar on a terminal)."""
    from fixedtime.progress import Progress
    from fixedtime.report.index import write_summary
    from fixedtime.report.paper import reproduce
    from fixedtime.report.runs import RunSource
    from fixedtime.report.spread import CLAIMS_TRIALS

    paper, module = _registry.load_paper(key)
    out = Path(out_dir)
    if claims_trials is None:
        saved = out / "summary.json"
        old = json.loads(saved.read_text()) if saved.exists() else {}
        claims_trials = old.get("claims_trials", 0) if mode == "replay" else CLAIMS_TRIALS
    if claims_trials < 0:
        raise ValueError(f"claims_trials must be >= 0, got {claims_trials}")
    t0 = time.perf_counter()
    total = paper.n_runs(claims_trials) if paper is not None else module.N_RUNS
    with Progress(key, total=total, enabled=progress, bar=bar) as shown:
        runs = RunSource(key, mode, shown)  # type: ignore[arg-type]
        try:
            if paper is not None:
                summary = reproduce(paper, out, runs, claims_trials)
            else:
                summary = module.reproduce(out, runs, claims_trials=claims_trials)
            wall = time.perf_counter() - t0
            runs.stage("reporting", "summary.json, bound checks")
            write_summary(out, key, summary, wall, mode)
        except KeyboardInterrupt as exc:
            raise ReproductionInterrupted(key, runs.doing) from exc
        shown.write(f"[{key}] done in {wall:.1f} s")
    return summary


# Cold wall time of each reproduction (what each paper declares): papers in parallel start
# with the longest, so that the processes finish close together (longest processing time
# first).
COLD_WALL_S: Mapping[str, float] = _registry.ColdWalls()


def _reproduce_in_process(key: str, module: str, *args: Any) -> Summary:
    """:func:`reproduce_paper` in a process of :func:`reproduce_papers` (``module``: the
    paper's, as registered in the parent)."""
    REPRODUCTIONS[key] = module
    return reproduce_paper(key, *args, bar=False)


class ReproductionFailed(RuntimeError):
    """A paper's process raised or died; the others ran to their end."""


def reproduce_papers(
    keys: list[str],
    out_root: str | Path,
    mode: str = "simulate",
    progress: bool = False,
    claims_trials: int | None = None,
    jobs: int = 1,
) -> Iterator[tuple[str, Summary]]:
    """Each paper of ``keys`` into ``out_root/<key>`` (:func:`reproduce_paper`), yielding
    ``(key, summary)`` as it finishes. ``jobs > 1`` runs that many papers at once in as
    many processes, each on one core and taking the next paper when it finishes one, the
    longest first (:data:`COLD_WALL_S`). The results are those of one process: every batch
    is one single-device program either way. Ctrl-C stops every paper (each keeps what it
    wrote) and raises :class:`ReproductionInterrupted` naming them; a paper that raises, or
    whose process dies, raises :class:`ReproductionFailed` once the others are done."""
    out = Path(out_root)
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    if jobs == 1 or len(keys) == 1:
        for key in keys:
            yield key, reproduce_paper(key, out / key, mode, progress, claims_trials)
        return
    from fixedtime.batch.processes import TasksFailed, TasksInterrupted, run_in_processes

    tasks = {k: (k, REPRODUCTIONS[k], out / k, mode, progress, claims_trials) for k in keys}
    try:
        yield from run_in_processes(
            _reproduce_in_process, tasks, jobs, cost=lambda k: COLD_WALL_S.get(k, 0.0)
        )
    except TasksInterrupted as exc:
        (paper, doing), *more = exc.stopped
        raise ReproductionInterrupted(paper, doing, tuple(more)) from None
    except TasksFailed as exc:
        raise ReproductionFailed(f"reproduction failed in: {exc} (see above)") from None
