"""Sweeps: generated scene families run at scale, reduced to a safety table.

- :mod:`app.sweeps.format`: the sweep file schema; :mod:`app.sweeps.family`: reading sweep
  files and generating their scenes (deterministic per seed);
- :mod:`app.sweeps.jobs`: one run (scene, planner setting, model) and its row, with
  :mod:`app.sweeps.outcome` (stalls: stuck or blocked) and :mod:`app.sweeps.route` (does a
  route exist, independently of the planner);
- :mod:`app.sweeps.runner`: local processes or a Dask cluster, rows streamed to disk, resume;
- :mod:`app.sweeps.stats` (rates, Wilson intervals, the speed split), :mod:`app.sweeps.report`
  (the tables) and :mod:`app.sweeps.plots`.
"""

from app.sweeps.family import Sweep, generate, load_sweep, loads_sweep, scene_hash
from app.sweeps.jobs import Job, folder_jobs, run_job, sweep_jobs
from app.sweeps.report import report
from app.sweeps.runner import read_rows, run_sweep
from app.sweeps.stats import summarize, wilson

__all__ = [
    "Job",
    "Sweep",
    "folder_jobs",
    "generate",
    "load_sweep",
    "loads_sweep",
    "read_rows",
    "report",
    "run_job",
    "run_sweep",
    "scene_hash",
    "summarize",
    "sweep_jobs",
    "wilson",
]
