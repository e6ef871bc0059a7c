"""The suite's own accounting: per file, the time its tests took and the XLA compiles they ran.

The suite runs one file per process (``-n auto --dist loadfile``), so its wall time on two
cores is bounded by its longest file; the terminal summary lists the longest files with
their test time (setup + call + teardown of every test), the CPU time of their process
meanwhile (all its threads; on a loaded machine the steadier measure) and their compiles
(JAX's ``backend_compile`` events, a compile or a read from the persistent cache, through
the public ``jax.monitoring`` listeners). ``FIXEDTIME_FILE_TIMES=N`` lists N files
(default 15, 0 for none).
"""

from __future__ import annotations

import os
import sys
import time
from collections import defaultdict

import pytest

_COMPILE = "/jax/core/compile/backend_compile_duration"
_compiles = [0, 0.0]  # this process: count, seconds
_listening = False
_at_setup: dict[str, tuple[int, float, float]] = {}
# per file: time, CPU time, compiles, compile time (s)
_files: dict[str, list[float]] = defaultdict(lambda: [0.0, 0.0, 0, 0.0])


def _on_duration(event: str, duration: float, **_: object) -> None:
    if event == _COMPILE:
        _compiles[0] += 1
        _compiles[1] += duration


def _listen() -> None:
    """Count compiles once a test module has imported JAX (never import it here first)."""
    global _listening
    if not _listening and "jax" in sys.modules:
        import jax.monitoring

        jax.monitoring.register_event_duration_secs_listener(_on_duration)
        _listening = True


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item: pytest.Item) -> None:
    _listen()
    _at_setup[item.nodeid] = (_compiles[0], _compiles[1], time.process_time())


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_teardown(item: pytest.Item):
    yield
    n, s, cpu = _at_setup.pop(item.nodeid, (_compiles[0], _compiles[1], time.process_time()))
    item.user_properties.append(("cpu_s", time.process_time() - cpu))
    item.user_properties.append(("xla_compiles", _compiles[0] - n))
    item.user_properties.append(("xla_compile_s", _compiles[1] - s))


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    entry = _files[report.nodeid.split("::")[0]]
    entry[0] += report.duration
    if report.when == "teardown":
        props = dict(report.user_properties)
        entry[1] += props.get("cpu_s", 0.0)
        entry[2] += props.get("xla_compiles", 0)
        entry[3] += props.get("xla_compile_s", 0.0)


def pytest_terminal_summary(terminalreporter, exitstatus: int, config: pytest.Config) -> None:
    n = int(os.environ.get("FIXEDTIME_FILE_TIMES", "15"))
    if n <= 0 or not _files or hasattr(config, "workerinput"):
        return
    rows = sorted(_files.items(), key=lambda kv: -kv[1][0])
    total, cpu = (sum(e[k] for e in _files.values()) for k in (0, 1))
    terminalreporter.write_sep("=", f"longest {min(n, len(rows))} test files (of {len(rows)})")
    head = ("time s", "CPU s", "compiles", "compile s")
    terminalreporter.write_line("{:>8} {:>8} {:>8} {:>9}  file".format(*head))
    for path, (t, c, n_c, s_c) in rows[:n]:
        terminalreporter.write_line(f"{t:8.1f} {c:8.1f} {n_c:8d} {s_c:9.1f}  {path}")
    terminalreporter.write_line(f"{total:8.1f} {cpu:8.1f} {'':>8} {'':>9}  all files")
