"""Paper reproductions by key: each regenerates figures and tables and checks claims.

The papers are registered (:mod:`fixedtime.report.registry`); a paper that is a
:class:`~fixedtime.report.paper.Paper` runs through the one driver
:func:`fixedtime.report.paper.reproduce`.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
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


def _worker(inbox: Any, results: Any) -> None:
    """A process that reproduces papers one after another (tasks from ``inbox``, until
    None), each in the Monte Carlo workers' XLA environment (one device, no intra-op
    threads: the process keeps to one core), each outcome on ``results``. It imports the
    toolkit once for all its papers and forgets each paper's programs after it; it ends
    after Ctrl-C."""
    import traceback

    from fixedtime.batch.ahead import adopt_worker_env
    from fixedtime.sim import programs

    try:
        while (task := _next_task(inbox)) is not None:
            key, module, out_dir, mode, progress, claims_trials = task
            REPRODUCTIONS[key] = module
            try:
                adopt_worker_env()
                summary = reproduce_paper(key, out_dir, mode, progress, claims_trials, bar=False)
            except ReproductionInterrupted as exc:
                results.put((key, "interrupted", exc.doing))
                return
            except KeyboardInterrupt:
                results.put((key, "interrupted", "starting"))
                return
            except BaseException:
                results.put((key, "error", traceback.format_exc()))
            else:
                results.put((key, "done", summary))
            programs.forget()
    except KeyboardInterrupt:  # Ctrl-C while waiting for a paper
        return


def _next_task(inbox: Any) -> Any:
    """The next task on ``inbox``; None once the parent process has ended (killed: no
    process is left waiting for it)."""
    import multiprocessing as mp
    import queue as queues

    parent = mp.parent_process()
    while True:
        try:
            return inbox.get(timeout=1.0)
        except queues.Empty:
            if parent is not None and not parent.is_alive():
                return None


@dataclass
class _Process:
    """A :func:`_worker` process and its task queue."""

    proc: Any
    inbox: Any

    @classmethod
    def start(cls, ctx: Any, results: Any, n: int) -> _Process:
        inbox = ctx.Queue()
        proc = ctx.Process(target=_worker, args=(inbox, results), name=f"fixedtime-reproduce-{n}")
        proc.start()
        return cls(proc, inbox)

    def end(self, timeout: float = 30.0) -> None:
        """No more papers: let it exit (terminated if it has not after ``timeout``)."""
        if self.proc.is_alive():
            self.inbox.put(None)
        self.proc.join(timeout)
        if self.proc.is_alive():
            self.proc.terminate()
            self.proc.join()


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
    import multiprocessing as mp
    import queue as queues

    ctx = mp.get_context("spawn")
    results: Any = ctx.Queue()
    waiting = sorted(keys, key=lambda k: -COLD_WALL_S.get(k, 0.0))
    running: dict[str, _Process] = {}  # paper -> the process reproducing it
    idle: list[_Process] = []
    started = 0
    failed: list[str] = []
    interrupted: list[tuple[str, str]] = []

    def settle(key: str, status: str, payload: Any) -> tuple[str, Summary] | None:
        worker = running.pop(key)
        if status == "interrupted":  # its process ends
            worker.proc.join()
            interrupted.append((key, payload))
            return None
        idle.append(worker)  # done or failed, it takes the next paper
        if status == "done":
            return key, payload
        print(f"[{key}] failed:\n{payload}", file=sys.stderr, flush=True)
        failed.append(key)
        return None

    try:
        while waiting or running:
            while waiting and len(running) < jobs and not interrupted:
                key = waiting.pop(0)
                if not idle:
                    idle.append(_Process.start(ctx, results, started))
                    started += 1
                running[key] = idle.pop()
                running[key].inbox.put(
                    (key, REPRODUCTIONS[key], out / key, mode, progress, claims_trials)
                )
            if not running:
                break
            try:
                done = settle(*results.get(timeout=1.0))
            except queues.Empty:
                for key, worker in list(running.items()):
                    if not worker.proc.is_alive() and worker.proc.exitcode != 0:
                        running.pop(key)
                        print(f"[{key}] its process ended with exit code {worker.proc.exitcode}",
                              file=sys.stderr, flush=True)  # fmt: skip
                        failed.append(key)
                continue
            if done is not None:
                yield done
    except KeyboardInterrupt:
        waiting.clear()
        yield from _stop(running, results, interrupted)
        interrupted = interrupted or [("between papers", "starting the next")]
    finally:  # a process still on a paper (the caller stopped early) exits after it
        for worker in running.values():
            worker.inbox.put(None)
        for worker in idle:
            worker.end()
    if interrupted:
        (paper, doing), *more = interrupted
        raise ReproductionInterrupted(paper, doing, tuple(more))
    if failed:
        raise ReproductionFailed(f"reproduction failed in: {', '.join(failed)} (see above)")


def _stop(
    running: dict[str, _Process], results: Any, interrupted: list[tuple[str, str]]
) -> list[tuple[str, Summary]]:
    """After Ctrl-C: every running paper stops and says where (its process had the same
    SIGINT from the terminal; after 5 s it is sent one, after 60 s more it is terminated).
    Returns the summaries of papers that finished meanwhile."""
    import queue as queues
    import signal

    finished: list[tuple[str, Summary]] = []
    steps = [
        (5.0, lambda w: os.kill(w.proc.pid, signal.SIGINT)),
        (60.0, lambda w: w.proc.terminate()),
    ]
    deadline = time.monotonic() + steps[0][0]
    while running:
        try:
            key, status, payload = results.get(timeout=0.5)
        except queues.Empty:
            for key, worker in list(running.items()):
                if not worker.proc.is_alive():
                    running.pop(key)
                    interrupted.append((key, f"stopping (exit code {worker.proc.exitcode})"))
            if running and time.monotonic() > deadline:
                if not steps:
                    break
                _, act = steps.pop(0)
                for worker in running.values():
                    act(worker)
                deadline = time.monotonic() + (steps[0][0] if steps else 10.0)
            continue
        running.pop(key).end()  # a paper that finished or failed meanwhile: no next one
        if status == "done":
            finished.append((key, payload))
        else:
            interrupted.append((key, payload if status == "interrupted" else "failing"))
    return finished
