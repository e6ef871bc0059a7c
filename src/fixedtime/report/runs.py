"""Where a reproduction's runs come from: simulated and saved, or loaded from a saved tree.

A reproduction asks ``runs.run(...)`` and ``runs.montecarlo(...)`` for every run it
needs; :class:`RunSource` either simulates (``runner.run``, ``run_montecarlo``), loads the run
saved in that directory (``mode="replay"``, what ``fixedtime report DIR`` uses), or loads
it if it is complete and made with the same parameters and simulates it otherwise
(``mode="resume"``). Each run is one unit of the paper's :class:`~fixedtime.progress.Progress`.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Literal

import xarray as xr

from fixedtime.progress import Progress
from fixedtime.runner import RunResult, run, scenario_metrics
from fixedtime.scenarios.registry import get_scenario, resolve
from fixedtime.sim.results import to_jsonable

Mode = Literal["simulate", "replay", "resume"]


class ReplayError(Exception):
    """A saved run needed by a report is missing, incomplete or made with other parameters."""


def _json(obj: Any) -> Any:
    """``obj`` as it reads back from a JSON file (tuples as lists, inf as "inf")."""
    return json.loads(json.dumps(to_jsonable(obj)))


def _label(out_dir: Path) -> str:
    """``table3/pid`` for ``.../runs/table3/pid``."""
    parts = out_dir.parts
    return (
        "/".join(parts[len(parts) - parts[::-1].index("runs") :])
        if "runs" in parts
        else str(out_dir)
    )


def _differences(saved: Mapping[str, Any], now: Mapping[str, Any]) -> list[str]:
    keys = sorted(set(saved) | set(now))
    return [
        f"{k}: saved {saved.get(k)!r}, now {now.get(k)!r}"
        for k in keys
        if saved.get(k) != now.get(k)
    ]


class RunSource:
    """The runs of one paper (``paper`` is its key in ``fixedtime reproduce``)."""

    def __init__(self, paper: str, mode: Mode = "simulate", progress: Progress | None = None):
        if mode not in ("simulate", "replay", "resume"):
            raise ValueError(f"mode must be simulate, replay or resume (got {mode!r})")
        self.paper, self.mode = paper, mode
        self.progress = progress if progress is not None else Progress(paper, enabled=False)
        self.loaded: list[str] = []  # labels of the runs served from disk
        self.simulated: list[str] = []
        self.doing = "preparing"  # the current stage and run, for an interruption message

    def stage(self, name: str, detail: str = "") -> None:
        self.doing = f"{name} {detail}".strip()
        self.progress.stage(name, detail)

    def _command(self, out_dir: Path) -> str:
        parts = out_dir.parts
        root = (
            Path(*parts[: len(parts) - parts[::-1].index("runs") - 2]) if "runs" in parts else None
        )
        where = f" --out {root}" if root is not None and root != Path("results") else ""
        return f"`fixedtime reproduce {self.paper}{where}`"

    def _hint(self, out_dir: Path) -> str:
        return f"run {self._command(out_dir)} first"

    # ------------------------------------------------------------------ single runs
    def run(
        self,
        scenario_id: str,
        controller: str | None,
        overrides: Mapping[str, Any],
        out_dir: Path,
    ) -> RunResult:
        """The run of ``scenario_id`` with ``controller`` and ``overrides`` in ``out_dir``."""
        out = Path(out_dir)
        return self._serve(
            out,
            lambda: self.load(scenario_id, controller, overrides, out),
            lambda: run(scenario_id, controller, dict(overrides), out, figures=False),
        )

    def _serve(
        self, out: Path, load: Callable[[], Any], simulate: Callable[[], Any], detail: str = ""
    ) -> Any:
        """``load()`` unless simulating (its ReplayError falls back to ``simulate()`` in
        resume mode), else ``simulate()``; one unit of progress either way."""
        label = _label(out)
        if self.mode != "simulate":
            self.stage("loading", label)
            try:
                result = load()
            except ReplayError:
                if self.mode == "replay":
                    raise
            else:
                self.loaded.append(label)
                self.progress.advance(stage="done", detail=label)
                return result
        self.stage("simulating", f"{label}{detail}")
        result = simulate()
        self.simulated.append(label)
        self.progress.advance(stage="done", detail=label)
        return result

    def load(
        self,
        scenario_id: str,
        controller: str | None,
        overrides: Mapping[str, Any],
        out_dir: Path,
    ) -> RunResult:
        """The saved run in ``out_dir``, refused unless complete and made with these
        parameters; metrics are recomputed from the saved time series."""
        scenario = get_scenario(scenario_id)
        controller = controller or scenario.default_controller
        values = resolve(scenario, controller, overrides)
        path = out_dir / "run.json"
        if not path.exists():
            raise ReplayError(f"{out_dir} is missing: {self._hint(out_dir)}")
        record = json.loads(path.read_text())
        status = record.get("exit", {}).get("status")
        if status not in ("completed", "diverged") or not (out_dir / "timeseries.nc").exists():
            raise ReplayError(
                f"{out_dir} is unfinished (run.json status {status!r}): {self._hint(out_dir)}"
            )
        saved = {"scenario": record.get("scenario"), "controller": record.get("controller")}
        diff = _differences(saved, {"scenario": scenario.id, "controller": controller})
        diff += _differences(record.get("parameters", {}), _json(values))
        if diff:
            raise ReplayError(
                f"{out_dir} was made with other parameters ({'; '.join(diff[:5])}"
                f"{'; ...' if len(diff) > 5 else ''}): run {self._command(out_dir)} again"
            )
        with xr.open_dataset(out_dir / "timeseries.nc") as f:
            ds = f.load()
        metrics = scenario_metrics(scenario, ds, values)
        return RunResult(
            scenario, controller, values, ds, metrics, out_dir, float(record["wall_time_s"])
        )

    # ------------------------------------------------------------------ Monte Carlo
    def montecarlo(
        self, scenario_id: str, n_trials: int, out_dir: Path, **kwargs: Any
    ) -> xr.Dataset:
        """The trials of ``run_montecarlo(scenario_id, n_trials, out_dir=out_dir, **kwargs)``,
        loaded into memory. Simulate starts the store afresh (as it simulates every single
        run again); replay and resume read the saved store if it is complete and made with
        the same arguments."""
        from fixedtime.batch import run_montecarlo
        from fixedtime.batch.store import remove_run

        out = Path(out_dir)

        def simulate() -> xr.Dataset:
            if self.mode == "simulate":  # every run again, a saved store too (resume reuses it)
                remove_run(out)
            mc = run_montecarlo(scenario_id, n_trials, out_dir=out, progress=False, **kwargs)
            return mc.open().load()

        return self._serve(
            out,
            lambda: self.load_montecarlo(scenario_id, n_trials, out, **kwargs),
            simulate,
            f" ({n_trials} trials)",
        )

    def load_montecarlo(
        self, scenario_id: str, n_trials: int, out_dir: Path, **kwargs: Any
    ) -> xr.Dataset:
        """The saved store of a finished Monte Carlo run with these arguments."""
        from fixedtime import batch as mc
        from fixedtime.settings import DEFAULT_CHUNK, SettingError

        manifest = mc.load_manifest(out_dir)
        if manifest is None or not (out_dir / mc.STORE).exists():
            raise ReplayError(f"{out_dir} is missing: {self._hint(out_dir)}")
        scenario = get_scenario(scenario_id)
        args = mc.MonteCarloArgs(
            scenario_id,
            kwargs.get("controller") or scenario.default_controller,
            int(n_trials),
            int(kwargs.get("seed", 0)),
            int(kwargs.get("chunk", DEFAULT_CHUNK)),
            int(kwargs.get("batch", mc.BATCH)),
            dict(kwargs.get("overrides") or {}),
            model=kwargs.get("model", "sample"),
        )
        try:
            mc.check_arguments(manifest, args, out_dir)
        except SettingError as exc:
            raise ReplayError(f"{exc}; or run {self._command(out_dir)} again") from exc
        if manifest.get("counts", {}).get("pending", 1) or not (out_dir / "metrics.csv").exists():
            raise ReplayError(f"{out_dir} is incomplete (trials pending): {self._hint(out_dir)}")
        with mc.open_trials(out_dir) as f:
            return f.load()
