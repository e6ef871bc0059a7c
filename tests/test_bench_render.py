"""docs/benchmarks.md and the README's times are rendered from the benchmarks' result files
(benchmarks/render.py): small synthetic files, no simulation."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

_BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, _BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


render = _load("render")
benchrecord = _load("benchrecord")

MACHINE = {"cpu": "Test CPU 9000", "cores": 2, "memory_gib": 23.4, "arch": "x86_64"}
VERSIONS = {"python": "3.11.7", "jax": "0.10.2", "jaxlib": "0.10.2", "numpy": "2.4.6"}


def measured(name: str, figures: list[dict], **extra) -> dict:
    return {
        "benchmark": name,
        "title": f"The {name} benchmark",
        "source": "measured",
        "date": "2026-12-25T13:40:00+00:00",
        "commit": "0123456789abcdef0123456789abcdef01234567",
        "dirty": False,
        "command": f"python benchmarks/bench_{name}.py --trials 8",
        "machine": MACHINE,
        "load": {"before": 0.52, "after": 1.25},
        "versions": VERSIONS,
        "figures": figures,
        "details": {},
        **extra,
    }


def write(tmp_path: Path, *records: dict) -> Path:
    results = tmp_path / "results"
    results.mkdir()
    for r in records:
        (results / f"{r['benchmark']}.json").write_text(json.dumps(r))
    return results


ARM = measured(
    "arm",
    [
        {"key": "one", "label": "one trial", "value": 50.0, "unit": "ms", "table": "fig2"},
        {
            "key": "batch",
            "label": "per trial, batched",
            "value": 0.0125,
            "unit": "s",
            "table": "fig2",
            "vs": "one",
        },  # fmt: skip
        {
            "key": "loop",
            "label": "Python loop",
            "value": 250.0,
            "unit": "ms",
            "table": "fig2",
            "vs": "one",
            "note": "baseline",
        },  # fmt: skip
        {
            "key": "skip",
            "label": "10000 trials",
            "value": None,
            "unit": "ms",
            "table": "big",
            "note": "skipped (estimate 900 s)",
        },  # fmt: skip
    ],
)
REPRODUCE = {
    "benchmark": "reproduce",
    "title": "The reproduce benchmark",
    "source": "transcribed",
    "date": "2026-12-17",
    "measured_at_commit": "f52e8acf997f793c763056e7fd08bf920618ca52",
    "recorded_at_commit": "5c3eacd",
    "transcribed_from": "docs/benchmarks.md at commit 5c3eacd",
    "command": "python benchmarks/bench_reproduce.py --skip-no-store",
    "machine": {"cpu": "Old CPU", "cores": 2, "memory_gib": 24},
    "load": "0.9 before the cold run",
    "versions": {"jax": "0.10.2"},
    "figures": [
        {"key": "parallel_cold_wall_s", "label": "cold", "value": 900.0, "unit": "s"},
        {
            "key": "parallel_warm_wall_s",
            "label": "warm",
            "value": 300.0,
            "unit": "s",
            "vs": "parallel_cold_wall_s",
        },  # fmt: skip
    ],
}


def test_rows_ratios_and_provenance_of_a_measured_run(tmp_path):
    records = render.load_results(write(tmp_path, ARM))
    doc = render.render_doc(records, {"arm": "How to read the arm's table."})
    section = doc[doc.index("## The arm benchmark") :]
    assert "How to read the arm's table." in section
    assert (
        "Measured 2026-12-25 13:40 UTC at commit 0123456 on Test CPU 9000, 2 cores, "
        "23.4 GiB; 1-min load 0.52 before, 1.25 after; python 3.11.7, jax 0.10.2, jaxlib "
        "0.10.2, numpy 2.4.6. Command: `python benchmarks/bench_arm.py --trials 8`."
    ) in section
    lines = section.splitlines()
    assert "**fig2**" in lines and "**big**" in lines
    assert "| measurement | value | ratio | note |" in lines
    assert "| one trial | 50 ms |  |  |" in lines
    # 12.5 ms over 50 ms, the units converted; 250 ms over 50 ms
    assert "| per trial, batched | 0.0125 s | 0.25x one trial |  |" in lines
    assert "| Python loop | 250 ms | 5x one trial | baseline |" in lines
    # a table without ratios has no ratio column; a skipped point shows its note
    assert "| 10000 trials | - | skipped (estimate 900 s) |" in lines


def test_a_transcribed_run_says_so_with_its_commit(tmp_path):
    records = render.load_results(write(tmp_path, REPRODUCE, ARM))
    assert [r["benchmark"] for r in records] == ["reproduce", "arm"]
    line = render.provenance(records[0])
    assert line.startswith("*Transcribed*: measured 2026-12-17 at commit f52e8ac on Old CPU")
    assert "from docs/benchmarks.md at commit 5c3eacd" in line
    unknown = {**REPRODUCE, "measured_at_commit": None}
    assert "(commit not recorded; recorded at 5c3eacd)" in render.provenance(unknown)
    noted = render.provenance({**ARM, "note": "The commit was rebased."})
    assert noted.endswith("`python benchmarks/bench_arm.py --trials 8`. The commit was rebased.")


def test_a_ratio_to_a_missing_figure_or_another_unit_is_refused():
    figs = {"a": {"key": "a", "label": "a", "value": 1.0, "unit": "GiB"}}
    with pytest.raises(ValueError, match="no figure"):
        render.ratio_cell({"key": "b", "value": 1.0, "unit": "s", "vs": "zzz"}, figs)
    with pytest.raises(ValueError, match="cannot be compared"):
        render.ratio_cell({"key": "b", "value": 1.0, "unit": "s", "vs": "a"}, figs)


def test_the_readme_block_is_filled_from_the_reproduce_times(tmp_path):
    results = write(tmp_path, REPRODUCE, ARM)
    readme = tmp_path / "README.md"
    readme.write_text(
        f"# x\n\nBefore.\n\n{render.START}\nhand-typed: 13 minutes\n{render.END}\n\nAfter.\n"
    )
    doc = tmp_path / "benchmarks.md"
    args = ["--results", str(results), "--doc", str(doc), "--readme", str(readme)]
    args += ["--notes", str(tmp_path / "none.md")]
    assert render.main([*args, "--check"]) == 1  # stale before rendering
    assert render.main(args) == 0
    text = readme.read_text()
    block = text[text.index(render.START) : text.index(render.END)]
    assert "hand-typed" not in block
    assert "took 15.0 min (900 s) on 2 cores the first time, with a cold compile" in block
    assert "5.0 min (300 s) the second time, 3.00x faster" in block
    assert "2026-12-17, commit f52e8ac" in block
    assert text.startswith("# x\n\nBefore.\n\n") and text.endswith(f"{render.END}\n\nAfter.\n")
    assert "## The reproduce benchmark" in doc.read_text()
    assert render.main([*args, "--check"]) == 0  # rendering twice changes nothing


def test_without_markers_or_reproduce_times():
    with pytest.raises(ValueError, match="bench:start"):
        render.fill_markers("no markers here", "x")
    assert "No time of `fixedtime reproduce all` is recorded" in render.readme_block([ARM])


def test_a_record_writes_its_figures_and_provenance(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "argv", [str(_BENCH / "bench_arm.py"), "--trials", "8"])
    rec = benchrecord.Record("arm", "Arm")
    rec.figure("one", "one trial", 50.0, "ms", table="t")
    rec.figure("loop", "Python loop", 250.0, "ms", table="t", vs="one", note="baseline")
    path = rec.write(tmp_path, {"trials": 8})
    data = json.loads(path.read_text())
    assert path.name == "arm.json" and data["source"] == "measured"
    assert data["command"] == "python benchmarks/bench_arm.py --trials 8"
    assert data["figures"][1] == {
        "key": "loop", "label": "Python loop", "value": 250.0, "unit": "ms", "table": "t",
        "vs": "one", "note": "baseline",
    }  # fmt: skip
    assert set(data["machine"]) == {"cpu", "cores", "memory_gib", "arch"}
    assert data["machine"]["cores"] >= 1 and set(data["load"]) == {"before", "after"}
    assert {"python", "jax", "jaxlib", "numpy"} <= set(data["versions"])
    assert data["details"] == {"trials": 8} and data["date"].endswith("+00:00")
    assert rec.write("", {}) == Path()  # '' writes nothing


def test_the_committed_results_render_to_the_committed_docs():
    """docs/benchmarks.md and the README's block are what the result files render to."""
    assert render.main(["--check"]) == 0
