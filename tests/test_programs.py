"""Stored programs (sim/programs.py): a second process loads the exported loop instead of
tracing it, with the bits of the traced program; the key follows every input the trace
depends on; a stale or damaged file is never loaded; the cache keeps its size bound."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from typer.testing import CliRunner

from fixedtime.cli.cache import cache_app
from fixedtime.controllers.arm_tsm import ArmTSM
from fixedtime.core.pytree import replace
from fixedtime.scenarios.registry import prepare
from fixedtime.sim import programs
from fixedtime.sim.loop import _simulate_jit

FIG2 = "arm-admittance/fig2"

RUN = """
import hashlib, json
import jax
import numpy as np
from fixedtime.scenarios.registry import prepare
from fixedtime.sim import loop, programs
from fixedtime.sim.loop import carry_shapes, output_shapes, simulate

traces = []  # the closed loop's traces (the jitted programs call these only while tracing)
for name in ("_simulate", "initial_state"):
    untraced = getattr(loop, name)
    setattr(loop, name, lambda *a, f=untraced, **k: (traces.append(1), f(*a, **k))[1])
_, _, _, e = prepare("arm-admittance/fig2", "tsm", {"t_final": 0.073, "output_dt": 0.001})
shapes = output_shapes(e.loop, e.x0, e.config)
carry = carry_shapes(e.loop, e.x0)
out = simulate(e.loop, e.x0, e.config)
digest = hashlib.sha256()
for name in sorted(out.signals):
    digest.update(np.ascontiguousarray(np.asarray(out.signals[name])).tobytes())
folder = programs.directory()
print(json.dumps({"digest": digest.hexdigest(), "traced": len(traces),
                  "q_shape": list(shapes.signals["q"].shape),
                  "carry": [list(a.shape) for a in jax.tree_util.tree_leaves(carry)],
                  "stored": None if folder is None else len(list(folder.iterdir()))}))
"""


def _run(tmp_path, cache, store: bool = True) -> dict:
    script = tmp_path / "run.py"
    script.write_text(RUN)
    env = {**os.environ, "FIXEDTIME_JAX_CACHE": str(cache)}
    env["FIXEDTIME_STORE_PROGRAMS"] = "1" if store else "0"
    proc = subprocess.run(
        [sys.executable, str(script)], env=env, check=True, timeout=600, capture_output=True
    )
    return json.loads(proc.stdout.decode().strip().splitlines()[-1])


def test_a_second_process_loads_the_program_with_the_traced_programs_bits(tmp_path):
    """The first process exports and stores the loop and its carry's shapes; the second
    traces nothing (the layout's shapes come from the artifacts too); both give the
    signals of the plain traced ``jax.jit`` program (no store), bit for bit."""
    cache = tmp_path / "cache"
    first = _run(tmp_path, cache)
    assert first["traced"] > 0 and first["stored"] == 2, first
    second = _run(tmp_path, cache)
    assert second["traced"] == 0, second
    assert second["q_shape"] == first["q_shape"] == [74, 2]
    assert second["carry"] == first["carry"] and [4] in first["carry"], second
    traced = _run(tmp_path, tmp_path / "other", store=False)
    assert traced["traced"] > 0 and traced["stored"] is None, traced
    assert first["digest"] == second["digest"] == traced["digest"]


def _key(loop, x0, cfg) -> str:
    return programs.program_key(_simulate_jit, (loop, jnp.asarray(x0, dtype=float)), cfg)


@pytest.fixture
def fig2():
    return prepare(FIG2, "tsm", {"t_final": 0.01})[3]


@pytest.fixture
def fresh(monkeypatch):
    """A new process's view: no code version or program held from before (and none after)."""
    monkeypatch.setattr(programs, "_MEMORY", {})
    programs.code_version.cache_clear()
    yield
    programs.code_version.cache_clear()


def test_the_key_follows_static_fields_shapes_and_the_config(fig2):
    e = fig2
    base = _key(e.loop, e.x0, e.config)
    assert base == _key(e.loop, e.x0, e.config)  # stable
    # a data leaf's value is an argument of the program, not part of it
    moved = jax.tree_util.tree_map(lambda a: a * 1.01, e.loop)
    assert _key(moved, e.x0, e.config) == base
    # a static field (the switching function), the config and a shape are
    sat = replace(e.loop, controller=ArmTSM(switching="sat"))
    assert _key(sat, e.x0, e.config) != base
    assert _key(e.loop, e.x0, replace(e.config, t_final=0.2)) != base
    assert _key(e.loop, np.zeros(5), e.config) != base


@pytest.mark.parametrize("dist", ["jaxlie", "numpy", "jax", "jaxlib"])
def test_the_key_follows_a_traced_distributions_version(fig2, fresh, monkeypatch, dist):
    import importlib.metadata

    base = _key(fig2.loop, fig2.x0, fig2.config)
    real = importlib.metadata.version
    monkeypatch.setattr(importlib.metadata, "version", lambda d: "99.0" if d == dist else real(d))
    programs.code_version.cache_clear()
    assert _key(fig2.loop, fig2.x0, fig2.config) != base


def test_the_key_follows_the_cpu_model_and_the_xla_flags(fig2, monkeypatch):
    base = _key(fig2.loop, fig2.x0, fig2.config)
    monkeypatch.setattr(programs, "cpu_model", lambda: "another CPU")
    assert _key(fig2.loop, fig2.x0, fig2.config) != base
    monkeypatch.undo()
    assert _key(fig2.loop, fig2.x0, fig2.config) == base
    flags = os.environ.get("XLA_FLAGS", "")
    monkeypatch.setenv("XLA_FLAGS", f"{flags} --xla_cpu_enable_fast_math=true".strip())
    assert _key(fig2.loop, fig2.x0, fig2.config) != base


def test_the_key_follows_the_packages_code(fig2, fresh, monkeypatch, tmp_path):
    """Any source file of fixedtime is in the key (here one more, then edited)."""
    extra = tmp_path / "extra.py"
    extra.write_text("X = 1\n")
    files = (*programs._package_files(), str(extra))
    monkeypatch.setattr(programs, "_package_files", lambda: files)
    before = _key(fig2.loop, fig2.x0, fig2.config)
    extra.write_text("X = 2\n")
    programs.code_version.cache_clear()
    assert _key(fig2.loop, fig2.x0, fig2.config) != before


def test_a_closure_in_a_static_field_is_not_keyed(fig2):
    """A closure's text is not the same in every process (and its captured values are not
    in it): such a call is traced as before, never looked up."""
    scale = 2.0
    loop = replace(fig2.loop, error=lambda r, y: scale * (r - y))
    with pytest.raises(programs._Unkeyed):
        _key(loop, fig2.x0, fig2.config)


def test_the_key_follows_a_plugins_source_and_its_helpers(fig2, fresh, tmp_path, monkeypatch):
    """A static function from a plugin module keys that module's file and the helper it
    imports: editing the helper changes the key; a module nothing in the tree uses does
    not (another process that imported it, or not, keys the program alike)."""
    (tmp_path / "keys_helper.py").write_text("GAIN = 1.0\n")
    (tmp_path / "keys_plugin.py").write_text(
        "from keys_helper import GAIN\n\ndef error(ref, y):\n    return GAIN * (ref.q - y.q)\n"
    )
    (tmp_path / "keys_unused.py").write_text("X = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import keys_plugin
    import keys_unused  # noqa: F401

    loop = replace(fig2.loop, error=keys_plugin.error)
    before = _key(loop, fig2.x0, fig2.config)
    (tmp_path / "keys_unused.py").write_text("X = 2\n")
    (tmp_path / "keys_helper.py").write_text("GAIN = 2.0\n")
    assert _key(loop, fig2.x0, fig2.config) == before  # once a process: the code it imported
    programs.code_version.cache_clear()  # as a new process that imports the edited files
    monkeypatch.delitem(sys.modules, "keys_unused")
    assert _key(loop, fig2.x0, fig2.config) != before
    (tmp_path / "keys_helper.py").write_text("GAIN = 1.0\n")
    programs.code_version.cache_clear()
    assert _key(loop, fig2.x0, fig2.config) == before  # the unused module is not in it
    for name in ("keys_helper", "keys_plugin"):
        monkeypatch.delitem(sys.modules, name)


@pytest.fixture
def store(tmp_path, monkeypatch, fresh):
    """The compile cache in ``tmp_path`` (programs under ``programs/``)."""
    was = jax.config.jax_compilation_cache_dir
    jax.config.update("jax_compilation_cache_dir", str(tmp_path))
    monkeypatch.delenv("FIXEDTIME_STORE_PROGRAMS", raising=False)
    yield tmp_path
    jax.config.update("jax_compilation_cache_dir", was)


def test_switched_off_stores_nothing(store, monkeypatch):
    monkeypatch.setenv("FIXEDTIME_STORE_PROGRAMS", "0")
    assert programs.directory() is None
    monkeypatch.delenv("FIXEDTIME_STORE_PROGRAMS")
    assert programs.directory().parent == store / "programs"


def test_a_damaged_or_foreign_file_is_not_loaded(store, fig2):
    """A damaged file under a program's key, or one that holds another key's program, is
    not loaded: the call traces (exports) and gives the traced program's numbers."""
    args = (fig2.loop, jnp.asarray(fig2.x0, dtype=float))
    ref = _simulate_jit(*args, fig2.config)
    key = programs.program_key(_simulate_jit, args, fig2.config)
    path = programs.directory() / key
    assert programs.compile(_simulate_jit, args, fig2.config) == "exported"
    good = path.read_bytes()
    assert programs.read_program(path, key) is not None
    path.write_bytes(good[:-100])  # truncated
    assert programs.read_program(path, key) is None
    path.write_bytes(("0" * 64).encode() + good[64:])  # another key's
    assert programs.read_program(path, key) is None
    programs.forget()
    out = programs.call(_simulate_jit, args, fig2.config)
    assert programs._MEMORY[key].origin == "exported"
    for a, b in zip(jax.tree.leaves(out), jax.tree.leaves(ref), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_a_stale_entry_is_never_loaded(store, fig2, monkeypatch):
    """After a traced dependency's upgrade the old artifact (another code version) is not
    read: the program is exported again, into the new version's folder."""
    import importlib.metadata

    args = (fig2.loop, jnp.asarray(fig2.x0, dtype=float))
    assert programs.compile(_simulate_jit, args, fig2.config) == "exported"
    old = programs.directory()
    programs.forget()
    assert programs.compile(_simulate_jit, args, fig2.config) == "stored"
    real = importlib.metadata.version
    monkeypatch.setattr(
        importlib.metadata, "version", lambda d: "99.0" if d == "jaxlie" else real(d)
    )
    programs.code_version.cache_clear()
    programs.forget()
    assert programs.directory() != old
    assert programs.compile(_simulate_jit, args, fig2.config) == "exported"
    assert len(list(programs.directory().iterdir())) == 1 and len(list(old.iterdir())) == 1


def test_forget_drops_what_the_process_holds_and_keeps_the_files(store, fig2):
    args = (fig2.loop, jnp.asarray(fig2.x0, dtype=float))
    assert programs.compile(_simulate_jit, args, fig2.config) == "exported"
    held = next(iter(programs._MEMORY.values()))
    assert programs.compile(_simulate_jit, args, fig2.config) == "exported"  # held
    programs.forget()
    assert programs._MEMORY == {}
    assert programs.compile(_simulate_jit, args, fig2.config) == "stored"
    assert next(iter(programs._MEMORY.values())) is not held


def _files(root, sizes: dict[str, int]) -> None:
    """Files of ``sizes`` bytes, the first the oldest, 100 s apart."""
    now = time.time()
    for i, (name, size) in enumerate(sizes.items()):
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"x" * size)
        os.utime(path, (now - 1000 + 100 * i, now - 1000 + 100 * i))


def test_eviction_keeps_the_bound_oldest_first(tmp_path, monkeypatch):
    _files(tmp_path, {"a-cache": 400, "programs/v1/k1": 300, "b-cache": 200, "programs/v2/k2": 100})
    assert programs.evict(tmp_path, limit=350) == 2  # 1000 bytes: the two oldest go
    left = {p.name for p, _ in programs.entries(tmp_path)}
    assert left == {"b-cache", "k2"}
    monkeypatch.setenv("FIXEDTIME_CACHE_MAX_BYTES", "150")
    assert programs.max_bytes() == 150
    assert programs.evict(tmp_path) == 1 and [p.name for p, _ in programs.entries(tmp_path)] == [
        "k2"
    ]


def test_a_write_keeps_the_cache_within_its_bound(store, fig2, monkeypatch):
    """A new artifact (~80 kB) pushes the cache over its bound: the older file goes."""
    _files(store, {"old-cache": 990_000})
    monkeypatch.setenv("FIXEDTIME_CACHE_MAX_BYTES", "1000000")
    args = (fig2.loop, jnp.asarray(fig2.x0, dtype=float))
    key = programs.program_key(_simulate_jit, args, fig2.config)
    assert programs.compile(_simulate_jit, args, fig2.config) == "exported"
    assert not (store / "old-cache").exists() and (programs.directory() / key).exists()


def test_cache_info_and_clear_older_than(store, monkeypatch):
    _files(store, {"a-cache": 1000, "programs/0123456789abcdef/k1": 2000, "b-cache": 3000})
    runner = CliRunner()
    res = runner.invoke(cache_app, ["info"])
    assert res.exit_code == 0, res.output
    assert str(store) in res.output and "3 files" in res.output
    assert "code 0123456789abcdef: 1 files, 0.0 MB" in res.output
    assert "XLA (JAX's): 2 files" in res.output
    res = runner.invoke(cache_app, ["clear", "--older-than", "950s"])  # a-cache: 1000 s old
    assert res.exit_code == 0 and "removed 1 files" in res.output, res.output
    assert not (store / "a-cache").exists() and (store / "b-cache").exists()
    assert runner.invoke(cache_app, ["clear", "--older-than", "soon"]).exit_code != 0
    res = runner.invoke(cache_app, ["clear"])
    assert res.exit_code == 0 and "removed 2 files" in res.output, res.output
    assert programs.entries(store) == [] and not (store / "programs" / "0123456789abcdef").exists()
