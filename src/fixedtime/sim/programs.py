"""Simulation programs stored as ``jax.export`` artifacts: a second process neither traces
nor lowers them, and compiles them through JAX's persistent cache (``fixedtime/__init__``).

A keyed call exports its program (versioned StableHLO) into ``programs/<code version>/``
of the compile cache (``FIXEDTIME_JAX_CACHE``; empty or ``FIXEDTIME_STORE_PROGRAMS=0``: no
store), owner-only; later calls, here or in another process, run ``exported.call`` under
``jax.jit`` (arm fig2, first call: 1.5 s traced, 0.7-1.1 s loaded). Cold or warm, a keyed
call runs the exported program, whose numbers equal the traced ``jax.jit`` program's bit
for bit (tested). The key (:func:`program_key`) holds the arguments' pytree with its
static fields, the leaves' shapes, dtypes and shardings, the static configuration,
:func:`code_version`, the CPU model, the ``XLA*`` variables and JAX's configuration; a
closure or a value shown by its address leaves the call unkeyed (traced). A file is read
only if it is this user's and names its own key (a stale or damaged one: traced instead).
The cache keeps at most ``FIXEDTIME_CACHE_MAX_BYTES`` (2 GB), oldest files out first.
"""

from __future__ import annotations

import ast
import contextlib
import hashlib
import importlib.metadata as metadata
import json
import os
import pickle
import platform
import re
import sys
import sysconfig
import threading
import time
import types
from functools import cache
from pathlib import Path
from typing import Any, NamedTuple

import jax

MAX_BYTES = 2 * 10**9
_LOCK = threading.Lock()


class Program(NamedTuple):
    run: Any  # jax.jit(exported.call), taking the arguments' leaves
    exported: Any  # jax.export.Exported
    out_tree: Any
    origin: str  # "stored" (read from its file) or "exported" (here)


_MEMORY: dict[str, Program | None] = {}  # key -> program (None: cannot be exported)
EXPORTED: list[str] = []  # the keys this process exported (traced), in order


class _Unkeyed(Exception):
    """A part of the program's inputs has no text that is the same in every process."""


def directory() -> Path | None:
    """Where the artifacts of this code version are stored (None: no store)."""
    root = jax.config.jax_compilation_cache_dir
    if not root or os.environ.get("FIXEDTIME_STORE_PROGRAMS", "1") == "0":
        return None
    return Path(root) / "programs" / code_version()[:16]


def call(fn: Any, args: tuple, static: Any) -> Any:
    """``fn(*args, static)`` for a ``jax.jit`` function whose last argument is static,
    through its exported program (traced as ``fn`` if it has no key or cannot export)."""
    program = _program(fn, args, static)
    if program is None:
        return fn(*args, static)
    return jax.tree_util.tree_unflatten(program.out_tree, program.run(*jax.tree.leaves(args)))


def compile(fn: Any, args: tuple, static: Any) -> str:  # noqa: A001
    """Compile ``fn(*args, static)``'s program (so JAX's persistent cache holds it) without
    running it; ``"stored"``, ``"exported"`` or ``"traced"`` (no store or no key)."""
    program = _program(fn, args, static)
    if program is None:
        fn.lower(*args, static).compile()
        return "traced"
    program.run.lower(*jax.tree.leaves(args)).compile()
    return program.origin


def output_shapes(fn: Any, args: tuple, static: Any) -> Any:
    """``fn.eval_shape(*args, static)``, from the exported program when there is one."""
    program = _program(fn, args, static)
    if program is None:
        return fn.eval_shape(*args, static)
    avals = [jax.ShapeDtypeStruct(a.shape, a.dtype) for a in program.exported.out_avals]
    return jax.tree_util.tree_unflatten(program.out_tree, avals)


def forget() -> None:
    """Drop the programs this process holds (its own and JAX's in-memory caches); the
    stored ones stay on disk."""
    with _LOCK:
        _MEMORY.clear()
    jax.clear_caches()


def _program(fn: Any, args: tuple, static: Any) -> Program | None:
    folder = directory()
    try:
        key = None if folder is None else program_key(fn, args, static)
    except _Unkeyed:
        key = None
    if key is None:
        return None
    with _LOCK:
        if key in _MEMORY:
            return _MEMORY[key]
    program = read_program(folder / key, key) or _export(fn, args, static, folder / key, key)
    with _LOCK:
        _MEMORY[key] = program
    return program


def _export(fn: Any, args: tuple, static: Any, path: Path, key: str) -> Program | None:
    leaves, tree = jax.tree_util.tree_flatten(args)
    out_trees = []

    def flat(*xs: Any) -> list:
        leaves_out, out_tree = jax.tree_util.tree_flatten(
            fn(*jax.tree_util.tree_unflatten(tree, xs), static)
        )
        out_trees.append(out_tree)
        return leaves_out

    try:
        exported = jax.export.export(jax.jit(flat))(*leaves)
    except Exception:  # noqa: BLE001 - not exportable (a callback, say): traced each call
        return None
    EXPORTED.append(key)
    with contextlib.suppress(Exception):  # not stored: the next process exports it again
        write_program(path, key, out_trees[0], exported.serialize())
    return Program(jax.jit(exported.call), exported, out_trees[0], "exported")


def read_program(path: Path, key: str) -> Program | None:
    """The program written to ``path`` under ``key``; None if there is none, or it is
    damaged, under another key, or not this user's."""
    try:
        if path.stat().st_uid != os.getuid():
            return None
        data = path.read_bytes()
        if data[:64] != key.encode():
            return None
        out_tree, blob = pickle.loads(data[64:])
        exported = jax.export.deserialize(bytearray(blob))
        return Program(jax.jit(exported.call), exported, out_tree, "stored")
    except Exception:  # noqa: BLE001 - none or damaged: trace instead
        return None


def write_program(path: Path, key: str, out_tree: Any, blob: bytes) -> None:
    """Write an artifact atomically (a reader sees all of it or nothing), owner-only, then
    keep the cache directory within its bound (:func:`evict`)."""
    tmp = path.with_name(f"{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    try:
        tmp.write_bytes(key.encode() + pickle.dumps((out_tree, bytes(blob))))
        tmp.chmod(0o600)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
    evict(Path(jax.config.jax_compilation_cache_dir))


def max_bytes() -> int:
    """The cache directory's bound: ``FIXEDTIME_CACHE_MAX_BYTES``, default 2 GB."""
    return int(os.environ.get("FIXEDTIME_CACHE_MAX_BYTES", MAX_BYTES))


def entries(root: Path) -> list[tuple[Path, os.stat_result]]:
    """Every file of the cache directory ``root`` (JAX's and the artifacts), oldest first."""
    found = [(p, p.stat()) for p in root.rglob("*") if p.is_file()] if root.is_dir() else []
    return sorted(found, key=lambda e: e[1].st_mtime)


def evict(root: Path, limit: int | None = None, older_than_s: float | None = None) -> int:
    """Remove the oldest files of ``root`` until it holds at most ``limit`` bytes (default
    :func:`max_bytes`), and every file older than ``older_than_s``; how many went."""
    found = entries(root)
    size, now, removed = sum(s.st_size for _, s in found), time.time(), 0
    limit = max_bytes() if limit is None else limit
    for path, stat in found:
        old = older_than_s is not None and now - stat.st_mtime > older_than_s
        if size <= limit and not old:
            continue
        path.unlink(missing_ok=True)
        size, removed = size - stat.st_size, removed + 1
    return removed


def program_key(fn: Any, args: tuple, static: Any) -> str:
    """sha256 of everything the program traced from ``fn(*args, static)`` depends on."""
    leaves, tree = jax.tree_util.tree_flatten(args)
    modules: set[str] = set()  # where the tree's classes and static functions are defined
    parts = {
        "fn": _name(getattr(fn, "__wrapped__", fn), modules),
        "tree": _describe_tree(tree, modules),
        "leaves": [_describe_leaf(x) for x in leaves],
        "static": _text(static, modules),
        "cpu": cpu_model(),
        "env": {k: v for k, v in sorted(os.environ.items()) if k.startswith("XLA")},
        "config": {k: repr(v) for k, v in sorted(jax.config.values.items())},
        "devices": [str(d) for d in jax.devices()],
    }
    parts["code"] = code_version(frozenset(modules))
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()


@cache
def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``, else the platform's processor)."""
    try:
        found = re.search(r"^model name\s*:\s*(.+)$", Path("/proc/cpuinfo").read_text(), re.M)
    except OSError:
        found = None
    return found.group(1).strip() if found else f"{platform.machine()} {platform.processor()}"


def _describe_tree(tree: Any, modules: set[str]) -> Any:
    children = [_describe_tree(c, modules) for c in tree.children()]
    data = tree.node_data()
    if data is None:  # a leaf
        return ["*", children]
    kind, aux = data
    return [_name(kind, modules), _text(aux, modules), children]


def _describe_leaf(x: Any) -> list:
    shape = getattr(x, "shape", None)
    if shape is None:  # a Python scalar (weakly typed)
        return [type(x).__name__]
    sharding = getattr(x, "sharding", None)
    weak = bool(getattr(x, "weak_type", False))
    return [list(shape), str(x.dtype), weak, repr(sharding) if sharding is not None else ""]


def _name(obj: Any, modules: set[str]) -> str:
    qual, module = getattr(obj, "__qualname__", None), getattr(obj, "__module__", None)
    if not qual or not module or "<" in qual or module in ("__main__", "__mp_main__"):
        raise _Unkeyed(repr(obj))  # a lambda, a closure or a script's: no stable name
    if isinstance(obj, types.FunctionType) and obj.__closure__:
        raise _Unkeyed(repr(obj))
    modules.add(module)
    return f"{module}.{qual}"


def _text(obj: Any, modules: set[str]) -> str:
    """A static value as text that is the same in every process."""
    if obj is None or isinstance(obj, (bool, int, float, str, bytes)):
        return repr(obj)
    if isinstance(obj, (tuple, list)):
        return f"{type(obj).__name__}(" + ",".join(_text(x, modules) for x in obj) + ")"
    if isinstance(obj, dict):
        items = (f"{_text(k, modules)}:{_text(v, modules)}" for k, v in obj.items())
        return "{" + ",".join(items) + "}"
    if isinstance(obj, (type, types.FunctionType, types.BuiltinFunctionType)):
        return _name(obj, modules)
    wrapped = getattr(obj, "__wrapped__", None)  # a jax.jit function: by what it wraps
    if isinstance(wrapped, types.FunctionType) and not isinstance(obj, types.MethodType):
        return _name(wrapped, modules)
    text = repr(obj)
    if " at 0x" in text or "object at" in text:
        raise _Unkeyed(text)
    return f"{_name(type(obj), modules)}:{text}"


@cache
def code_version(modules: frozenset[str] = frozenset()) -> str:
    """sha256 of the code a program runs: every source file of fixedtime; ``modules`` (a
    tree's classes and static functions) and what they import, recursively, by content
    outside the Python installation (a plugin and its helpers); and the name and version
    of every distribution fixedtime requires, jaxlib, and those ``modules`` import from
    site-packages (``importlib.metadata``). Once per process and set of modules: the code
    a process runs is the code it imported."""
    files, dists, tops = set(_package_files()), set(_required()), set()
    todo, seen = list(modules), set()
    while todo:
        name = todo.pop()
        path = getattr(sys.modules.get(name), "__file__", None)
        if name in seen or name.split(".")[0] == "fixedtime" or not path:
            continue
        seen.add(name)
        real = os.path.realpath(path)
        if real.startswith(_installed()):
            tops.add(name.split(".")[0])
            continue
        files.add(real)
        package = name if hasattr(sys.modules[name], "__path__") else name.rpartition(".")[0]
        todo.extend(_imports(real, package))
    if tops:
        by_top = metadata.packages_distributions()
        dists.update(d for t in tops for d in by_top.get(t, ()))
    h = hashlib.sha256(sys.version.encode())
    for dist in sorted(dists):
        h.update(f"{dist}=={_version(dist)}\0".encode())
    for path in sorted(files):
        h.update(path.encode() + b"\0" + _file_digest(path).encode())
    return h.hexdigest()


def _required() -> list[str]:
    try:
        reqs = [r for r in metadata.requires("fixedtime") or [] if "extra ==" not in r]
    except metadata.PackageNotFoundError:  # run from a source tree
        reqs = ["jax", "jaxlie", "numpy", "scipy"]
    return ["jaxlib", *(re.match(r"[A-Za-z0-9_.-]+", r).group(0) for r in reqs)]


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "none"


@cache
def _package_files() -> tuple[str, ...]:
    return tuple(str(p) for p in Path(__file__).resolve().parents[1].rglob("*.py"))


@cache
def _installed() -> tuple[str, ...]:
    """The Python installation's library folders (each ending in a separator)."""
    names = ("stdlib", "platstdlib", "purelib", "platlib")
    return tuple({os.path.realpath(sysconfig.get_paths()[k]) + os.sep for k in names})


def _imports(path: str, package: str) -> list[str]:
    """The modules a source file's import statements name (relative ones resolved)."""
    names: list[str] = []
    for node in ast.walk(ast.parse(Path(path).read_bytes())):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{parent}.{base}" if base else parent
            names += [base] + [f"{base}.{a.name}" for a in node.names]
    return names


def _file_digest(path: str) -> str:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return "missing"
