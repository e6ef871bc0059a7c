"""Imports point one way (docs/design.md): ``analysis`` reads results and never imports
``scenarios``, ``runner`` or ``batch``. Each module is imported alone in a fresh
interpreter, so what another test imported cannot hide an import."""

from __future__ import annotations

import ast
import pkgutil
import subprocess
import sys
from pathlib import Path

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


# ----------------------------------------------------------------------------- private names
SRC = Path(fixedtime.__file__).parent


def _module_name(path: Path) -> str:
    parts = path.relative_to(SRC.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def private_imports(source: str, module: str) -> list[str]:
    """``from fixedtime.X import _name`` and ``X._name`` on a module imported from the
    package, in ``source`` (the code of ``module``), at any depth (lazy imports too)."""
    tree = ast.parse(source)
    aliases: dict[str, str] = {}  # local name -> fixedtime module it is bound to
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("fixedtime") and a.asname:
                    aliases[a.asname] = a.name
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("fixedtime"):
            for a in node.names:
                if node.module != module and _is_private(a.name):
                    found.append(f"{module}:{node.lineno} imports {node.module}.{a.name}")
                aliases.setdefault(a.asname or a.name, f"{node.module}.{a.name}")
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Attribute)
            and _is_private(node.attr)
            and isinstance(node.value, ast.Name)
            and node.value.id in aliases
            and aliases[node.value.id] != module
            and _is_module(aliases[node.value.id])
        ):
            found.append(f"{module}:{node.lineno} uses {aliases[node.value.id]}.{node.attr}")
    return found


def _is_module(name: str) -> bool:
    """Whether ``name`` is a module or package of ``fixedtime`` (a file, not an attribute)."""
    base = SRC.parent / Path(*name.split("."))
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def test_no_private_name_is_imported_across_modules():
    found = []
    for path in sorted(SRC.rglob("*.py")):
        found += private_imports(path.read_text(), _module_name(path))
    assert found == []


def test_the_private_name_check_can_fail():
    src = (
        "from fixedtime.batch.store import _now, MANIFEST\n"
        "import fixedtime.batch.store as st\n"
        "def f():\n"
        "    from fixedtime.sim.loop import _simulate_jit\n"
        "    return st._template, st.MANIFEST\n"
    )
    found = private_imports(src, "fixedtime.report.example")
    assert found == [
        "fixedtime.report.example:1 imports fixedtime.batch.store._now",
        "fixedtime.report.example:4 imports fixedtime.sim.loop._simulate_jit",
        "fixedtime.report.example:5 uses fixedtime.batch.store._template",
    ]
    # a module's own private names are its own business
    own = "from fixedtime.batch.store import _now\n"
    assert private_imports(own, "fixedtime.batch.store") == []
