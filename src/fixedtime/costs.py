"""What a run will cost, before it runs: steps, samples, channels, memory, disk and time.

The counts come from the :class:`~fixedtime.sim.loop.SimConfig`; the channels and their
sizes from :func:`~fixedtime.sim.loop.output_shapes` (``jax.eval_shape``: nothing is
compiled) assembled into a three-sample Dataset exactly as a run assembles its own (the
scenario's ``derive`` hook included), then scaled to the run's number of samples. The
time comes from a short timed probe: the same program on a horizon of a few hundred
steps, run twice (compile + run, then run alone), extrapolated linearly.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import jax
import numpy as np

from fixedtime.scenarios.registry import Experiment, Scenario
from fixedtime.settings import SettingError
from fixedtime.sim.loop import SimConfig, carry_shapes, output_shapes, simulate, simulate_batch
from fixedtime.sim.results import to_dataset

PROBE_STEPS = 256  # outer steps (dt, or control_dt in sampled mode) of the timed probe
TEMPLATE_SAMPLES = 3


@dataclass(frozen=True)
class Channel:
    """A logged signal: ``shape`` of one sample of one trial (``()`` for a scalar)."""

    name: str
    shape: tuple[int, ...]
    dtype: str

    @property
    def size(self) -> int:
        return math.prod(self.shape)


@dataclass(frozen=True)
class Probe:
    """Timing of the short probe: ``first_s`` compile + run, ``second_s`` run alone."""

    steps: int  # outer steps simulated by one probe run
    lanes: int  # trials simulated together by one probe run
    first_s: float  # compile + one run
    second_s: float  # one run, compiled (median of the repeats)

    @property
    def compile_s(self) -> float:
        return max(0.0, self.first_s - self.second_s)

    @property
    def per_step_s(self) -> float:
        """Seconds per outer step of one probe run (all its lanes together)."""
        return self.second_s / self.steps


@dataclass(frozen=True)
class Plan:
    """The cost of a command, estimated without running it (see :func:`plan_run`)."""

    command: str
    scenario: str
    controllers: tuple[str, ...]
    config: SimConfig
    trials: int  # per controller
    steps: int  # integration steps (of dt) per trial
    control_samples: int | None  # sampled mode: controller updates per trial
    output_samples: int
    channels: tuple[Channel, ...]
    log_bytes: int  # the in-memory log of everything the command holds at once
    carry_bytes: int  # the scan's carried state (x, z, r and flags), every trial in memory
    memory_bytes: int  # what must fit at once: log, carry and the copies made assembling it
    file_bytes: int
    file_kind: str
    shrink: tuple[str, ...]  # the keys and options that make it smaller
    time_s: float | None = None
    time_note: str = ""
    probe: Probe | None = None
    parallel: int = 1
    notes: tuple[str, ...] = ()
    parts: tuple[Plan, ...] = field(default=())  # compare: one plan per controller

    @property
    def channel_values(self) -> int:
        """Numbers logged per output sample of one trial."""
        return sum(c.size for c in self.channels)

    def to_json(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "command": self.command,
            "scenario": self.scenario,
            "controllers": list(self.controllers),
            "sim_config": dataclasses.asdict(self.config),
            "trials": self.trials,
            "integration_steps": self.steps,
            "control_samples": self.control_samples,
            "output_samples": self.output_samples,
            "channels": [{"name": c.name, "shape": list(c.shape)} for c in self.channels],
            "values_per_sample": self.channel_values,
            "log_bytes": self.log_bytes,
            "carry_bytes": self.carry_bytes,
            "memory_bytes": self.memory_bytes,
            "file_bytes": self.file_bytes,
            "file_kind": self.file_kind,
            "time_s": self.time_s,
            "time_note": self.time_note,
            "parallel": self.parallel,
            "shrink": list(self.shrink),
            "notes": list(self.notes),
        }
        if self.probe is not None:
            d["probe"] = {**dataclasses.asdict(self.probe), "compile_s": self.probe.compile_s}
        if self.parts:
            d["parts"] = [p.to_json() for p in self.parts]
        return d

    def text(self) -> str:
        c = self.config
        lines = [f"plan: {self.command} {self.scenario} ({', '.join(self.controllers)})"]
        grid = f"t_final {c.t_final:g} s, dt {c.dt:g} s, output_dt {c.out_dt:g} s"
        if c.mode == "sampled":
            grid += f", control_dt {c.control_dt:g} s"
        lines.append(f"  time grid       {grid} ({c.mode}, {c.method})")
        lines.append(f"  trials          {self.trials}" + (" per controller" if self.parts else ""))
        lines.append(f"  steps           {self.steps:,} integration steps per trial")
        if self.control_samples is not None:
            lines.append(f"                  {self.control_samples:,} controller samples")
        lines.append(f"  output samples  {self.output_samples:,} per trial")
        chans = ", ".join(f"{ch.name}{list(ch.shape) if ch.shape else ''}" for ch in self.channels)
        lines.append(
            f"  channels        {len(self.channels)} ({self.channel_values} values): {chans}"
        )
        lines.append(
            f"  memory          {human_bytes(self.memory_bytes)} (log {human_bytes(self.log_bytes)}"
            f" float64, carried state {human_bytes(self.carry_bytes)})"
        )
        lines.append(f"  {self.file_kind:<15} {human_bytes(self.file_bytes)}")
        if self.time_s is not None:
            lines.append(f"  time            ~{_seconds(self.time_s)} ({self.time_note})")
        for n in self.notes:
            lines.append(f"  note: {n}")
        lines.append(f"  smaller with    {', '.join(self.shrink)}")
        return "\n".join(lines)


def human_bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.3g} {unit}"
        n /= 1024
    raise AssertionError  # pragma: no cover


def _seconds(s: float) -> str:
    from fixedtime.progress import format_seconds

    return f"{s:.2g} s" if s < 10 else format_seconds(s)


# ----------------------------------------------------------------------------- counts


def step_counts(cfg: SimConfig) -> tuple[int, int | None, int]:
    """(integration steps of dt, controller samples or None, output samples) per trial."""
    outer = (cfg.n_outputs - 1) * cfg.steps_per_output
    if cfg.mode == "sampled":
        return outer * cfg.substeps, outer, cfg.n_outputs
    return outer, None, cfg.n_outputs


def short_config(cfg: SimConfig, outputs: int) -> SimConfig:
    """``cfg`` cut to ``outputs`` output samples (same steps, same program shape)."""
    outputs = max(2, min(outputs, cfg.n_outputs))
    return dataclasses.replace(cfg, t_final=cfg.t0 + (outputs - 1) * cfg.out_dt)


def _first(exp: Experiment) -> tuple[Any, np.ndarray, int]:
    """(loop, x0, trials) of the experiment's first trial."""
    if not exp.batched:
        return exp.loop, np.asarray(exp.x0), 1
    x0 = np.asarray(exp.x0)
    return jax.tree_util.tree_map(lambda a: a[0], exp.loop), x0[0], x0.shape[0]


# ----------------------------------------------------------------------------- the log


@dataclass(frozen=True)
class Layout:
    """Bytes of one trial's Dataset: ``per_sample`` per output sample, ``fixed`` besides."""

    channels: tuple[Channel, ...]
    per_sample: int  # all variables and coordinates along ``time``, one trial
    per_sample_log: int  # the float64 signals alone (what the scan logs), one trial
    fixed: int  # per trial (exit status, stop time, sample)
    shared: int  # once (component labels)
    carry: int  # the scan's carried state, one trial


def zero_output(loop: Any, x0: Any, cfg: SimConfig, grid: SimConfig) -> Any:
    """Zeros shaped like one trial's output (a leading trial axis of 1) of the run on
    ``cfg``, on the time grid of ``grid``. Shapes from :func:`output_shapes` traced on
    ``cfg`` itself: the trace that the run then reuses, nothing allocated for its grid."""
    shapes = output_shapes(loop, x0, cfg)
    rest = shapes._replace(time=None, signals=None)  # exit code, stop time, finiteness
    zeros = jax.tree_util.tree_map(lambda s: np.zeros((1, *s.shape), s.dtype), rest)
    n = grid.n_outputs
    signals = {k: np.zeros((1, n, *s.shape[1:]), s.dtype) for k, s in shapes.signals.items()}
    return zeros._replace(time=np.asarray(grid.times()), signals=signals)


def layout(scenario: Scenario, values: Mapping[str, Any], exp: Experiment) -> Layout:
    """The log's layout from ``output_shapes``, assembled on a three-sample grid with
    :func:`~fixedtime.sim.results.to_dataset` and the scenario's ``derive`` hook. The
    shapes are traced on the run's own grid: the trace that the run then reuses (a trace
    on the short grid was a second one, 0.3-2 s a run)."""
    loop, x0, _ = _first(exp)
    cfg = short_config(exp.config, TEMPLATE_SAMPLES)
    ds = to_dataset(zero_output(loop, x0, exp.config, cfg), loop, cfg, None, batched=True)
    if scenario.derive is not None:
        ds = scenario.derive(ds, values)
    n = ds.sizes["time"]
    per_sample = per_sample_log = fixed = shared = 0
    channels = []
    for name, var in ds.variables.items():
        dims = var.dims
        if "time" in dims and "trial" in dims:
            per_sample += var.nbytes // n
            if var.dtype.kind == "f":
                per_sample_log += var.nbytes // n
            shape = tuple(
                s for d, s in zip(dims, var.shape, strict=True) if d not in ("trial", "time")
            )
            channels.append(Channel(str(name), shape, str(var.dtype)))
        elif "time" in dims:  # the time coordinate: shared by the trials, counted per trial
            per_sample += var.nbytes // n
        elif "trial" in dims:
            fixed += var.nbytes
        else:
            shared += var.nbytes
    carry_tree = carry_shapes(loop, x0, float(cfg.t0))
    carry = sum(
        math.prod(s.shape) * s.dtype.itemsize for s in jax.tree_util.tree_leaves(carry_tree)
    )
    return Layout(tuple(channels), per_sample, per_sample_log, fixed, shared, carry + 32)


def dataset_bytes(lay: Layout, samples: int, trials: int) -> int:
    """Bytes of the Dataset of ``trials`` trials of ``samples`` samples (``ds.nbytes``)."""
    time_coord = 8 * samples
    return (
        (lay.per_sample * samples - time_coord) * trials
        + time_coord
        + lay.fixed * trials
        + lay.shared
    )


# ----------------------------------------------------------------------------- time


def _block(out: Any) -> None:
    jax.tree_util.tree_map(
        lambda a: a.block_until_ready() if hasattr(a, "block_until_ready") else a, out
    )


def probe(
    exp: Experiment, steps: int = PROBE_STEPS, lanes: int | None = None, min_run_s: float = 0.3
) -> Probe:
    """Time the experiment on a short horizon of about ``steps`` outer steps: once with
    its compile, then again (at least 3 times and ``min_run_s``; the median is kept).

    ``lanes``: simulate the first trial in a vmap batch of that width (Monte Carlo's
    program); default: the experiment as a run simulates it (batched if it is)."""
    cfg = short_config(exp.config, math.ceil(steps / exp.config.steps_per_output) + 1)
    outer = (cfg.n_outputs - 1) * cfg.steps_per_output
    if lanes is not None:
        from fixedtime.core.pytree import stack

        loop, x0, _ = _first(exp)
        loops, x0s = stack([loop] * lanes), np.stack([x0] * lanes)

        def call() -> Any:
            return simulate_batch(loops, x0s, cfg)

        width = lanes
    elif exp.batched:
        width = np.asarray(exp.x0).shape[0]

        def call() -> Any:
            return simulate_batch(exp.loop, exp.x0, cfg)

    else:
        width = 1

        def call() -> Any:
            return simulate(exp.loop, exp.x0, cfg)

    t0 = time.perf_counter()
    _block(call())
    first = time.perf_counter() - t0
    runs: list[float] = []  # repeat the compiled run for a stable median (shared machines)
    while len(runs) < 3 or (sum(runs) < min_run_s and len(runs) < 50):
        t1 = time.perf_counter()
        _block(call())
        runs.append(time.perf_counter() - t1)
    return Probe(outer, width, first, float(np.median(runs)))


# ----------------------------------------------------------------------------- plans

# measured peak resident memory of a run over its float64 log (see tests/test_costs.py):
# XLA's stacked scan output plus the concatenated result it returns
ASSEMBLY_FACTOR = 2.0
RUN_SHRINK = ("t_final", "output_dt")


def _one_controller_plan(
    command: str,
    scenario: Scenario,
    controller: str,
    cfg: SimConfig,
    lay: Layout,
    trials: int,
    **sizes_and_time: Any,
) -> Plan:
    """A plan of one controller: the fields that follow from its config and log layout
    (step and sample counts, channels, the file of ``trials`` trials), and the rest given."""
    steps, control, samples = step_counts(cfg)
    return Plan(
        command=command,
        scenario=scenario.id,
        controllers=(controller,),
        config=cfg,
        trials=trials,
        steps=steps,
        control_samples=control,
        output_samples=samples,
        channels=lay.channels,
        file_bytes=dataset_bytes(lay, samples, trials),
        **sizes_and_time,
    )


def plan_run(
    scenario: Scenario,
    controller: str,
    values: Mapping[str, Any],
    exp: Experiment,
    *,
    timed: bool = True,
) -> Plan:
    """The plan of ``fixedtime run`` for a prepared experiment; ``timed`` runs the probe."""
    cfg = exp.config
    lay = layout(scenario, values, exp)
    _, _, trials = _first(exp)
    samples = step_counts(cfg)[2]
    log = lay.per_sample_log * samples * trials
    carry = lay.carry * trials
    pr = probe(exp) if timed else None
    time_s = None
    note = ""
    if pr is not None:
        outer = (cfg.n_outputs - 1) * cfg.steps_per_output
        time_s = pr.compile_s + pr.per_step_s * outer
        note = (
            f"compile {pr.compile_s:.2g} s + {pr.per_step_s * 1e6:.3g} us/step x {outer:,} steps"
            f"{f' ({trials} trials batched)' if trials > 1 else ''}; simulation only, "
            "not writing or figures; compile measured on the probe's program"
        )
    return _one_controller_plan(
        "run",
        scenario,
        controller,
        cfg,
        lay,
        trials,
        log_bytes=log,
        carry_bytes=carry,
        memory_bytes=int(ASSEMBLY_FACTOR * log) + carry,
        file_kind="NetCDF file",
        shrink=RUN_SHRINK,
        time_s=time_s,
        time_note=note,
        probe=pr,
    )


def plan_compare(parts: Sequence[Plan]) -> Plan:
    """Controllers run one after the other; every result is held until the table."""
    first = parts[0]
    times = [p.time_s for p in parts]
    return dataclasses.replace(
        first,
        command="compare",
        controllers=tuple(c for p in parts for c in p.controllers),
        log_bytes=sum(p.log_bytes for p in parts),
        carry_bytes=max(p.carry_bytes for p in parts),
        memory_bytes=sum(p.log_bytes for p in parts)
        + max(p.memory_bytes - p.log_bytes for p in parts),
        file_bytes=sum(p.file_bytes for p in parts),
        time_s=None if None in times else sum(times),  # type: ignore[arg-type]
        time_note="sum over the controllers of compile + steps (simulation only)",
        probe=None,
        parts=tuple(parts),
    )


def plan_montecarlo(
    scenario: Scenario,
    controller: str,
    values: Mapping[str, Any],
    exp0: Experiment,
    *,
    n_trials: int,
    chunk: int,
    batch: int,
    workers: int,
    pending_trials: int | None = None,
    prepare_s: float = 0.0,
    timed: bool = True,
    command: str = "montecarlo",
) -> Plan:
    """The plan of a Monte Carlo run or sweep from trial 0's experiment.

    Memory: each of ``workers`` workers holds one chunk's log (twice while it assembles
    it) and the driver one chunk while it writes it. Time: trials run in vmap batches of
    ``batch`` lanes, ``workers`` at once; ``prepare_s`` is one trial's preparation."""
    cfg = exp0.config
    lay = layout(scenario, values, exp0)
    samples = step_counts(cfg)[2]
    width = min(chunk, n_trials)
    chunk_log = lay.per_sample_log * samples * width
    log = chunk_log * (workers + 1)
    carry = lay.carry * batch * workers
    memory = int(ASSEMBLY_FACTOR * chunk_log) * workers + chunk_log + carry
    todo = n_trials if pending_trials is None else pending_trials
    n_chunks = math.ceil(todo / chunk) if todo else 0
    full, rest = divmod(todo, chunk)
    batches = full * math.ceil(chunk / batch) + (math.ceil(rest / batch) if rest else 0)
    pr = probe(exp0, lanes=batch) if timed else None
    time_s = None
    note = ""
    par = max(1, min(workers, n_chunks or 1))
    if pr is not None:
        outer = (cfg.n_outputs - 1) * cfg.steps_per_output
        per_batch = pr.per_step_s * outer
        time_s = pr.compile_s + (per_batch * batches + prepare_s * todo) / par
        note = (
            f"compile {pr.compile_s:.2g} s + {batches} batches of {batch} lanes x "
            f"{per_batch:.3g} s + {todo} trial preparations x {prepare_s * 1e3:.3g} ms, "
            f"over {par} parallel worker(s); not cluster start-up or writing; compile "
            "measured on the probe's program (the full one may take longer)"
        )
    notes = [
        f"{n_chunks} chunk(s) of {min(chunk, n_trials)} trials to run"
        + (
            f" ({todo} trials pending)"
            if pending_trials is not None and pending_trials != n_trials
            else ""
        )
    ]
    return _one_controller_plan(
        command,
        scenario,
        controller,
        cfg,
        lay,
        n_trials,
        log_bytes=log,
        carry_bytes=carry,
        memory_bytes=memory,
        file_kind="Zarr store",
        shrink=(*RUN_SHRINK, "--chunk", "--batch", "--workers", "--trials (disk)"),
        time_s=time_s,
        time_note=note,
        probe=pr,
        parallel=par,
        notes=(*notes, "Zarr size is uncompressed (the store compresses)"),
    )


# ----------------------------------------------------------------------------- refusal


def available_memory() -> int | None:
    """Bytes this machine can give now: MemAvailable, else free physical pages."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


class MemoryLimitError(SettingError):
    """A run refused because its estimated memory exceeds what the machine has."""


def check_memory(plan: Plan, available: int | None = None) -> None:
    """Refuse (:class:`MemoryLimitError`) a plan whose memory exceeds what the machine has."""
    avail = available_memory() if available is None else available
    if avail is None or plan.memory_bytes <= avail:
        return
    raise MemoryLimitError(
        f"{plan.command} {plan.scenario} would need about {human_bytes(plan.memory_bytes)} of "
        f"memory ({plan.output_samples:,} output samples x {plan.channel_values} values x "
        f"{plan.trials if plan.command in ('run', 'compare') else 'a chunk of'} trial(s), "
        f"float64) but {human_bytes(avail)} is available; shrink it with "
        f"{', '.join(plan.shrink)} (see --dry-run)"
    )


def dumps(plan: Plan) -> str:
    return json.dumps(plan.to_json(), indent=2)


__all__ = [
    "Channel",
    "MemoryLimitError",
    "Plan",
    "Probe",
    "available_memory",
    "check_memory",
    "dataset_bytes",
    "layout",
    "plan_compare",
    "plan_montecarlo",
    "plan_run",
    "probe",
    "step_counts",
]
