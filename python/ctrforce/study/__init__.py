"""Design studies: Monte Carlo accuracy and sensor-placement studies (``ctrforce study``).

A study spec (TOML) names a robot, configurations, a load distribution, sensor layouts, tracker
noise levels and seeds, and estimator methods. Every combination of (configuration, load draw,
layout, noise level, noise seed) is one task: Cosserat simulates the robot holding that
configuration under that load for ``samples`` samples (the tracker log), and every method
estimates the same log. Runs are scored from sample ``skip`` on (``tracking.score``). Tasks run
on an ``engine.Engine``: serially, on a local Dask cluster or on a user's scheduler, with the
same results (every random draw derives from the spec's seed and the task's indices, never
from the worker or the order of completion).

A task that fails (no stable equilibrium for the truth, an estimator that cannot start) is a
row with ``status = "failed"`` and its error, not a lost row. Outputs (``write``): runs.parquet
(a row per run), samples.parquet (a row per run and sample), summary.md, plots, and for a
placement study the winning layout as a robot-file ``[[sensor]]`` block.

Modules: ``spec`` (the TOML spec), ``tasks`` (one task: simulate, estimate, score), ``results``
(run on an engine, tables, summary, files), ``plots``.
"""

from .plots import plots  # noqa: F401
from .results import RUN_COLUMNS, SAMPLE_COLUMNS, StudyResult, main, run, summary, tables, write  # noqa: F401
from .spec import KINDS, RANK_BY, Spec, StudyError, load_spec, parse_spec  # noqa: F401
from .tasks import run_task, scenario_toml, tasks  # noqa: F401
