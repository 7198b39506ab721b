"""The evaluation harness: policies x scenarios x delays x topologies x seeds, on identical seeds.

Every episode is a job with a stable id. For a given seed every policy meets identical conditions,
because the environment draws initial states, topology, every delay and every drop from the seed
alone. A *cell* is the jobs (seeds) that share a policy, scenario, delay setting and topology: the
report's unit. The unit of work is larger: the jobs that share a policy and a scenario run as the
worlds of one batch, each world with its own delay and graph (:func:`run_unit`), in worker
processes (or Ray tasks); each finished unit's rows are appended, flushed, to
``episodes.partial.csv``, so an interrupted sweep loses at most the units in flight. At the end
the rows are sorted into canonical job order and ``episodes.csv`` is written atomically, once.
``manifest.json`` records what the sweep is; ``resume=True`` refuses a sweep that differs from it,
discards a cut or malformed trailing row, and runs only what is missing, so a resumed sweep gives
the same bytes as an uninterrupted one. ``episodes.digests`` holds a digest per finished row,
appended after it: resume keeps a row only when it matches (an edited row is refused, a row
whose digest was never appended runs again). One sweep writes a folder at a time (a lock naming
its holder, ``util.lock``), and worker processes end with the sweep's process however it ends.
``report.md`` and ``robustness.png`` summarise the sweep with intervals that respect each metric's
range.

Modules: ``sweep`` (what a sweep is), ``runner`` (running units, processes or Ray), ``store`` (CSV,
working file, manifest, resume), ``stats`` (intervals and cell tables), ``report`` (report.md);
the figures are drawn by ``auv_formation_env.visual.sweep_plots``.
"""

from .report import write_report
from .runner import EXECUTORS, evaluate, run_job, run_unit
from .stats import aggregate, count_interval, mean_interval, proportion_interval, summary
from .store import read_rows, sweep_manifest, write_rows
from .sweep import (
    COLUMNS,
    EPISODES,
    MANIFEST,
    MAX_BATCH,
    SCENARIO_DELAY,
    WORKERS_PER_CORE,
    WORKING,
    Sweep,
    cell_key,
    cells,
    max_workers,
    units,
    work_units,
)

__all__ = [
    "COLUMNS",
    "EPISODES",
    "EXECUTORS",
    "MANIFEST",
    "MAX_BATCH",
    "SCENARIO_DELAY",
    "WORKERS_PER_CORE",
    "WORKING",
    "Sweep",
    "aggregate",
    "cell_key",
    "cells",
    "count_interval",
    "evaluate",
    "max_workers",
    "mean_interval",
    "proportion_interval",
    "read_rows",
    "run_job",
    "run_unit",
    "summary",
    "sweep_manifest",
    "units",
    "work_units",
    "write_report",
    "write_rows",
]
