"""Sweeps: Monte Carlo and grid studies over plants, steps, sensors and controllers.

>>> import aiactl.sweep as sw                                    # doctest: +SKIP
>>> table = sw.run("experiments/sweeps/paper-spread.toml", out="results/spread")  # doctest: +SKIP
>>> sw.summarize(table)["PI"]["metrics"]["itae"]["median"]                   # doctest: +SKIP

* :func:`run` runs a sweep (all cores, or a Dask cluster) and returns a pyarrow Table;
* :func:`load` reads the table of a sweep folder;
* :func:`load_spec` reads a sweep file (format in docs/sweeps.md);
* :func:`summarize` gives per-controller percentiles and failure counts.
"""

from .engine import FAILURES, MAX_RUNS, METRIC_COLUMNS, estimate, failure_causes, load, run, run_chunk, verify_chunk
from .report import SUMMARY_METRICS, rerun, summarize, worst_runs, write_report
from .spec import EXAMPLE_SWEEP, Axis, RunBatch, RunInput, SweepSpec, load_spec, parse_spec

__all__ = ["run", "load", "load_spec", "parse_spec", "summarize", "worst_runs", "write_report", "rerun",
           "run_chunk", "failure_causes", "SweepSpec", "Axis", "RunInput", "RunBatch", "FAILURES", "METRIC_COLUMNS",
           "SUMMARY_METRICS", "EXAMPLE_SWEEP", "MAX_RUNS", "estimate", "verify_chunk"]
