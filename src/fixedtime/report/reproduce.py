"""Paper reproductions by key: each regenerates figures and tables and checks claims."""

from __future__ import annotations

import importlib
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd


@dataclass(frozen=True)
class Claim:
    """One claim of a paper, checked with our numbers.

    ``published`` and ``ours`` are numbers where the paper gives one (``ratio`` is then
    ours / published), otherwise ``published`` is the paper's words and ``ours`` the
    measurement that decides ``holds``.
    """

    claim: str
    source: str
    ours: float | str
    published: float | str = ""
    holds: bool | None = None
    unit: str = ""
    note: str = ""

    @property
    def ratio(self) -> float | None:
        if isinstance(self.ours, (int, float)) and isinstance(self.published, (int, float)):
            return self.ours / self.published if self.published else math.nan
        return None


def claims_frame(claims: list[Claim]) -> pd.DataFrame:
    return pd.DataFrame(
        [
            {
                "claim": c.claim,
                "source": c.source,
                "published": c.published,
                "ours": c.ours,
                "unit": c.unit,
                "ratio": c.ratio if c.ratio is not None else "",
                "holds": {True: "yes", False: "NO", None: "n/a"}[c.holds],
                "note": c.note,
            }
            for c in claims
        ]
    )


@dataclass(frozen=True)
class Summary:
    paper: str
    claims: list[Claim] = field(default_factory=list)
    out_dir: Path | None = None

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
            lines.append(f"  [{mark}] {c.claim} ({c.source}): ours {_fmt(c.ours)} {c.unit}")
        return "\n".join(lines)


def _fmt(v: float | str) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


# paper key -> module with `reproduce(out_dir: Path, runs: Runs | None) -> Summary` and
# `N_RUNS` (runs per reproduction)
_MODULES = {
    "arm-admittance": "fixedtime.report.arm_admittance",
    "quadrotor": "fixedtime.report.quadrotor",
    "space-manipulator": "fixedtime.report.space_manipulator",
}
REPRODUCTIONS: dict[str, str] = dict(_MODULES)


class ReproductionInterrupted(KeyboardInterrupt):
    """Ctrl-C during a reproduction: which paper, and what it was doing."""

    def __init__(self, paper: str, doing: str) -> None:
        super().__init__(f"{paper}: {doing}")
        self.paper, self.doing = paper, doing


def reproduce_paper(
    key: str, out_dir: str | Path, mode: str = "simulate", progress: bool = False
) -> Summary:
    """Reproduce paper ``key`` into ``out_dir`` (``mode``: simulate, replay the saved runs,
    or resume: simulate only what is not saved), then write its ``summary.json``."""
    from fixedtime.progress import Progress
    from fixedtime.report.index import write_summary
    from fixedtime.report.runs import Runs

    module = importlib.import_module(REPRODUCTIONS[key])
    out = Path(out_dir)
    t0 = time.perf_counter()
    with Progress(key, total=module.N_RUNS, enabled=progress) as bar:
        runs = Runs(key, mode, bar)  # type: ignore[arg-type]
        try:
            summary: Summary = module.reproduce(out, runs)
            wall = time.perf_counter() - t0
            runs.stage("reporting", "summary.json, bound checks")
            write_summary(out, key, summary, wall, mode)
        except KeyboardInterrupt as exc:
            raise ReproductionInterrupted(key, runs.doing) from exc
        bar.write(f"[{key}] done in {wall:.1f} s")
    return summary
