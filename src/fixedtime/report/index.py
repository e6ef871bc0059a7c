"""One results page for all papers: ``ROOT/index.html`` and ``ROOT/index.md``.

Each reproduction leaves ``ROOT/<paper>/summary.json`` (claims with their verdicts,
figures, the quick settling-time bound checks of the paper's theorems, run times), so the
index is rebuilt from files alone by :func:`write_index`.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pandas as pd

from fixedtime.report.claims import Summary
from fixedtime.report.document import Document, png_size, thumb_size

SUMMARY = "summary.json"
QUICK_POINTS = 7  # x0 per bound check in the index (every two decades of 1e-6..1e6)


def _natural(name: str) -> list[Any]:
    """Sort key: fig2 < fig10."""
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


# the dimension a paper's law works in, for the bounds with a key ``n`` (vector norms)
PAPER_DIMENSION = {"space-manipulator-dobftsmc": 7}


def bound_checks(paper: str, points: int = QUICK_POINTS) -> list[dict[str, Any]]:
    """The paper's settling-time theorems (default parameters, in the dimension the law
    uses) checked by simulation from ``points`` initial states in 1e-6..1e6, as
    ``fixedtime bound NAME --points N``: ``label`` says "not a bound (as printed)" where the
    printed bound is exceeded, with the corrected bound beside it."""
    from fixedtime.analysis.settling import default_initial_states, verify_bound
    from fixedtime.bounds import SYSTEMS

    rows = []
    for name, cls in SYSTEMS.items():
        if cls.paper != paper:
            continue
        kw = {"n": PAPER_DIMENSION[paper]} if "n" in cls.keys and paper in PAPER_DIMENSION else {}
        r = verify_bound(cls(**kw), default_initial_states(points))
        rows.append(
            {
                "bound": name + (f" (n = {kw['n']})" if kw else ""),
                "equation": cls.equation,
                "bound_s": r["bound"],
                "worst_ratio": r["max_settling_time"] / r["bound"],
                "holds": r["holds"],
                "label": r.get("label", "bound" if r["holds"] else "not a bound"),
                "corrected_s": r.get("corrected_bound"),
                "points": points,
            }
        )
    return rows


def run_times(paper_dir: Path) -> list[dict[str, Any]]:
    """Wall time of every saved run under ``paper_dir/runs`` (run.json, Monte Carlo manifest)."""
    runs = paper_dir / "runs"

    def row(path: Path, rec: dict[str, Any], status: str, wall: float | None) -> dict[str, Any]:
        return {
            "run": path.parent.relative_to(runs).as_posix(),
            "scenario": rec.get("scenario", ""),
            "controller": rec.get("controller", ""),
            "status": status,
            "wall_time_s": wall,
        }

    rows = []
    for path in sorted(runs.rglob("run.json"), key=lambda p: _natural(str(p))):
        rec = json.loads(path.read_text())
        rows.append(row(path, rec, rec.get("exit", {}).get("status", ""), rec.get("wall_time_s")))
    for path in sorted(runs.rglob("manifest.json")):
        rec = json.loads(path.read_text())
        walls = [
            w for c in rec.get("chunks", {}).values() if (w := c.get("wall_time_s")) is not None
        ]
        rows.append(
            row(path, rec, rec.get("status", ""), sum(walls) if rec.get("chunks") else None)
        )
    return rows


def write_summary(
    paper_dir: Path, key: str, summary: Summary, wall_s: float, mode: str, title: str = ""
) -> dict[str, Any]:
    """``paper_dir/summary.json`` for the index. A re-render (``mode="replay"``) keeps the
    last reproduction's wall time and adds its own."""
    path = paper_dir / SUMMARY
    old = json.loads(path.read_text()) if path.exists() else {}
    report = paper_dir / "report.md"
    if not title and report.exists():
        title = report.read_text().splitlines()[0].removeprefix("# ").removeprefix("Reproduction: ")
    record = {
        "key": key,
        "paper": summary.paper,
        "title": title or old.get("title", summary.paper),
        "claims": [
            {
                "claim": c.claim,
                "source": c.source,
                "holds": c.holds,
                "fraction": c.fraction,
                "trials": c.trials,
                "flagged": c.flagged,
            }
            for c in summary.claims
        ],
        "claims_trials": summary.claims_trials,
        "figures": sorted((p.name for p in paper_dir.glob("*.png")), key=_natural),
        "bounds": bound_checks(summary.paper),
        "runs": run_times(paper_dir),
        "reproduce_wall_s": wall_s if mode != "replay" else old.get("reproduce_wall_s"),
        "render_wall_s": wall_s if mode == "replay" else None,
        "mode": mode,
    }
    path.write_text(json.dumps(record, indent=2, allow_nan=False) + "\n")
    return record


def load_summaries(root: Path) -> list[dict[str, Any]]:
    """Every ``root/*/summary.json``, in directory order."""
    return [json.loads(p.read_text()) for p in sorted(root.glob(f"*/{SUMMARY}"))]


def _counts(rec: dict[str, Any]) -> tuple[int, int, int]:
    h = [c["holds"] for c in rec["claims"]]
    return sum(x is True for x in h), sum(x is False for x in h), sum(x is None for x in h)


def _seconds(v: float | None) -> str:
    return "" if v is None else f"{v:.1f}"


def index_document(root: Path, summaries: list[dict[str, Any]]) -> Document:
    """The index as a :class:`Document` (paths relative to ``root``)."""
    doc = Document("fixedtime: reproduction results")
    doc.text(
        "One section per reproduced paper: how many of its claims our runs show, the "
        "claims they do not, its figures, the quick settling-time bound checks of its "
        "theorems, and the run times. Rebuild it from the saved runs with: fixedtime report "
        "DIR; rerun everything with: fixedtime reproduce all."
    )
    overview = []
    for rec in summaries:
        yes, no, na = _counts(rec)
        overview.append(
            {
                "paper": rec["key"],
                "claims held": yes,
                "not held": no,
                "n/a": na,
                "flagged": sum(bool(c.get("flagged")) for c in rec["claims"]),
                "bounds hold": f"{sum(b['holds'] for b in rec['bounds'])}/{len(rec['bounds'])}",
                "runs": len(rec["runs"]),
                "reproduction wall [s]": _seconds(rec.get("reproduce_wall_s")),
            }
        )
    doc.heading("Overview")
    doc.table(pd.DataFrame(overview))
    for rec in summaries:
        paper_section(doc, root, rec)
    return doc


def paper_section(doc: Document, root: Path, rec: dict[str, Any]) -> None:
    """One paper's section of the index: its claims, figures, bound checks and run times."""
    key = rec["key"]
    yes, no, na = _counts(rec)
    doc.heading(f"{key}: {rec['title']}")
    doc.links([(f"{key} report", f"{key}/report.html", f"{key}/report.md")])
    doc.text(f"Paper {rec['paper']}. Claims: {yes} held, {no} not held, {na} n/a.")
    failed = [f"{c['claim']} ({c['source']})" for c in rec["claims"] if c["holds"] is False]
    if failed:
        doc.text("Not held:")
        doc.bullets(failed)
    flagged = [
        f"{c['claim']} ({c['source']}): {100 * c['fraction']:.0f} % of {c['trials']} trials"
        for c in rec["claims"]
        if c.get("flagged")
    ]
    if flagged:
        doc.text("Flagged (hold at the paper's setting, in under half of the trials):")
        doc.bullets(flagged)
    thumbs = []
    for name in rec["figures"]:
        size = thumb_size(png_size(root / key / name))
        thumbs.append((f"{key}/{name}", name.removesuffix(".png"), size))
    if thumbs:
        doc.heading("Figures", 3)
        doc.thumbnails(thumbs)
    if rec["bounds"]:
        doc.heading("Settling-time bounds (quick check)", 3)
        columns = {
            "bound": lambda b: b["bound"],
            "equation": lambda b: b["equation"],
            "bound [s]": lambda b: b["bound_s"],
            "worst measured / bound": lambda b: b["worst_ratio"],
            "holds": lambda b: "yes" if b["holds"] else "NO",
            "label": lambda b: b.get("label", ""),
            "corrected bound [s]": lambda b: (
                "" if b.get("corrected_s") is None else b["corrected_s"]
            ),
        }
        doc.table(pd.DataFrame({k: [f(b) for b in rec["bounds"]] for k, f in columns.items()}))
        doc.text(
            f"Measured by simulation from {rec['bounds'][0]['points']} initial states in "
            "1e-6..1e6 (fixedtime bound NAME runs 25), each on the system its proof "
            "reduces to (scalar, or the n-dimensional law with its vector norms); whether "
            "the closed loop meets it is decided in the paper's report."
        )
    doc.heading("Run times", 3)
    times = [
        f"reproduction: {_seconds(rec.get('reproduce_wall_s')) or '?'} s wall"
        + (
            f"; last re-render from the saved runs: {_seconds(rec['render_wall_s'])} s"
            if rec.get("render_wall_s") is not None
            else ""
        )
    ]
    doc.text("; ".join(times))
    if rec["runs"]:
        runs = pd.DataFrame(rec["runs"]).rename(columns={"wall_time_s": "wall [s]"})
        doc.table(runs)


def write_index(root: str | Path) -> tuple[Path, Path] | None:
    """``root/index.md`` and ``root/index.html`` over the papers with a summary.json."""
    root = Path(root)
    summaries = load_summaries(root)
    if not summaries:
        return None
    return index_document(root, summaries).write(root, stem="index")
