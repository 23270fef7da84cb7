"""Studies over many runs: error against run time, parameter sweeps with replicate seeds, and
studies over specimens.

Pure Python over :func:`lmpdem.runner.run`; every study point is a normal run folder under the
study folder (``lmpdem status DIR`` lists them, ``lmpdem show DIR/POINT`` prints one), named
like the folders of ``lmpdem submit --sweep`` (``KEY-VALUE``), so a study can be written as
batch jobs (``write_only=True``), run on a cluster and summarised here afterwards
(``summarize_only=True``). The concepts, one module each:

* :mod:`~lmpdem.study.points`: a study's runs (:class:`Point`), the ``--set``/``--ladder``
  values (:func:`parse_value`, :func:`parse_overrides`, :class:`Ladder`,
  :func:`parse_ladder`), folder names, the checks of every point before any run
  (:func:`check_keys`, :func:`validate_point`, :func:`resolved_params`), reading a finished
  run back (:func:`collect`, :func:`folder_status`) and running them (:func:`run_points`).
* :mod:`~lmpdem.study.errortime`: error against run time (:func:`errortime`): ladders of one
  setting each, the deviation of every point from its ladder's reference (the most
  expensive point unless one is named), the cheapest setting within the tolerance (5 %),
  verified by one more run.
* :mod:`~lmpdem.study.sweep`: parameter sweeps (:func:`sweep`): every combination of the
  varied values times replicate seeds; per combination the mean, standard deviation and
  95 % confidence interval (Student t) of each numeric result (:func:`replicate_stats`).
* :mod:`~lmpdem.study.specimens`: studies over specimens (``lmpdem study specimens``): a
  ``specimen`` per setting and seed, a ``uniaxial`` test on each, statistics over seeds
  (:func:`run_specimens`), or the same as a batch job array (:func:`write_specimen_jobs`).
* :mod:`~lmpdem.study.report`: tables, CSV, JSON and figures of the studies
  (:func:`write_errortime`, :func:`errortime_table`, :func:`write_sweep`, :func:`sweep_table`).
* :mod:`~lmpdem.study.cli`: the ``lmpdem study`` command.

``lmpdem.study.errortime`` and ``lmpdem.study.sweep`` are the study functions; their modules
are imported by their full names (``from lmpdem.study.sweep import SEED_KEYS``).

Example:
    >>> ladders = [parse_ladder("rate_speedup=1000,3000")]
    >>> ladders[0].values
    (1000, 3000)
    >>> st = errortime("uniaxial", ladders, {"diameter_m": 0.02, "height_m": 0.02},
    ...                out="runs/et")                                   # doctest: +SKIP
    >>> st.recommended                                                  # doctest: +SKIP
    {'rate_speedup': 3000}
"""

from __future__ import annotations

from .convergence import NOISE_RUNS, NoiseFloor, noise_floor, plan_noise, zero_limit
from .errortime import (
    DEFAULT_METRICS,
    FALLBACK_METRICS,
    TOLERANCE,
    ErrorTimeStudy,
    default_metrics,
    errortime,
    plan_errortime,
)
from .points import (
    Ladder,
    Point,
    check_keys,
    collect,
    fmt_value,
    folder_name,
    folder_status,
    param_signature,
    parse_ladder,
    parse_overrides,
    parse_value,
    resolved_params,
    run_points,
    validate_point,
)
from .report import (
    errortime_table,
    plot_errortime,
    plot_sweep,
    point_record,
    sweep_table,
    write_errortime,
    write_sweep,
)
from .specimens import plan as plan_specimens
from .specimens import run as run_specimens
from .specimens import write_jobs as write_specimen_jobs
from .sweep import (
    SEED_KEYS,
    SweepStudy,
    plan_sweep,
    replicate_stats,
    seed_key_of,
    summarize_groups,
    sweep,
    t_quantile_975,
)

__all__ = [
    # points
    "Ladder", "Point", "check_keys", "collect", "fmt_value", "folder_name", "folder_status",
    "param_signature", "parse_ladder", "parse_overrides", "parse_value", "resolved_params",
    "run_points", "validate_point",
    # errortime
    "DEFAULT_METRICS", "FALLBACK_METRICS", "TOLERANCE", "ErrorTimeStudy", "default_metrics",
    "errortime", "plan_errortime",
    # convergence
    "NOISE_RUNS", "NoiseFloor", "noise_floor", "plan_noise", "zero_limit",
    # sweep
    "SEED_KEYS", "SweepStudy", "plan_sweep", "replicate_stats", "seed_key_of",
    "summarize_groups", "sweep", "t_quantile_975",
    # specimens
    "plan_specimens", "run_specimens", "write_specimen_jobs",
    # report
    "errortime_table", "plot_errortime", "plot_sweep", "point_record", "sweep_table",
    "write_errortime", "write_sweep",
]
