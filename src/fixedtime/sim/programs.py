"""Compiled simulation programs kept on disk, so that a second run neither traces nor lowers.

JAX's persistent compilation cache (enabled in ``fixedtime/__init__.py``) saves XLA's
compile, but its key is the lowered module: every process still traces the closed loop
and lowers it before it can look the program up. For the arm paper's warm reproduction
that was 18 of its 83 s (py-spy: ``trace_to_jaxpr`` and the MLIR lowering, once per
program), and more for the larger plants.

Here a program XLA compiled in this process is also written, serialized
(``jax.experimental.serialize_executable``), under a key of everything the traced program
depends on, and a later call with the same key loads it instead of tracing:

- the arguments' pytree structure with every static field (functions by module and
  qualified name; a value whose text depends on the process, such as a closure or an
  object shown by its address, makes the call unkeyed, so it is traced as before);
- each leaf's shape, dtype and sharding, and the static configuration (``SimConfig``);
- the source of fixedtime, and of the modules that define the tree's classes and static
  functions, with what they import, where these lie outside the Python installation and
  its site-packages (a plugin and its helpers); jax and jaxlib's versions, the XLA and
  fixedtime environment variables, JAX's configuration and devices.

A loaded program is the same executable, so every result is the same, bit for bit
(tested). Only a program XLA compiled here serializes whole (one read from JAX's cache
serializes without its kernels; see ``fixedtime.batch.ahead``), so a program first
compiled before this store existed is stored the next time XLA compiles it. The output
shapes of a program that is only planned, never run (``output_shapes``), are stored the
same way. The files live in ``programs/`` of the compile cache directory
(``FIXEDTIME_JAX_CACHE``; empty disables both), readable by their owner only.

The key is the code as it is on disk, as ``jax.jit``'s own cache is the code as it was
first traced: a function or constant replaced at run time (a monkeypatch) is not seen.
``FIXEDTIME_STORE_PROGRAMS=0`` traces every program, as before this store.
"""

from __future__ import annotations

import ast
import contextlib
import hashlib
import json
import os
import pickle
import sys
import sysconfig
import threading
import types
import zlib
from collections.abc import Callable, Iterator
from functools import cache
from pathlib import Path
from typing import Any

import jax

_CACHE_HIT = "/jax/compilation_cache/cache_hits"  # jax.monitoring's events
_COMPILED = "/jax/core/compile/backend_compile_duration"  # a compile or a cache read
_LOCK = threading.Lock()
_MEMORY: dict[str, tuple[Any, str]] = {}  # key -> (jax.stages.Compiled, "stored" or "cache")


class _Unkeyed(Exception):
    """A part of the program's inputs has no text that is the same in every process."""


def directory() -> Path | None:
    """Where programs are stored (None: off, with the compile cache or by
    ``FIXEDTIME_STORE_PROGRAMS=0``)."""
    root = jax.config.jax_compilation_cache_dir
    if not root or os.environ.get("FIXEDTIME_STORE_PROGRAMS", "1") == "0":
        return None
    return Path(root) / "programs"


@contextlib.contextmanager
def watch_compile() -> Iterator[set[str]]:
    """The jax.monitoring events this thread records inside the block."""
    seen: set[str] = set()
    me = threading.current_thread()

    def listen(event: str, *_: Any, **__: Any) -> None:
        if threading.current_thread() is me:
            seen.add(event)

    jax.monitoring.register_event_listener(listen)
    jax.monitoring.register_event_duration_secs_listener(listen)
    try:
        yield seen
    finally:
        jax.monitoring.unregister_event_listener(listen)
        jax.monitoring.unregister_event_duration_listener(listen)


def compiled_here(seen: set[str]) -> bool:
    """The events of :func:`watch_compile` say XLA compiled the program (not read from JAX's
    cache): only then does it serialize whole."""
    return _COMPILED in seen and _CACHE_HIT not in seen


def call(fn: Any, args: tuple, static: Any) -> Any:
    """``fn(*args, static)`` for a ``jax.jit`` function whose last argument is static,
    through the stored program when there is one (stored after a compile otherwise)."""
    key = _key(fn, args, static)
    if key is None:
        return fn(*args, static)
    return _compile(fn, args, static, key)[0](*args)


def compile(  # noqa: A001
    fn: Any, args: tuple, static: Any, traced: Callable[[], None] | None = None
) -> tuple[Any, str]:
    """The program of ``fn(*args, static)`` and where it came from: ``"stored"`` (this
    module), ``"compiled"`` (by XLA here; stored, and it serializes whole) or ``"cache"``
    (JAX's persistent cache). ``traced()`` is called once the trace is done (or not
    needed), before XLA compiles."""
    return _compile(fn, args, static, _key(fn, args, static), traced)


def output_shapes(fn: Any, args: tuple, static: Any) -> Any:
    """``fn.eval_shape(*args, static)``, from the stored program or the stored shapes when
    there is one (no trace); shapes traced here are stored beside the programs (a program
    only its shapes are asked of, such as a batch's one-trial layout, is never compiled)."""
    key = _key(fn, args, static)
    found = None if key is None else _lookup(key)
    if found is not None:
        return found[0].out_info
    folder = directory()
    path = None if key is None or folder is None else folder / f"{key}.shapes"
    shapes = None if path is None else _read(path)
    if shapes is None:
        shapes = fn.eval_shape(*args, static)
        if path is not None:
            _write(path, shapes)
    return shapes


def has(fn: Any, args: tuple, static: Any) -> bool:
    """A program for ``fn(*args, static)`` is loaded or stored (a call does not trace)."""
    key = _key(fn, args, static)
    return key is not None and _lookup(key) is not None


def forget() -> None:
    """Drop the programs this process holds (its own and JAX's in-memory caches): a
    process that moves on to other work (another paper) keeps no executable it will not
    run again. The stored ones stay on disk."""
    with _LOCK:
        _MEMORY.clear()
    jax.clear_caches()


def _key(fn: Any, args: tuple, static: Any) -> str | None:
    if directory() is None:
        return None
    try:
        return program_key(fn, args, static)
    except _Unkeyed:
        return None


def _lookup(key: str) -> tuple[Any, str] | None:
    """(program, where it came from) in this process's memory, else from its file."""
    with _LOCK:
        found = _MEMORY.get(key)
    folder = directory()
    if found is None and folder is not None:
        program = read_program(folder / f"{key}.program")
        if program is not None:
            found = (program, "stored")
            with _LOCK:
                _MEMORY[key] = found
    return found


def _compile(
    fn: Any, args: tuple, static: Any, key: str | None, traced: Callable[[], None] | None = None
) -> tuple[Any, str]:
    found = None if key is None else _lookup(key)
    if found is not None:
        if traced is not None:
            traced()
        return found
    with watch_compile() as seen:
        lowered = fn.lower(*args, static)
        if traced is not None:
            traced()
        program = lowered.compile()
    source = "compiled" if compiled_here(seen) else "cache"
    folder = directory()
    if key is not None and folder is not None:
        stored = source == "compiled" and write_program(folder / f"{key}.program", program)
        with _LOCK:  # a later call takes it from memory, as stored or as JAX's
            _MEMORY[key] = (program, "stored" if stored else "cache")
    return program, source


def read_program(path: Path) -> Any:
    """The program :func:`write_program` wrote to ``path`` (a ``jax.stages.Compiled``), or
    None if there is none, or it is damaged or not this user's."""
    from jax.experimental.serialize_executable import deserialize_and_load

    found = _read(path)
    try:
        (executable, in_tree, out_tree), device_ids = found
        by_id = {d.id: d for d in jax.devices()}
        devices = [by_id[i] for i in device_ids]  # the devices it was compiled for
        return deserialize_and_load(executable, in_tree, out_tree, execution_devices=devices)
    except Exception:  # noqa: BLE001 - none, damaged or foreign: trace and compile instead
        return None


def write_program(path: Path, program: Any) -> bool:
    """Write ``program`` (compiled by XLA in this process) to ``path`` atomically, readable
    by its owner only; whether it was written."""
    from jax.experimental.serialize_executable import serialize

    try:
        devices = [d.id for d in program.runtime_executable().local_devices()]
        found = (serialize(program), devices)
    except Exception:  # noqa: BLE001 - not stored: the next run traces, as without a store
        return False
    return _write(path, found)


def _read(path: Path) -> Any:
    """What :func:`_write` pickled to ``path``; None if there is none, or it is damaged or
    not this user's (only this user's own files are unpickled)."""
    try:
        if path.stat().st_uid != os.getuid():
            return None
        return pickle.loads(zlib.decompress(path.read_bytes()))
    except Exception:  # noqa: BLE001 - none or damaged: trace instead
        return None


def _write(path: Path, obj: Any) -> bool:
    """Pickle ``obj`` to ``path`` (zlib level 1: a fifth of a program's size) atomically,
    readable by its owner only; whether it was written."""
    tmp = path.with_name(f"{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        tmp.write_bytes(zlib.compress(pickle.dumps(obj), 1))
        tmp.chmod(0o600)
        tmp.replace(path)  # a reader sees all of it or nothing
        return True
    except Exception:  # noqa: BLE001 - not stored: the next run traces, as without a store
        with contextlib.suppress(OSError):
            tmp.unlink()
        return False


def program_key(fn: Any, args: tuple, static: Any) -> str:
    """sha256 of everything the program traced from ``fn(*args, static)`` depends on."""
    leaves, tree = jax.tree_util.tree_flatten(args)
    modules: set[str] = set()  # where the tree's classes and static functions are defined
    parts = {
        "fn": _name(getattr(fn, "__wrapped__", fn), modules),
        "tree": _describe_tree(tree, modules),
        "leaves": [_describe_leaf(x) for x in leaves],
        "static": _text(static, modules),
        "versions": [jax.__version__, _jaxlib_version()],
        "env": {k: v for k, v in sorted(os.environ.items()) if k.startswith(("XLA", "FIXEDTIME"))},
        "config": {k: repr(v) for k, v in sorted(jax.config.values.items())},
        "devices": [str(d) for d in jax.devices()],
    }
    parts["code"] = _code_digest(frozenset(modules))
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()


def _jaxlib_version() -> str:
    import jaxlib

    return jaxlib.__version__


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
    qual = getattr(obj, "__qualname__", None)
    module = getattr(obj, "__module__", None)
    if not qual or not module or "<" in qual or module in _SCRIPTS:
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


_SCRIPTS = ("__main__", "__mp_main__")  # a script's or notebook's own module


@cache
def _code_digest(modules: frozenset[str]) -> str:
    """sha256 of every source file of fixedtime, and of ``modules`` and what they import
    (their import statements, recursively) where these lie outside the Python installation
    and its site-packages (a plugin and its helpers), by path. The same in every process
    that keys the same program, whatever else it imported. Once per process (and set of
    modules), as near the import as the first program: the code a process runs is the
    code it imported, so a file edited later must not key the old code's programs."""
    files = set(_package_files())
    todo, seen = list(modules), set()
    while todo:
        name = todo.pop()
        module = sys.modules.get(name)
        path = getattr(module, "__file__", None)
        if name in seen or name.split(".")[0] == "fixedtime" or not path:
            continue
        seen.add(name)
        real = os.path.realpath(path)
        if real.startswith(_installed()):
            continue
        files.add(real)
        package = name if hasattr(module, "__path__") else name.rpartition(".")[0]
        todo.extend(_imports(real, package))
    h = hashlib.sha256()
    for path in sorted(files):
        h.update(path.encode() + b"\0" + _file_digest(path).encode())
    return h.hexdigest()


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
