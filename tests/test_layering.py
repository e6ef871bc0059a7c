"""Imports point one way, as the layer table of docs/design.md says.

Every module of ``src/fixedtime`` is read by AST: each import (at module level or inside a
function) must go to the module's own layer or to one its row allows, and never to a
module the row excludes. The table is parsed from docs/design.md, so the document and the
check cannot drift apart. Besides: no import cycle between modules, no private name
imported across modules, and ``analysis`` checked at run time too (each module imported
alone in a fresh interpreter, so what another test imported cannot hide an import).
"""

from __future__ import annotations

import ast
import dataclasses
import pkgutil
import re
import subprocess
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path

import pytest

import fixedtime
import fixedtime.analysis

SRC = Path(fixedtime.__file__).parent
DESIGN = Path(__file__).resolve().parents[1] / "docs" / "design.md"

# Imports that break the table today, each removed by a change under way; delete an entry
# once its import is gone (test_known_exceptions_still_exist fails until you do).
KNOWN_EXCEPTIONS: dict[tuple[str, str], str] = {}
# Import cycles between modules today (none; an entry is a set of module names)
KNOWN_CYCLES: list[set[str]] = []


# ----------------------------------------------------------------------------- the table
@dataclasses.dataclass(frozen=True)
class Layer:
    name: str
    modules: tuple[str, ...]  # dotted prefixes of the modules in this layer
    may_import: frozenset[str]  # other layers
    never_imports: tuple[str, ...]  # modules of an allowed layer this one must not import


def parse_layers(markdown: str) -> dict[str, Layer]:
    """The layer table that follows the ``<!-- layers`` marker in ``markdown``."""
    lines = markdown[markdown.index("<!-- layers") :].splitlines()[1:]
    rows = []
    for line in lines:
        if not line.startswith("|"):
            if rows:
                break
            continue
        rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    assert rows[0][:3] == ["layer", "packages and modules", "may import"], rows[0]
    layers = {}
    for cells in rows[2:]:  # after the header and its --- row
        name, modules, allowed, never = (re.findall(r"`([^`]+)`", c) for c in cells)
        assert len(name) == 1, cells
        layers[name[0]] = Layer(
            name=name[0],
            modules=tuple(m for m in modules if m.split(".")[0] == "fixedtime"),
            may_import=frozenset(allowed),
            never_imports=tuple(never),
        )
    return layers


LAYERS = parse_layers(DESIGN.read_text())


def layer_of(module: str, layers: Mapping[str, Layer]) -> str | None:
    """The layer whose module prefix matches ``module`` longest (``fixedtime`` alone is
    the package's ``__init__`` only)."""
    best, length = None, -1
    for layer in layers.values():
        for m in layer.modules:
            hit = module == m or (m != "fixedtime" and module.startswith(m + "."))
            if hit and len(m) > length:
                best, length = layer.name, len(m)
    return best


def _module_name(path: Path) -> str:
    parts = path.relative_to(SRC.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_module(name: str) -> bool:
    """Whether ``name`` is a module or package of ``fixedtime`` (a file, not an attribute)."""
    base = SRC.parent / Path(*name.split("."))
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def imports_of(source: str) -> list[tuple[int, str]]:
    """(line, module) for every ``fixedtime`` import in ``source``, lazy ones included;
    ``from fixedtime.sim import programs`` is the module ``fixedtime.sim.programs``."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [
                (node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "fixedtime"
            ]
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"relative import at line {node.lineno}"
            if (node.module or "").split(".")[0] != "fixedtime":
                continue
            for a in node.names:
                sub = f"{node.module}.{a.name}"
                found.append((node.lineno, sub if _is_module(sub) else node.module))
    return found


def sources() -> list[tuple[str, str]]:
    return [(_module_name(p), p.read_text()) for p in sorted(SRC.rglob("*.py"))]


def violations(layers: Mapping[str, Layer], modules: Iterable[tuple[str, str]]) -> list[str]:
    """Every import of ``modules`` ((name, source) pairs) that the table does not allow."""
    found = []
    for module, source in modules:
        mine = layer_of(module, layers)
        if mine is None:
            found.append(f"{module} is in no layer of the table")
            continue
        for line, target in imports_of(source):
            theirs = layer_of(target, layers)
            if theirs is None:
                found.append(f"{module}:{line} imports {target}, in no layer of the table")
            elif theirs != mine and theirs not in layers[mine].may_import:
                found.append(f"{module}:{line} imports {target} ({mine} -> {theirs})")
            elif any(target == n or target.startswith(n + ".") for n in layers[mine].never_imports):
                found.append(f"{module}:{line} imports {target} ({mine} never imports it)")
    return found


def _known(v: str) -> bool:
    return any(v.startswith(f"{m}:") and f" imports {t} " in v for m, t in KNOWN_EXCEPTIONS)


def test_the_table_names_every_layer_it_allows_and_covers_every_module():
    assert {"core", "bounds", "analysis", "scenarios", "batch", "report", "cli"} <= set(LAYERS)
    for layer in LAYERS.values():
        assert layer.modules, layer.name
        assert layer.may_import <= set(LAYERS), (layer.name, layer.may_import - set(LAYERS))
        assert layer.name not in layer.may_import, layer.name
    assert LAYERS["core"].may_import == frozenset()
    assert not [m for m, _ in sources() if layer_of(m, LAYERS) is None]


def test_the_table_is_a_hierarchy():
    """No two layers may import each other, directly or through others."""
    reach = {name: set(layer.may_import) for name, layer in LAYERS.items()}
    for _ in LAYERS:
        for name in reach:
            reach[name] |= set().union(*(reach[o] for o in reach[name]))
    assert [n for n in reach if n in reach[n]] == []


def test_every_import_follows_the_table():
    found = [v for v in violations(LAYERS, sources()) if not _known(v)]
    assert found == [], "\n".join(found)


def test_known_exceptions_still_exist():
    found = violations(LAYERS, sources())
    for module, target in KNOWN_EXCEPTIONS:
        assert any(v.startswith(f"{module}:") and f" imports {target} " in v for v in found), (
            f"{module} no longer imports {target}: remove it from KNOWN_EXCEPTIONS"
        )


def test_an_upward_import_fails_the_check():
    synthetic = [
        ("fixedtime.core.example", "from fixedtime.sim.loop import simulate\n"),
        ("fixedtime.runner", "def f():\n    from fixedtime.report.compare import plot_run\n"),
        ("fixedtime.analysis.example", "import fixedtime.scenarios.registry\n"),
        ("fixedtime.scenarios.example", "from fixedtime.sim import programs\n"),
        ("fixedtime.plants.example", "from fixedtime.core import pytree\n"),  # allowed
    ]
    assert violations(LAYERS, synthetic) == [
        "fixedtime.core.example:1 imports fixedtime.sim.loop (core -> sim)",
        "fixedtime.runner:2 imports fixedtime.report.compare (runner -> report)",
        "fixedtime.analysis.example:1 imports fixedtime.scenarios.registry (analysis -> scenarios)",
        "fixedtime.scenarios.example:1 imports fixedtime.sim.programs (scenarios never imports it)",
    ]


def test_a_narrower_table_fails_on_the_real_code():
    """Take ``sim`` out of what ``analysis`` may import: analysis.settling's RK4 step and
    analysis.trials' results are then upward imports of the real code."""
    narrow = dict(LAYERS)
    narrow["analysis"] = dataclasses.replace(
        LAYERS["analysis"], may_import=LAYERS["analysis"].may_import - {"sim"}
    )
    found = violations(narrow, sources())
    assert any(
        v.startswith("fixedtime.analysis.settling:") and "fixedtime.sim.integrators" in v
        for v in found
    ), found


# ----------------------------------------------------------------------------- cycles
def module_cycles(modules: Iterable[tuple[str, str]]) -> list[set[str]]:
    """The sets of modules that import each other, directly or through others (strongly
    connected components of the import graph, lazy imports included)."""
    graph = {m: {t for _, t in imports_of(s)} - {m} for m, s in modules}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v] & graph.keys():
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while not comp or w != v:
                w = stack.pop()
                comp.add(w)
            if len(comp) > 1:
                cycles.append(comp)

    for v in graph:
        if v not in index:
            visit(v)
    return cycles


def test_no_import_cycle_between_modules():
    cycles = module_cycles(sources())
    assert [c for c in cycles if c not in KNOWN_CYCLES] == []
    for known in KNOWN_CYCLES:
        assert known in cycles, f"{known} is no cycle any more: remove it from KNOWN_CYCLES"


def test_the_cycle_check_can_fail():
    synthetic = [
        ("fixedtime.a", "import fixedtime.b\n"),
        ("fixedtime.b", "def f():\n    from fixedtime.c import x\n"),
        ("fixedtime.c", "from fixedtime.a import y\n"),
        ("fixedtime.d", "import fixedtime.a\n"),
    ]
    assert module_cycles(synthetic) == [{"fixedtime.a", "fixedtime.b", "fixedtime.c"}]


# ----------------------------------------------------------------------------- analysis at run time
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
    assert "fixedtime.analysis.plots" in ANALYSIS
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
