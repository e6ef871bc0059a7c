"""A stand-in paper for the tests of ``reproduce_papers``: what its reproduction does is read
from ``plan.json`` beside its directory ({key: {"sleep": s, "fail": bool, "die": bool}}; a
paper told to die ends its process), and it records its process, its XLA environment and
when it ran."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from fixedtime.report.claims import Claim, Summary

N_RUNS = 1


def reproduce(out_dir: Path, runs, claims_trials: int = 0) -> Summary:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plan = json.loads((out.parent / "plan.json").read_text())[out.name]
    t0 = time.time()
    runs.stage("simulating", f"{out.name}/run")
    time.sleep(plan.get("sleep", 0.0))
    if plan.get("die"):
        os._exit(3)
    if plan.get("fail"):
        raise RuntimeError(f"{out.name} was told to fail")
    record = {
        "pid": os.getpid(),
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
        "start": t0,
        "end": time.time(),
    }
    (out / "ran.json").write_text(json.dumps(record))
    runs.progress.advance(stage="done", detail=f"{out.name}/run")
    claim = Claim(claim=f"{out.name} ran", source="test", ours=1.0, holds=True)
    return Summary(paper=out.name, claims=[claim], out_dir=out, claims_trials=claims_trials)
