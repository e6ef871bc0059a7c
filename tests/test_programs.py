"""Stored programs (sim/programs.py): a second process loads the compiled loop instead of
tracing it, with the same bits; the key follows every input the trace depends on."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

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
digest = hashlib.sha256()
if RUN:
    out = simulate(e.loop, e.x0, e.config)
    for name in sorted(out.signals):
        digest.update(np.ascontiguousarray(np.asarray(out.signals[name])).tobytes())
print(json.dumps({"digest": digest.hexdigest(), "traced": len(traces),
                  "q_shape": list(shapes.signals["q"].shape),
                  "carry": [list(a.shape) for a in jax.tree_util.tree_leaves(carry)],
                  "stored": len(list(programs.directory().glob("*.program"))),
                  "shapes": len(list(programs.directory().glob("*.shapes")))}))
"""


def _run(tmp_path, cache, run: bool = True) -> dict:
    script = tmp_path / "run.py"
    script.write_text(f"RUN = {run}\n{RUN}")
    env = {**os.environ, "FIXEDTIME_JAX_CACHE": str(cache)}
    proc = subprocess.run(
        [sys.executable, str(script)], env=env, check=True, timeout=600, capture_output=True
    )
    return json.loads(proc.stdout.decode().strip().splitlines()[-1])


def test_a_second_process_loads_the_program_and_gets_the_same_bits(tmp_path):
    """The first process traces, compiles and stores; the second traces nothing (no jaxpr
    trace event, the layout's shapes from the stored program too) and its signals equal
    the first's bit for bit."""
    cache = tmp_path / "cache"
    first = _run(tmp_path, cache)
    assert first["traced"] > 0 and first["stored"] == 1, first
    second = _run(tmp_path, cache)
    assert second["traced"] == 0, second
    assert second["digest"] == first["digest"]
    assert second["q_shape"] == first["q_shape"] == [74, 2]


def test_shapes_asked_for_alone_are_stored_and_not_traced_again(tmp_path):
    """A program that is only planned (a batch's one-trial layout) is never compiled: its
    output shapes are stored instead, and a second process reads them without a trace."""
    cache = tmp_path / "cache"
    first = _run(tmp_path, cache, run=False)
    assert first["traced"] > 0 and first["stored"] == 0, first
    assert first["shapes"] == 2, first  # the log's and the scan carry's (the plan's)
    second = _run(tmp_path, cache, run=False)
    assert second["traced"] == 0 and second["q_shape"] == first["q_shape"] == [74, 2], second
    assert second["carry"] == first["carry"] and [4] in first["carry"], second


def _key(loop, x0, cfg) -> str:
    return programs.program_key(_simulate_jit, (loop, jnp.asarray(x0, dtype=float)), cfg)


def test_the_key_follows_static_fields_shapes_and_the_config():
    _, _, _, e = prepare(FIG2, "tsm", {"t_final": 0.1})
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


def test_a_closure_in_a_static_field_is_not_keyed():
    """A closure's text is not the same in every process (and its captured values are not
    in it): such a call is traced as before, never looked up."""
    _, _, _, e = prepare(FIG2, "tsm", {"t_final": 0.1})
    scale = 2.0
    loop = replace(e.loop, error=lambda r, y: scale * (r - y))
    with pytest.raises(programs._Unkeyed):
        _key(loop, e.x0, e.config)


def test_the_key_follows_a_plugins_source_and_its_helpers(tmp_path, monkeypatch):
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

    _, _, _, e = prepare(FIG2, "tsm", {"t_final": 0.1})
    loop = replace(e.loop, error=keys_plugin.error)
    before = _key(loop, e.x0, e.config)
    (tmp_path / "keys_unused.py").write_text("X = 2\n")
    (tmp_path / "keys_helper.py").write_text("GAIN = 2.0\n")
    assert _key(loop, e.x0, e.config) == before  # once a process: the code it imported
    programs._code_digest.cache_clear()  # as a new process that imports the edited files
    monkeypatch.delitem(sys.modules, "keys_unused")
    assert _key(loop, e.x0, e.config) != before
    (tmp_path / "keys_helper.py").write_text("GAIN = 1.0\n")
    programs._code_digest.cache_clear()
    assert _key(loop, e.x0, e.config) == before  # the unused module is not in it
    for name in ("keys_helper", "keys_plugin"):
        monkeypatch.delitem(sys.modules, name)
    programs._code_digest.cache_clear()


def test_switched_off_and_damaged_files_trace_as_before(tmp_path, monkeypatch):
    """``FIXEDTIME_STORE_PROGRAMS=0`` (or no compile cache) means no store; a damaged file
    under a program's key is not loaded (the call traces and compiles instead)."""
    monkeypatch.setenv("FIXEDTIME_STORE_PROGRAMS", "0")
    assert programs.directory() is None
    monkeypatch.delenv("FIXEDTIME_STORE_PROGRAMS")
    monkeypatch.setattr(programs, "directory", lambda: tmp_path)
    monkeypatch.setattr(programs, "_MEMORY", {})  # nothing loaded by earlier tests
    _, _, _, e = prepare(FIG2, "tsm", {"t_final": 0.1})
    key = _key(e.loop, e.x0, e.config)
    (tmp_path / f"{key}.program").write_bytes(b"not a program")
    assert programs.read_program(tmp_path / f"{key}.program") is None
    assert not programs.has(_simulate_jit, (e.loop, jnp.asarray(e.x0, dtype=float)), e.config)


def test_forget_drops_what_the_process_holds_and_keeps_the_files(tmp_path, monkeypatch):
    """After :func:`programs.forget` (a reproduction process between papers) a program is
    read again from its file, not held from before. JAX's persistent cache is off for the
    test, so that the first compile is XLA's (and stored) however often the test ran."""
    monkeypatch.setattr(programs, "directory", lambda: tmp_path)
    monkeypatch.setattr(programs, "_MEMORY", {})
    _, _, _, e = prepare(FIG2, "tsm", {"t_final": 0.01})
    args = (e.loop, jnp.asarray(e.x0, dtype=float))
    was = jax.config.jax_enable_compilation_cache
    jax.config.update("jax_enable_compilation_cache", False)
    try:
        first, source = programs.compile(_simulate_jit, args, e.config)
        assert source == "compiled"
        assert programs.compile(_simulate_jit, args, e.config)[0] is first  # held
        programs.forget()
        assert programs._MEMORY == {}
        again, origin = programs.compile(_simulate_jit, args, e.config)
    finally:
        jax.config.update("jax_enable_compilation_cache", was)
    assert origin == "stored" and again is not first
