"""A paper's reproduction as data, and the one driver that runs any paper.

A :class:`Paper` says everything a reproduction does; nothing else is written per paper:

- ``runs``: name -> :class:`PaperRun` (scenario, controller, overrides, the directory under
  ``DIR/runs``, ``trials`` for a Monte Carlo run, ``spread`` to re-run it over the claims
  distribution). Every measure, figure and table reads the runs by these names.
- ``checks``: a function of the runs' resolved values (name -> values) giving the
  :class:`~fixedtime.report.claims.Check` list, in the order of the claims table. Put them
  in ``report/<paper>_claims.py``, with the measures and ``breaks`` they use.
- ``figures``: file name -> function of the :class:`Reproduction` returning a matplotlib
  figure (the driver saves it at ``dpi``).
- ``tables``: :class:`Table` s (a key the template names, a function of the
  :class:`Reproduction` giving a DataFrame, and the CSV file written, if any).
- ``published``: the paper's printed numbers (cells of its tables), for checks and tables.
- ``derived``: optional, a function of the gathered runs (name -> run) giving further
  runs by name that the checks, figures and tables read like the others (a batched run
  split per trial, an analysis sweep); ``derived_spread``: the :class:`RunSpec` each such
  run is re-run as over the claims distribution.
- ``derive``: optional, a function of the :class:`Reproduction` giving further numbers
  (name -> value) for tables and prose (e.g. a bound computed from the plant).
- ``template``: the prose, a Jinja2 template in ``report/templates/<key>.md.j2``.
- ``cold_wall_s``: the expected wall time of a cold reproduction, for scheduling papers in
  parallel (longest first).

:func:`reproduce` asks a :class:`~fixedtime.report.runs.RunSource` for the runs, decides
the checks at the paper's setting and (``claims_trials > 0``) over the claims distribution
(:func:`~fixedtime.report.spread.decide_over`), writes the figures, ``claims.csv`` and the
tables' CSVs, then renders the template into a :class:`~fixedtime.report.document.Document`
(``report.md``, ``report.html``).

The template is Markdown in blocks separated by blank lines: ``## heading``, ``- item``
lines (a line not starting with ``- `` continues the item above), ``![caption](file.png)``,
``{{ table('key') }}`` (``'claims'`` is the claims table), and paragraphs (lines joined by
one space). It sees ``claims`` (claim text -> decided
:class:`~fixedtime.report.claims.Claim`), ``runs``, ``values``, ``numbers`` (from
``derive``), ``published``, ``claims_trials``, ``runs_dir`` and ``paper``. Every sentence
that states a result is chosen by a verdict or a number, e.g.
``{% if claims['...'].holds %}...{% else %}...{% endif %}``.

A paper is registered with :func:`fixedtime.report.registry.register_paper` when its module
is imported; the built-in papers are found by their templates.

A new paper follows ``report/arm_admittance.py``: its measures, perturbations and checks
in ``report/<paper>_claims.py`` (shared helpers from :mod:`fixedtime.report.signals`); its
runs as :class:`PaperRun` s; each figure a function of the :class:`Reproduction` that
returns the figure; each table a :class:`Table`; what the prose needs beyond the claims in
``derive``; the prose as ``templates/<key>.md.j2``, one branch per verdict where a sentence
states a result; the module ends with ``PAPER = register_paper(Paper(...))``. ``fixedtime
report DIR`` (a replay) re-renders saved runs with changed code, so a change of a report's
structure is checked by comparing its CSVs byte for byte.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jinja2
import pandas as pd

from fixedtime.report.claims import Check, Claim, Summary, TrialRun, claims_frame
from fixedtime.report.document import INDEX_NAV, Document, Link
from fixedtime.report.spread import RunSpec, decide_over

TEMPLATES = Path(__file__).parent / "templates"
TEMPLATE_SUFFIX = ".md.j2"


@dataclass(frozen=True, kw_only=True)
class PaperRun:
    """One run of a reproduction, simulated into (or read from) ``DIR/runs/<directory>``.

    ``trials > 0`` makes it a Monte Carlo run of that many trials (``options``: further
    arguments of :func:`fixedtime.batch.run_montecarlo`); ``spread`` re-runs it over the
    claims distribution for the checks with ``spread`` that read it."""

    scenario: str
    controller: str
    directory: str
    overrides: Mapping[str, Any] = field(default_factory=dict)
    trials: int = 0
    options: Mapping[str, Any] = field(default_factory=dict)
    spread: bool = False

    @property
    def spec(self) -> RunSpec:
        return RunSpec(self.scenario, self.controller, self.overrides)


@dataclass(frozen=True, kw_only=True)
class Table:
    """A table of the report: ``key`` (named by the template), ``build`` (a function of the
    :class:`Reproduction`), ``csv`` (the file written beside the report, or None)."""

    key: str
    build: Callable[[Reproduction], pd.DataFrame]
    csv: str | None = None
    floatfmt: str = ".4g"


@dataclass(frozen=True, kw_only=True)
class Paper:
    """A paper's reproduction (see the module docstring for each field)."""

    key: str
    paper: str
    title: str
    runs: Mapping[str, PaperRun]
    checks: Callable[[Mapping[str, Mapping[str, Any]]], Sequence[Check]]
    template: str
    figures: Mapping[str, Callable[[Reproduction], Any]] = field(default_factory=dict)
    tables: Sequence[Table] = ()
    published: Mapping[str, Any] = field(default_factory=dict)
    derive: Callable[[Reproduction], Mapping[str, Any]] | None = None
    derived: Callable[[Mapping[str, Any]], Mapping[str, Any]] | None = None
    derived_spread: Mapping[str, RunSpec] = field(default_factory=dict)
    cold_wall_s: float = 0.0
    dpi: int = 110
    templates: Path = TEMPLATES
    nav: Sequence[Link] = tuple(INDEX_NAV)

    @property
    def spread_runs(self) -> dict[str, RunSpec]:
        """The runs re-run over the claims distribution, by name."""
        return {**{n: r.spec for n, r in self.runs.items() if r.spread}, **self.derived_spread}

    def n_runs(self, claims_trials: int) -> int:
        """Runs of one reproduction (the progress total): each run, and each spread run's
        trials as one more when ``claims_trials > 0``."""
        return len(self.runs) + (len(self.spread_runs) if claims_trials > 0 else 0)


@dataclass
class Reproduction:
    """A paper's runs and decided claims: what figures, tables and the template read."""

    paper: Paper
    out_dir: Path
    runs: dict[str, Any]  # name -> RunResult, or TrialRun over a Monte Carlo run's trials
    claims: list[Claim]
    claims_trials: int
    numbers: dict[str, Any] = field(default_factory=dict)

    @property
    def runs_dir(self) -> Path:
        return self.out_dir / "runs"

    @property
    def values(self) -> dict[str, Mapping[str, Any]]:
        return {k: r.values for k, r in self.runs.items()}

    @property
    def by_claim(self) -> dict[str, Claim]:
        """Decided claims by their text."""
        return {c.claim: c for c in self.claims}


def gather(paper: Paper, runs: Any, runs_dir: Path) -> dict[str, Any]:
    """Every run of ``paper`` from the :class:`~fixedtime.report.runs.RunSource`, in order,
    then its ``derived`` runs."""
    from fixedtime.scenarios.registry import get_scenario, resolve

    got: dict[str, Any] = {}
    for name, r in paper.runs.items():
        out = runs_dir / r.directory
        if r.trials <= 0:
            got[name] = runs.run(r.scenario, r.controller, dict(r.overrides), out)
            continue
        kwargs = dict(controller=r.controller, overrides=dict(r.overrides), **r.options)
        ds = runs.montecarlo(r.scenario, r.trials, out, **kwargs)
        values = resolve(get_scenario(r.scenario), r.controller, r.overrides)
        got[name] = TrialRun(ds, values)
    if paper.derived is not None:
        runs.stage("analysing", "derived runs")
        got.update(paper.derived(got))
    return got


def decide(
    paper: Paper, got: Mapping[str, Any], claims_trials: int, runs: Any, runs_dir: Path
) -> list[Claim]:
    """The claims of ``paper`` on its runs ``got``, with their fractions over
    ``claims_trials`` trials of the claims distribution (none when 0)."""
    checks = list(paper.checks({k: r.values for k, r in got.items()}))
    texts = [c.claim for c in checks]
    if len(set(texts)) != len(texts):
        raise ValueError(f"{paper.key}: two checks state the same claim")
    claims = [c.decide(got) for c in checks]
    if claims_trials > 0:
        claims = decide_over(
            checks, claims, paper.spread_runs, claims_trials, runs_dir / "claims", runs=runs
        )
    return claims


def reproduce(
    paper: Paper, out_dir: str | Path, runs: Any = None, claims_trials: int = 0
) -> Summary:
    """Reproduce ``paper`` into ``out_dir`` (runs from ``runs``, a
    :class:`~fixedtime.report.runs.RunSource`; a simulating one by default)."""
    from fixedtime.report.runs import RunSource
    from fixedtime.report.signals import save_figure

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = runs or RunSource(paper.key)
    runs.progress.total = paper.n_runs(claims_trials)
    got = gather(paper, runs, out / "runs")
    claims = decide(paper, got, claims_trials, runs, out / "runs")
    r = Reproduction(paper, out, got, claims, claims_trials)
    if paper.derive is not None:
        r.numbers = dict(paper.derive(r))

    runs.stage("writing", "figures and tables")
    for name, draw in paper.figures.items():
        save_figure(draw(r), out / name, dpi=paper.dpi)
    frames = {"claims": claims_frame(claims)}
    frames["claims"].to_csv(out / "claims.csv", index=False)
    for t in paper.tables:
        frames[t.key] = t.build(r)
        if t.csv is not None:
            frames[t.key].to_csv(out / t.csv, index=False)

    runs.stage("reporting", "report.md, report.html")
    floatfmt = {t.key: t.floatfmt for t in paper.tables}
    render(paper, r, frames, floatfmt).write(out)
    return Summary(paper=paper.paper, claims=claims, out_dir=out, claims_trials=claims_trials)


# ----------------------------------------------------------------------------- prose
_TABLE = re.compile(r"^\[\[table (\S+)\]\]$")
_IMAGE = re.compile(r"^!\[(.*)\]\((\S+)\)$")


def render_text(paper: Paper, r: Reproduction) -> str:
    """The paper's template rendered with the reproduction's verdicts and numbers."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(paper.templates),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        autoescape=False,
    )
    template = env.get_template(paper.template)
    return template.render(
        paper=paper,
        claims=r.by_claim,
        runs=r.runs,
        values=r.values,
        numbers=r.numbers,
        published=paper.published,
        claims_trials=r.claims_trials,
        runs_dir=r.runs_dir,
        table=lambda key: f"[[table {key}]]",
    )


def render(
    paper: Paper,
    r: Reproduction,
    tables: Mapping[str, pd.DataFrame],
    floatfmt: Mapping[str, str] | None = None,
) -> Document:
    """The report as a :class:`Document`: the rendered template's blocks, in order."""
    doc = Document(paper.title, nav=list(paper.nav))
    for block in re.split(r"\n[ \t]*\n", render_text(paper, r)):
        add_block(doc, block, tables, floatfmt or {})
    return doc


def add_block(
    doc: Document, block: str, tables: Mapping[str, pd.DataFrame], floatfmt: Mapping[str, str]
) -> None:
    """One block of rendered template text onto ``doc`` (see the module docstring)."""
    lines = [ln.strip() for ln in block.strip().splitlines() if ln.strip()]
    if not lines:
        return
    head = lines[0]
    if head.startswith("#"):
        level = len(head) - len(head.lstrip("#"))
        doc.heading(" ".join([head[level:].strip(), *lines[1:]]), level)
    elif head.startswith("- "):
        items: list[str] = []
        for ln in lines:
            if ln.startswith("- "):
                items.append(ln[2:])
            else:
                items[-1] += " " + ln
        doc.bullets(items)
    elif len(lines) == 1 and (m := _TABLE.match(head)):
        key = m.group(1)
        if key not in tables:
            raise KeyError(f"the template names table {key!r}; tables: {sorted(tables)}")
        doc.table(tables[key], floatfmt.get(key, ".4g"))
    elif len(lines) == 1 and (m := _IMAGE.match(head)):
        doc.image(m.group(2), m.group(1))
    else:
        doc.text(" ".join(lines))
