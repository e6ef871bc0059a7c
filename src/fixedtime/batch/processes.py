"""Named tasks run in N processes, the longest first, each process taking the next task when
it finishes one.

A process (spawned) runs ``fn(*args)`` for one task after another in the Monte Carlo
workers' XLA environment (no intra-op threads: it keeps to one core), imports the toolkit
once for all of them and forgets each task's compiled programs after it
(:func:`fixedtime.sim.programs.forget`). Ctrl-C stops every task (each names what it was
doing: its KeyboardInterrupt's ``doing``) and raises :class:`TasksInterrupted`; a task
that raises, or whose process dies, raises :class:`TasksFailed` once the others are done.
A process whose parent was killed exits after its task.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import queue as queues
import signal
import sys
import time
import traceback
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from fixedtime.batch.ahead import adopt_worker_env


class TasksInterrupted(KeyboardInterrupt):
    """Ctrl-C: ``stopped`` lists ``(task, what it was doing)``."""

    def __init__(self, stopped: list[tuple[str, str]]) -> None:
        super().__init__(stopped)
        self.stopped = stopped


class TasksFailed(RuntimeError):
    """Tasks that raised or whose process died (``failed``); the others ran to their end."""

    def __init__(self, failed: list[str]) -> None:
        super().__init__(", ".join(failed))
        self.failed = failed


def _worker(fn: Callable[..., Any], inbox: Any, results: Any) -> None:
    from fixedtime.sim import programs

    adopt_worker_env()  # before the first task starts XLA's backend
    try:
        while (task := _next_task(inbox)) is not None:
            name, args = task
            try:
                results.put((name, "done", fn(*args)))
            except KeyboardInterrupt as exc:
                results.put((name, "interrupted", getattr(exc, "doing", "starting")))
                return
            except BaseException:
                results.put((name, "error", traceback.format_exc()))
            programs.forget()
    except KeyboardInterrupt:  # Ctrl-C while waiting for a task
        return


def _next_task(inbox: Any) -> Any:
    """The next task on ``inbox``; None once the parent process has ended."""
    parent = mp.parent_process()
    while True:
        try:
            return inbox.get(timeout=1.0)
        except queues.Empty:
            if parent is not None and not parent.is_alive():
                return None


@dataclass
class Worker:
    """A :func:`_worker` process and its task queue."""

    proc: Any
    inbox: Any

    @classmethod
    def start(cls, ctx: Any, fn: Callable[..., Any], results: Any, n: int) -> Worker:
        inbox = ctx.Queue()
        proc = ctx.Process(target=_worker, args=(fn, inbox, results), name=f"fixedtime-task-{n}")
        proc.start()
        return cls(proc, inbox)

    def end(self, timeout: float = 30.0) -> None:
        """No more tasks: let it exit (terminated if it has not after ``timeout``)."""
        if self.proc.is_alive():
            self.inbox.put(None)
        self.proc.join(timeout)
        if self.proc.is_alive():
            self.proc.terminate()
            self.proc.join()


def run_in_processes(
    fn: Callable[..., Any],
    tasks: Mapping[str, tuple],
    jobs: int,
    cost: Callable[[str], float] = lambda _: 0.0,
) -> Iterator[tuple[str, Any]]:
    """``(name, fn(*args))`` for each of ``tasks`` (name -> args) as it finishes, ``jobs``
    at once in as many processes, the costliest (``cost``) first; ``fn`` is module-level."""
    ctx = mp.get_context("spawn")
    results: Any = ctx.Queue()
    waiting = sorted(tasks, key=lambda k: -cost(k))
    running: dict[str, Worker] = {}
    idle: list[Worker] = []
    failed: list[str] = []
    stopped: list[tuple[str, str]] = []
    started = 0
    try:
        while waiting or running:
            while waiting and len(running) < jobs and not stopped:
                name = waiting.pop(0)
                if not idle:
                    idle.append(Worker.start(ctx, fn, results, started))
                    started += 1
                running[name] = idle.pop()
                running[name].inbox.put((name, tasks[name]))
            if not running:
                break
            try:
                name, status, payload = results.get(timeout=1.0)
            except queues.Empty:
                for name, w in list(running.items()):
                    if not w.proc.is_alive() and w.proc.exitcode != 0:
                        running.pop(name)
                        print(f"[{name}] its process ended with exit code {w.proc.exitcode}",
                              file=sys.stderr, flush=True)  # fmt: skip
                        failed.append(name)
                continue
            w = running.pop(name)
            if status == "interrupted":  # its process ends
                w.proc.join()
                stopped.append((name, payload))
                continue
            idle.append(w)  # done or failed, it takes the next task
            if status == "done":
                yield name, payload
            else:
                print(f"[{name}] failed:\n{payload}", file=sys.stderr, flush=True)
                failed.append(name)
    except KeyboardInterrupt:
        waiting.clear()
        yield from _stop(running, results, stopped)
        stopped = stopped or [("between tasks", "starting the next")]
    finally:  # a process still on a task (the caller stopped early) exits after it
        for w in running.values():
            w.inbox.put(None)
        for w in idle:
            w.end()
    if stopped:
        raise TasksInterrupted(stopped)
    if failed:
        raise TasksFailed(failed)


def _stop(
    running: dict[str, Worker], results: Any, stopped: list[tuple[str, str]]
) -> list[tuple[str, Any]]:
    """After Ctrl-C: every running task stops and says where (its process had the same
    SIGINT from the terminal; after 5 s it is sent one, after 60 s more it is terminated).
    Returns the results of tasks that finished meanwhile."""
    finished: list[tuple[str, Any]] = []
    steps = [
        (5.0, lambda w: os.kill(w.proc.pid, signal.SIGINT)),
        (60.0, lambda w: w.proc.terminate()),
    ]
    deadline = time.monotonic() + steps[0][0]
    while running:
        try:
            name, status, payload = results.get(timeout=0.5)
        except queues.Empty:
            for name, w in list(running.items()):
                if not w.proc.is_alive():
                    running.pop(name)
                    stopped.append((name, f"stopping (exit code {w.proc.exitcode})"))
            if running and time.monotonic() > deadline:
                if not steps:
                    break
                _, act = steps.pop(0)
                for w in running.values():
                    act(w)
                deadline = time.monotonic() + (steps[0][0] if steps else 10.0)
            continue
        running.pop(name).end()  # a task that finished or failed meanwhile: no next one
        if status == "done":
            finished.append((name, payload))
        else:
            stopped.append((name, payload if status == "interrupted" else "failing"))
    return finished
