"""``fixedtime reproduce`` and ``fixedtime report``: papers' reports, and the results index.

    fixedtime reproduce PAPER|all [--out DIR] [--resume] [--claims-trials N] [--no-progress]
    fixedtime report DIR [--no-progress]

``reproduce`` simulates every run of a paper into ``DIR/<paper>/runs`` and writes its
report; ``report`` re-renders the reports from those saved runs without simulating. Both
rewrite ``DIR/index.html`` and ``DIR/index.md`` over the papers present in ``DIR``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from fixedtime.report.spread import CLAIMS_TRIALS

ProgressOpt = Annotated[
    bool, typer.Option(help="Progress per paper and run on stderr (a bar on a terminal).")
]
INTERRUPTED = 130  # exit code after Ctrl-C, as a shell reports SIGINT


def _fail(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code=2)


def _index(root: Path) -> None:
    from fixedtime.report.index import write_index

    written = write_index(root)
    if written is not None:
        typer.echo(f"index: {written[1]} ({written[0].name})")


def _interrupted(exc: KeyboardInterrupt, out: Path, keys: list[str]) -> None:
    from fixedtime.report.reproduce import ReproductionInterrupted

    what = exc.what if isinstance(exc, ReproductionInterrupted) else "between papers"
    typer.echo(
        f"\ninterrupted: {what}. Runs already written under {out}/<paper>/runs stay readable "
        "(an unfinished run says so in its run.json's status). Continue with "
        f"`fixedtime reproduce {' '.join(keys) if len(keys) == 1 else 'all'} --out {out} "
        f"--resume` (simulates only the runs not yet saved), or re-render the papers whose "
        f"runs are complete with `fixedtime report {out}`.",
        err=True,
    )
    raise typer.Exit(code=INTERRUPTED)


def reproduce(
    paper: Annotated[str, typer.Argument(help="Paper key, or 'all'.")],
    out: Annotated[Path, typer.Option(help="Output directory.")] = Path("results"),
    resume: Annotated[
        bool, typer.Option(help="Reuse saved runs made with the same parameters.")
    ] = False,
    progress: ProgressOpt = True,
    claims_trials: Annotated[
        int,
        typer.Option(
            help="Trials of each scenario's claims distribution over which every comparative "
            "claim is also decided (its fraction and 95 % Wilson interval); 0 skips.",
            min=0,
        ),
    ] = CLAIMS_TRIALS,
    jobs: Annotated[
        int | None,
        typer.Option(
            help="Papers reproduced at once, by as many processes on one core each, each "
            "taking the next paper when it finishes one (default: the usable cores); 1 runs "
            "them one after the other in this process.",
            min=1,
            show_default=False,
        ),
    ] = None,
) -> None:
    """Regenerate a paper's figures and tables and a report of its claims."""
    from fixedtime import usable_cores
    from fixedtime.report.reproduce import REPRODUCTIONS, ReproductionFailed, reproduce_papers

    keys = sorted(REPRODUCTIONS) if paper == "all" else [paper]
    for key in keys:
        if key not in REPRODUCTIONS:
            _fail(f"unknown paper {key!r}; valid: all, {', '.join(sorted(REPRODUCTIONS))}")
    failed = []
    mode = "resume" if resume else "simulate"
    n_jobs = min(len(keys), jobs if jobs is not None else usable_cores())
    try:
        for key, summary in reproduce_papers(keys, out, mode, progress, claims_trials, n_jobs):
            typer.echo(summary.text)
            if not summary.ok:
                failed.append(key)
    except KeyboardInterrupt as exc:
        _index(out)
        _interrupted(exc, out, keys)
    except ReproductionFailed as exc:
        _index(out)
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(code=1) from exc
    _index(out)
    if failed:
        typer.echo(f"claims not reproduced in: {', '.join(failed)} (see the reports)", err=True)


def paper_dirs(path: Path) -> tuple[Path, list[tuple[str, Path]]]:
    """(results root, [(paper key, paper dir)]) for a results root or one paper's dir."""
    from fixedtime.report.index import SUMMARY
    from fixedtime.report.reproduce import REPRODUCTIONS

    if (path / "runs").is_dir() or (path / SUMMARY).exists():
        key = path.resolve().name
        if (path / SUMMARY).exists():
            key = json.loads((path / SUMMARY).read_text()).get("key", key)
        if key not in REPRODUCTIONS:
            raise ValueError(
                f"cannot tell which paper {path} holds (its name is not one of "
                f"{', '.join(sorted(REPRODUCTIONS))})"
            )
        return path.parent, [(key, path)]
    found = [(k, path / k) for k in sorted(REPRODUCTIONS) if (path / k / "runs").is_dir()]
    if not found:
        raise ValueError(
            f"{path} holds no saved reproduction (no {path}/<paper>/runs for a paper in "
            f"{', '.join(sorted(REPRODUCTIONS))}): run `fixedtime reproduce all --out {path}` "
            "first"
        )
    return path, found


def report(
    directory: Annotated[
        Path, typer.Argument(metavar="DIR", help="A results root, or one paper's directory.")
    ],
    progress: ProgressOpt = True,
) -> None:
    """Re-render reports and the index from saved runs, without simulating."""
    from fixedtime.report.reproduce import reproduce_paper
    from fixedtime.report.runs import ReplayError

    if not directory.is_dir():
        _fail(f"{directory} is not a directory")
    try:
        root, papers = paper_dirs(directory)
    except ValueError as exc:
        _fail(str(exc))
    errors = []
    try:
        for key, path in papers:
            try:
                summary = reproduce_paper(key, path, mode="replay", progress=progress)
            except ReplayError as exc:
                errors.append(f"{key}: {exc}")
                typer.echo(f"error: {key}: {exc}", err=True)
                continue
            typer.echo(summary.text)
    except KeyboardInterrupt:
        typer.echo(f"\ninterrupted; rerun `fixedtime report {directory}`", err=True)
        raise typer.Exit(code=INTERRUPTED) from None
    _index(root)
    if errors:
        raise typer.Exit(code=2)


def register(app: typer.Typer) -> None:
    """Add the ``reproduce`` and ``report`` commands to ``app``."""
    app.command("reproduce")(reproduce)
    app.command("report")(report)
