"""The paper driver: a Paper's runs, checks, figures, tables and template give claims.csv,
the tables' CSVs, the figures and a report whose sentences follow the verdicts."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
import xarray as xr  # noqa: E402

from fixedtime.progress import Progress  # noqa: E402
from fixedtime.report import registry  # noqa: E402
from fixedtime.report.claims import Check, TrialRun, at_most  # noqa: E402
from fixedtime.report.document import Document  # noqa: E402
from fixedtime.report.paper import Paper, PaperRun, Table, add_block, reproduce  # noqa: E402
from fixedtime.report.signals import (  # noqa: E402
    delayed,
    first_time,
    interp_time,
    ratio,
    stretched,
    windowed,
)

TEMPLATE = """\
A paper about a decaying error.

## Claims

{{ table('claims') }}

{% if claims['The error settles within 1 s'].holds %}
The error settles within {{ '%.2f'|format(claims['The error settles within 1 s'].ours) }} s,
as the paper says.
{% else %}
The error does not settle within 1 s: it takes
{{ '%.2f'|format(claims['The error settles within 1 s'].ours) }} s.
{% endif %}

![The error](error.png)

{{ table('peaks') }}

## Runs

{% for name, run in runs.items() %}
- {{ name }}: {{ run.values['rate'] }} 1/s
{% endfor %}
"""


class FakeSource:
    """A RunSource that makes runs instead of simulating: e(t) = exp(-rate t)."""

    def __init__(self, rate: float) -> None:
        self.rate = rate
        self.progress = Progress("fake", enabled=False)
        self.asked: list[tuple[str, str, Path]] = []

    def stage(self, name: str, detail: str = "") -> None:
        pass

    def run(self, scenario: str, controller: str, overrides: Any, out_dir: Path) -> TrialRun:
        self.asked.append((scenario, controller, out_dir))
        t = np.linspace(0.0, 3.0, 301)
        e = xr.DataArray(np.exp(-self.rate * t), dims="time", coords={"time": t})
        return TrialRun(xr.Dataset({"e": e}), {"rate": self.rate})


def settle(runs: Any) -> float:
    run = runs["decay"]
    return first_time(np.abs(run.dataset.e.values) <= 0.05, run.dataset.time.values)


def checks(values: Any) -> list[Check]:
    return [
        Check(
            claim="The error settles within 1 s",
            source="Sec. 1",
            measure=settle,
            rule=at_most(1.0, "within 1 s"),
            needs=("decay",),
            unit="s",
            breaks=lambda r: {**r, "decay": stretched(r["decay"], "e", 10.0)},
        )
    ]


def figure(r: Any) -> plt.Figure:
    fig, ax = plt.subplots()
    ax.plot(r.runs["decay"].dataset.time, r.runs["decay"].dataset.e)
    return fig


def paper(templates: Path) -> Paper:
    (templates / "tiny.md.j2").write_text(TEMPLATE)
    return Paper(
        key="tiny",
        paper="tiny-paper",
        title="Reproduction: a tiny paper",
        runs={"decay": PaperRun(scenario="tiny/decay", controller="none", directory="decay")},
        checks=checks,
        template="tiny.md.j2",
        templates=templates,
        figures={"error.png": figure},
        tables=[
            Table(
                key="peaks",
                build=lambda r: pd.DataFrame({"peak": [float(r.runs["decay"].dataset.e.max())]}),
                csv="peaks.csv",
            )
        ],
    )


@pytest.mark.parametrize("rate, holds", [(6.0, True), (1.0, False)])
def test_the_prose_follows_the_verdict(tmp_path: Path, rate: float, holds: bool) -> None:
    p = paper(tmp_path)
    source = FakeSource(rate)
    summary = reproduce(p, tmp_path / "out", source, claims_trials=0)
    out = tmp_path / "out"
    assert source.asked == [("tiny/decay", "none", out / "runs" / "decay")]
    assert summary.claims[0].holds is holds and summary.paper == "tiny-paper"
    claims = pd.read_csv(out / "claims.csv")
    assert list(claims["holds"]) == ["yes" if holds else "NO"]
    assert pd.read_csv(out / "peaks.csv")["peak"].iloc[0] == pytest.approx(1.0)
    assert (out / "error.png").exists() and (out / "report.html").exists()
    md = (out / "report.md").read_text()
    assert md.startswith("# Reproduction: a tiny paper\n")
    said = "as the paper says" in md
    assert said is holds and ("does not settle within 1 s" in md) is not holds
    assert "| peak |" in md and "![The error](error.png)" in md
    assert f"- decay: {rate} 1/s" in md
    # a sentence wrapped over lines in the template is one paragraph
    line = next(ln for ln in md.splitlines() if "settle" in ln and "|" not in ln)
    assert line.endswith("as the paper says.") if holds else line.endswith(" s.")


def test_an_unknown_table_or_claim_in_the_template_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(KeyError, match="nothing"):
        add_block(Document("t"), "[[table nothing]]", {}, {})
    p = paper(tmp_path)
    (tmp_path / "tiny.md.j2").write_text("{{ claims['not a claim'].holds }}\n")
    import jinja2

    with pytest.raises(jinja2.UndefinedError):
        reproduce(p, tmp_path / "out", FakeSource(6.0))


def test_derived_runs_are_decided_like_the_others(tmp_path: Path) -> None:
    """A run derived from the gathered ones (the decay made slower) is read by the checks;
    its spread spec counts among the runs re-run over the claims distribution."""
    from dataclasses import replace

    from fixedtime.report.spread import RunSpec

    slow = replace(
        checks(None)[0],
        claim="The slow error settles within 1 s",
        needs=("slow",),
        measure=lambda r: settle({"decay": r["slow"]}),
        breaks=lambda r: {**r, "slow": stretched(r["slow"], "e", 10.0)},
    )
    spec = RunSpec("tiny/decay", "none", {"rate": 3.0})
    for factor, holds in ((1.5, True), (3.0, False)):  # settles at 0.75 s, 1.5 s
        p = replace(
            paper(tmp_path),
            checks=lambda values: [*checks(values), slow],
            derived=lambda got, f=factor: {"slow": stretched(got["decay"], "e", f)},
            derived_spread={"slow": spec},
        )
        summary = reproduce(p, tmp_path / "out", FakeSource(6.0), claims_trials=0)
        assert [c.holds for c in summary.claims] == [True, holds]
    assert p.spread_runs == {"slow": spec} and p.n_runs(0) == 1 and p.n_runs(8) == 2


def test_blocks_become_headings_bullets_images_and_paragraphs() -> None:
    doc = Document("t")
    for block in ("### A heading", "- one\n- two\n  continued", "![cap](f.png)", "a\nb"):
        add_block(doc, block, {}, {})
    assert doc.blocks == [
        ("h", (3, "A heading")),
        ("ul", ["one", "two continued"]),
        ("img", ("f.png", "cap")),
        ("p", "a b"),
    ]


def test_a_paper_registers_by_key_and_declares_its_wall_time(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setattr(registry, "PAPERS", {})
    monkeypatch.setattr(registry, "REPRODUCTIONS", {})
    p = registry.register_paper(paper(tmp_path))
    assert registry.PAPERS["tiny"] is p and registry.REPRODUCTIONS["tiny"] == __name__
    assert registry.cold_wall_s("tiny") == 0.0
    assert p.n_runs(0) == 1 and p.n_runs(8) == 1  # no spread runs


def test_builtin_papers_are_found_by_their_templates() -> None:
    for path in registry.TEMPLATES.glob("*.md.j2"):
        key = path.name.removesuffix(".md.j2")
        assert registry.REPRODUCTIONS[key] == f"fixedtime.report.{key.replace('-', '_')}"


def test_shared_perturbations() -> None:
    t = np.linspace(0.0, 1.0, 11)
    run = TrialRun(xr.Dataset({"x": ("time", t.copy())}, coords={"time": t}), {})
    assert np.allclose(stretched(run, "x", 2.0).dataset.x.values, t / 2)
    assert np.allclose(delayed(run, "x", 0.5).dataset.x.values, np.clip(t - 0.5, 0, None))
    assert np.allclose(interp_time(run, "x", t + 0.05), np.clip(t + 0.05, None, 1.0))
    w = windowed(run, "x", 0.2, 0.4, lambda v: v + 1).dataset.x.values
    assert np.allclose(w - t, [0, 0, 1, 1, 1, 0, 0, 0, 0, 0, 0])
    assert first_time(t >= 0.5, t) == 0.5 and np.isnan(first_time(t < 0.5, t))
    assert ratio(1.0, 2.0) == 0.5 and np.isnan(ratio(1.0, 0.0))


def test_retimed_signals_keep_their_dimension_order() -> None:
    """A batch's signal with ``trial`` before ``time`` is stretched and delayed per trial."""
    t = np.linspace(0.0, 1.0, 11)
    x = np.stack([t, 2 * t, 3 * t])  # (trial, time)
    run = TrialRun(xr.Dataset({"x": (("trial", "time"), x)}, coords={"time": t}), {})
    s = stretched(run, "x", 2.0).dataset.x
    assert s.dims == ("trial", "time") and np.allclose(s.values, x / 2)
    d = delayed(run, "x", 0.5).dataset.x
    assert d.dims == ("trial", "time") and np.allclose(d.values[2], 3 * np.clip(t - 0.5, 0, None))


def test_a_monte_carlo_run_is_asked_as_one_and_read_with_its_values(tmp_path: Path) -> None:
    """A PaperRun with trials asks the source for a Monte Carlo store (its options passed
    on) and is read as one run over the trials, with the scenario's resolved values."""
    from fixedtime.report.paper import gather

    asked = {}

    class Source(FakeSource):
        def montecarlo(self, scenario: str, n: int, out: Path, **kwargs: Any) -> xr.Dataset:
            asked.update(scenario=scenario, n=n, out=out, **kwargs)
            return xr.Dataset({"e": (("trial", "time"), np.zeros((n, 3)))})

    p = Paper(
        key="tiny",
        paper="tiny-paper",
        title="t",
        runs={
            "mc": PaperRun(
                scenario="arm-admittance/fig2",
                controller="tsm",
                directory="mc",
                overrides={"t_final": 1.0},
                trials=4,
                options={"seed": 3},
            )
        },
        checks=checks,
        template="none.md.j2",
    )
    got = gather(p, Source(1.0), tmp_path)
    assert asked == {
        "scenario": "arm-admittance/fig2",
        "n": 4,
        "out": tmp_path / "mc",
        "controller": "tsm",
        "overrides": {"t_final": 1.0},
        "seed": 3,
    }
    assert got["mc"].dataset.sizes["trial"] == 4
    assert got["mc"].values["t_final"] == 1.0 and "tsm.K" in got["mc"].values


PLUGIN = """
from pathlib import Path

from fixedtime.report.claims import Check, at_most
from fixedtime.report.paper import Paper, PaperRun
from fixedtime.report.registry import register_paper
from fixedtime.report.signals import replaced, scaled


def peak(runs):
    return float(abs(runs["short"].dataset.e).max())


register_paper(
    Paper(
        key="plugin-paper",
        paper="a-plugin-paper",
        title="Reproduction: a paper from a plugin",
        runs={
            "short": PaperRun(
                scenario="arm-admittance/fig2",
                controller="nsft",
                directory="short",
                overrides={"t_final": 0.2},
            )
        },
        checks=lambda values: [
            Check(
                claim="The error stays below 1 rad",
                source="Sec. 1",
                measure=peak,
                rule=at_most(1.0),
                needs=("short",),
                unit="rad",
                breaks=lambda r: replaced(r, "short", lambda x: scaled(x, "e", 1e3)),
            )
        ],
        template="plugin-paper.md.j2",
        templates=Path(__file__).parent,
        cold_wall_s=1.0,
    )
)
"""


def test_a_plugin_file_adds_a_paper_that_reproduces(tmp_path: Path, monkeypatch) -> None:
    """A plugin registers a Paper (its template beside it); reproduce_paper runs it by key
    (a short real simulation) and writes its report, claims and summary."""
    from fixedtime.report.reproduce import reproduce_paper
    from fixedtime.scenarios.registry import load_plugin

    monkeypatch.setattr(registry, "PAPERS", dict(registry.PAPERS))
    (tmp_path / "plugin.py").write_text(PLUGIN)
    (tmp_path / "plugin-paper.md.j2").write_text(
        "{% set c = claims['The error stays below 1 rad'] %}\n"
        "The error {{ 'stays' if c.holds else 'does not stay' }} below 1 rad.\n\n"
        "{{ table('claims') }}\n"
    )
    try:
        load_plugin(tmp_path / "plugin.py")
        assert registry.cold_wall_s("plugin-paper") == 1.0
        summary = reproduce_paper("plugin-paper", tmp_path / "out", claims_trials=0)
    finally:
        registry.REPRODUCTIONS.pop("plugin-paper", None)
    assert summary.paper == "a-plugin-paper" and summary.claims[0].holds is True
    md = (tmp_path / "out" / "report.md").read_text()
    assert md.startswith("# Reproduction: a paper from a plugin") and "The error stays" in md
    assert (tmp_path / "out" / "summary.json").exists()
    assert (tmp_path / "out" / "runs" / "short" / "run.json").exists()
