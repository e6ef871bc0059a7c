"""Paper reproductions by key: each regenerates figures and tables and checks claims."""

from __future__ import annotations

import importlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from fixedtime.report.claims import Claim, claims_frame  # noqa: F401  (re-exported)


@dataclass(frozen=True)
class Summary:
    paper: str
    claims: list[Claim] = field(default_factory=list)
    out_dir: Path | None = None
    claims_trials: int = 0  # N of the claims distribution (0: decided at the paper's setting)

    @property
    def ok(self) -> bool:
        return all(c.holds is not False for c in self.claims)

    @property
    def text(self) -> str:
        n_yes = sum(c.holds is True for c in self.claims)
        n_no = sum(c.holds is False for c in self.claims)
        lines = [f"{self.paper}: {n_yes} claims reproduced, {n_no} not, report in {self.out_dir}"]
        for c in self.claims:
            mark = {True: "yes", False: "NO ", None: "n/a"}[c.holds]
            frac = f"; holds in {c.fraction:.0%} of {c.trials} trials" if c.trials else ""
            flag = " FLAGGED (under half)" if c.flagged else ""
            lines.append(
                f"  [{mark}] {c.claim} ({c.source}): ours {_fmt(c.ours)} {c.unit}{frac}{flag}"
            )
        return "\n".join(lines)


def _fmt(v: float | str) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


# paper key -> module with `reproduce(out_dir: Path, runs: Runs | None) -> Summary` and
# `N_RUNS` (runs per reproduction)
_MODULES = {
    "arm-admittance": "fixedtime.report.arm_admittance",
    "formation": "fixedtime.report.formation",
    "quadrotor": "fixedtime.report.quadrotor",
    "space-manipulator": "fixedtime.report.space_manipulator",
    "uvms": "fixedtime.report.uvms",
}
REPRODUCTIONS: dict[str, str] = dict(_MODULES)


class ReproductionInterrupted(KeyboardInterrupt):
    """Ctrl-C during a reproduction: which paper, and what it was doing."""

    def __init__(self, paper: str, doing: str) -> None:
        super().__init__(f"{paper}: {doing}")
        self.paper, self.doing = paper, doing


def reproduce_paper(
    key: str,
    out_dir: str | Path,
    mode: str = "simulate",
    progress: bool = False,
    claims_trials: int | None = None,
) -> Summary:
    """Reproduce paper ``key`` into ``out_dir`` (``mode``: simulate, replay the saved runs,
    or resume: simulate only what is not saved), then write its ``summary.json``.
    ``claims_trials``: N of the claims distribution (default
    :data:`~fixedtime.report.spread.CLAIMS_TRIALS`; a replay reuses the saved N)."""
    from fixedtime.progress import Progress
    from fixedtime.report.index import write_summary
    from fixedtime.report.runs import Runs
    from fixedtime.report.spread import CLAIMS_TRIALS

    module = importlib.import_module(REPRODUCTIONS[key])
    out = Path(out_dir)
    if claims_trials is None:
        saved = out / "summary.json"
        old = json.loads(saved.read_text()) if saved.exists() else {}
        claims_trials = old.get("claims_trials", 0) if mode == "replay" else CLAIMS_TRIALS
    if claims_trials < 0:
        raise ValueError(f"claims_trials must be >= 0, got {claims_trials}")
    t0 = time.perf_counter()
    with Progress(key, total=module.N_RUNS, enabled=progress) as bar:
        runs = Runs(key, mode, bar)  # type: ignore[arg-type]
        try:
            summary: Summary = module.reproduce(out, runs, claims_trials=claims_trials)
            wall = time.perf_counter() - t0
            runs.stage("reporting", "summary.json, bound checks")
            write_summary(out, key, summary, wall, mode)
        except KeyboardInterrupt as exc:
            raise ReproductionInterrupted(key, runs.doing) from exc
        bar.write(f"[{key}] done in {wall:.1f} s")
    return summary
