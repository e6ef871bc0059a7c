"""Imports point one way (docs/design.md): ``analysis`` reads results and never imports
``scenarios``, ``runner`` or ``batch``. Each module is imported alone in a fresh
interpreter, so what another test imported cannot hide an import."""

from __future__ import annotations

import pkgutil
import subprocess
import sys

import pytest

import fixedtime.analysis

FORBIDDEN = ("fixedtime.scenarios", "fixedtime.runner", "fixedtime.batch")
ANALYSIS = sorted(
    f"fixedtime.analysis.{m.name}" for m in pkgutil.iter_modules(fixedtime.analysis.__path__)
)


def _imported_by(module: str) -> list[str]:
    code = (
        f"import sys, {module}\n"
        f"bad = sorted(m for m in sys.modules if m.startswith({FORBIDDEN!r}))\n"
        "print('\\n'.join(bad))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300
    )
    return proc.stdout.split()


def test_every_analysis_module_is_checked():
    assert "fixedtime.analysis.trials" in ANALYSIS and "fixedtime.analysis.metrics" in ANALYSIS
    assert "fixedtime.analysis.montecarlo" not in ANALYSIS  # moved to fixedtime.batch


@pytest.mark.parametrize("module", ANALYSIS)
def test_analysis_imports_no_scenarios_runner_or_batch(module):
    bad = _imported_by(module)
    assert bad == [], f"{module} imports {bad}"


def test_the_check_can_fail():
    """The same probe sees what ``fixedtime.batch`` imports (it drives the scenarios)."""
    bad = _imported_by("fixedtime.batch")
    assert "fixedtime.scenarios.registry" in bad and "fixedtime.runner" in bad
