"""What the tests of ``fixedtime.batch`` share: scenarios registered by a plugin (a
sampler that diverges, one that raises, one that changes the time grid, a slow one, none),
a short fig2 run, and array comparisons of two stores."""

from __future__ import annotations

import numpy as np

from fixedtime import batch as mc
from fixedtime.batch.trials import load_plugins_once
from results_support import same_values

FIG2 = "arm-admittance/fig2"
SHORT = {"t_final": 0.3, "output_dt": 0.01}
SYNC = {"scheduler": "synchronous", "progress": False, "overrides": SHORT}

PLUGIN = """
import dataclasses, time
from fixedtime.scenarios.arm_admittance import FIG2, _sample
from fixedtime.scenarios.registry import register_scenario

def _diverge(v, rng):
    u = rng.random()
    return {**_sample(v, rng), "qdot0": (2000.0, 0.0) if u < 0.3 else (0.0, 0.0)}

def _broken(v, rng):
    if rng.random() < 0.3:
        raise ValueError("broken trial")
    return _sample(v, rng)

def _timegrid(v, rng):
    return {"t_final": 0.3 + 0.01 * rng.integers(1, 5)}

def _slow(v, rng):
    time.sleep(0.25)
    return _sample(v, rng)

for name, fn in [("diverge", _diverge), ("broken", _broken), ("timegrid", _timegrid),
                 ("slow", _slow), ("nosample", None)]:
    register_scenario(dataclasses.replace(FIG2, id=f"test-mc/{name}", sample=fn))
"""


def write_plugin(tmp_path_factory) -> str:
    """PLUGIN written to a file and loaded; its absolute path (workers load it again)."""
    path = tmp_path_factory.mktemp("plugin") / "mc_scenarios.py"
    path.write_text(PLUGIN)
    load_plugins_once([str(path.resolve())])
    return str(path.resolve())


def run_reference(tmp_path_factory) -> mc.MonteCarloResult:
    """6 trials of fig2 in chunks of 3, uninterrupted."""
    out = tmp_path_factory.mktemp("mc") / "ref"
    return mc.run_montecarlo(FIG2, 6, chunk=3, out_dir=out, **SYNC)


def arrays(out_dir) -> dict[str, np.ndarray]:
    ds = mc.open_trials(out_dir).load()
    return {k: np.asarray(ds[k].values) for k in ds.variables}


def assert_same_arrays(a, b) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert same_values(a[k], b[k]), k


def cli_script(path, argv: list[str]):
    """A script at ``path`` that runs ``fixedtime <argv>`` as the CLI does (its own
    process, so the driver's XLA backend starts there)."""
    import textwrap

    path.write_text(
        textwrap.dedent(
            f"""
            import typer
            from fixedtime.cli.montecarlo import register
            app = typer.Typer()
            app.callback()(lambda: None)
            register(app)
            if __name__ == "__main__":
                app({argv!r})
            """
        )
    )
    return path
