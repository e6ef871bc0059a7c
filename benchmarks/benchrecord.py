"""The result file a benchmark writes: its figures, each with its unit, and the run's
provenance (machine, load, versions, commit, date, command line).

A script builds a :class:`Record` when it starts (the 1-min load average and the date are
taken then), adds its figures as it measures them and calls :meth:`Record.write` at the
end (the load is taken again). ``benchmarks/render.py`` turns every file of
``benchmarks/results/`` into ``docs/benchmarks.md``. A figure may name another figure of
the same run (``vs``); the renderer prints their ratio beside it.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import shlex
import subprocess
import sys
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "benchmarks" / "results"
VERSIONED = ("jax", "jaxlib", "numpy", "scipy")


def add_results_option(ap: argparse.ArgumentParser) -> None:
    """``--results DIR``: where the result file goes (default benchmarks/results; '' none)."""
    ap.add_argument(
        "--results",
        default=str(RESULTS),
        metavar="DIR",
        help="write the result file <name>.json here ('' writes none); default %(default)s",
    )


def cpu_model() -> str:
    """The CPU's model name (/proc/cpuinfo), else what ``platform`` says."""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def memory_gib() -> float | None:
    """Physical memory in GiB (/proc/meminfo), or None where it cannot be read."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemTotal:"):
                    return round(int(line.split()[1]) / 2**20, 1)
    except OSError:
        pass
    return None


def machine() -> dict[str, Any]:
    """CPU model, usable cores, memory and architecture of this machine."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:
        cores = os.cpu_count()
    return {
        "cpu": cpu_model(),
        "cores": cores,
        "memory_gib": memory_gib(),
        "arch": platform.machine(),
    }


def git_commit() -> dict[str, Any]:
    """fixedtime's commit (full hash) and whether its tracked code (src/, benchmarks/ but
    the result files) differs from it."""

    def git(*args: str) -> str | None:
        try:
            out = subprocess.run(
                ["git", "-C", str(REPO), *args], capture_output=True, text=True, timeout=10
            )
        except (OSError, subprocess.SubprocessError):
            return None
        return out.stdout.strip() if out.returncode == 0 else None

    head = git("rev-parse", "HEAD")
    status = git(
        "status", "--porcelain", "--untracked-files=no", "--", "src", "benchmarks",
        ":(exclude)benchmarks/results",
    )  # fmt: skip
    return {"commit": head, "dirty": bool(status) if status is not None else None}


def versions() -> dict[str, str]:
    """Python's version and the installed versions of the numerical dependencies."""
    out = {"python": platform.python_version()}
    for pkg in VERSIONED:
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            pass
    return out


def load1() -> float:
    return round(os.getloadavg()[0], 2)


def command_line() -> str:
    """The command as typed from the repository root: ``python benchmarks/bench_x.py ...``."""
    script = Path(sys.argv[0]).resolve()
    try:
        script = script.relative_to(REPO)
    except ValueError:
        pass
    return shlex.join(["python", str(script), *sys.argv[1:]])


class Record:
    """One run of one benchmark: its figures and provenance, written as ``<name>.json``."""

    def __init__(self, name: str, title: str) -> None:
        self.name, self.title = name, title
        self.date = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
        self.load_before = load1()
        self.command = command_line()
        self.git = git_commit()  # the code this process imported, not the tree at the end
        self.figures: list[dict[str, Any]] = []

    def figure(
        self,
        key: str,
        label: str,
        value: float | int | None,
        unit: str,
        *,
        table: str = "",
        vs: str | None = None,
        note: str = "",
    ) -> None:
        """One measured value. ``table`` groups rows into a table; ``vs`` names another
        figure (its key) of this run, whose ratio to this one is printed beside it."""
        if value is not None:
            value = float(value) if not isinstance(value, int) else value
        fig: dict[str, Any] = {"key": key, "label": label, "value": value, "unit": unit}
        if table:
            fig["table"] = table
        if vs:
            fig["vs"] = vs
        if note:
            fig["note"] = note
        self.figures.append(fig)

    def as_dict(self, details: dict[str, Any] | None = None) -> dict[str, Any]:
        git = self.git
        return {
            "benchmark": self.name,
            "title": self.title,
            "source": "measured",
            "date": self.date,
            "commit": git["commit"],
            "dirty": git["dirty"],
            "command": self.command,
            "machine": machine(),
            "load": {"before": self.load_before, "after": load1()},
            "versions": versions(),
            "figures": self.figures,
            "details": details or {},
        }

    def write(self, results: str | os.PathLike, details: dict[str, Any] | None = None) -> Path:
        """Write ``<results>/<name>.json`` (nothing when ``results`` is ''); its path."""
        record = self.as_dict(details)
        if not str(results):
            return Path()
        path = Path(results) / f"{self.name}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(record, indent=1) + "\n")
        print(f"results: {path}")
        return path
