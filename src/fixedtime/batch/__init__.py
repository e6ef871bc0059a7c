"""Many runs of scenarios: Monte Carlo runs and parameter sweeps, chunked on Dask.

``batch`` sits above ``scenarios`` and drives them (``analysis`` and ``report`` read the
results). The modules, bottom up:

* :mod:`~fixedtime.batch.trials`: the arguments of a run and the plan of its trials (seeded
  draws, grid points, one ``SimConfig``);
* :mod:`~fixedtime.batch.simulate`: a set of trials simulated in ``vmap`` lanes of a fixed
  width, derived and measured;
* :mod:`~fixedtime.batch.store`: the Zarr store of the trials, the manifest, atomic and
  fsynced writes;
* :mod:`~fixedtime.batch.executors`: the chunk task and where it runs (this process, a
  pinned Dask LocalCluster, a scheduler address);
* :mod:`~fixedtime.batch.ahead`: the workers' XLA environment and the driver's compile
  of their program before it submits;
* :mod:`~fixedtime.batch.processes`: named tasks in N processes, the longest first (the
  papers of ``fixedtime reproduce all``);
* :mod:`~fixedtime.batch.montecarlo`: :func:`run_montecarlo`, :func:`run_sweep`,
  :func:`replay_trial` and :func:`estimate_cost`, which create or resume ``DIR`` and run it.

The per-trial statistics (:func:`~fixedtime.analysis.trials.summarize`) are pure
functions of results and live in :mod:`fixedtime.analysis.trials`.
"""

from __future__ import annotations

from fixedtime.analysis.trials import summarize, wide_metrics
from fixedtime.batch.montecarlo import (
    ERRORED,
    MonteCarloInterrupted,
    MonteCarloResult,
    estimate_cost,
    replay_trial,
    run_montecarlo,
    run_sweep,
)
from fixedtime.batch.store import (
    FORMAT,
    MANIFEST,
    STORE,
    check_arguments,
    load_manifest,
    open_trials,
)
from fixedtime.batch.trials import (
    BATCH,
    MODELS,
    MonteCarloArgs,
    grid_point,
    grid_size,
    monte_carlo_args,
    prepare_trial,
    sampler_of,
    trial_sample,
)

__all__ = [
    "BATCH",
    "ERRORED",
    "FORMAT",
    "MANIFEST",
    "MODELS",
    "STORE",
    "MonteCarloArgs",
    "MonteCarloInterrupted",
    "MonteCarloResult",
    "check_arguments",
    "grid_point",
    "grid_size",
    "load_manifest",
    "monte_carlo_args",
    "open_trials",
    "estimate_cost",
    "prepare_trial",
    "replay_trial",
    "run_montecarlo",
    "run_sweep",
    "sampler_of",
    "summarize",
    "trial_sample",
    "wide_metrics",
]
