"""Studies over specimens: build one specimen per (setting, seed), run a test on each.

The parameter studies of the method (strength against gradation, PGF and SAR) vary what the
``specimen`` scene builds, then compress every specimen with ``uniaxial``. One call runs the
whole study locally, or writes it as batch jobs (one array task per point: build the
specimen, then write and run the test on it), and summarises the finished runs: per setting
the mean, standard deviation and 95 % confidence interval over seeds (Student t), a table, a
CSV and a plot with error bars.

Layout: ``OUT/<point>/specimen`` and ``OUT/<point>/<test>`` with ``<point>`` named like a
sweep's folders (``gradation-AC-20_seed-3``). Pure Python over :func:`lmpdem.runner.run`.

    >>> from lmpdem.study import parse_ladder
    >>> pts, seeds = plan([parse_ladder("gradation=AC-16,AC-25")], 2, prepare=False)
    >>> [p.name for p in pts][1:3]
    ['gradation-AC-16_seed-2', 'gradation-AC-25_seed-1']
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..errors import ConfigError, EngineError, InputError
from ..runfolder import COMPLETE
from .points import (
    Ladder,
    Point,
    check_keys,
    collect,
    fmt_value,
    folder_status,
    resolved_params,
    resume_interrupted,
)
from .sweep import SweepStudy, plan_sweep, summarize_groups

log = logging.getLogger(__name__)

SPECIMEN = "specimen"
TESTS = ("uniaxial",)


def plan(vary: Sequence[Ladder], seeds: int | Sequence[int],
         specimen_base: dict[str, Any] | None = None, test: str = "uniaxial",
         test_base: dict[str, Any] | None = None, *, prepare: bool = True
         ) -> tuple[list[Point], list[int]]:
    """The points (specimen parameters per setting and seed), checked before any run.

    Unknown keys, out-of-range values and a ``specimen`` key in the test's settings are
    errors here; with ``prepare`` the first seed of every setting is also built as far as the
    specimen scene's own checks go (capacity, fill size) without running LAMMPS.
    """
    from ..scenes import get_scene

    if test not in TESTS:
        raise ConfigError(f"test {test!r} is not one of: {', '.join(TESTS)}.")
    test_base = dict(test_base or {})
    if "specimen" in test_base:
        raise ConfigError("the test's `specimen` is set by the study (each point's own "
                          "specimen); remove it from the test settings.")
    sc = get_scene(test)
    check_keys(sc, test_base, "--set")
    resolved_params(sc, test_base, f"{test} settings")  # ranges of the test's settings
    points, seed_list, _ = plan_sweep(SPECIMEN, vary, seeds, specimen_base,
                                      seed_key="seed", prepare=prepare)
    return points, seed_list


def run(vary: Sequence[Ladder], seeds: int | Sequence[int] = 5,
        specimen_base: dict[str, Any] | None = None, test: str = "uniaxial",
        test_base: dict[str, Any] | None = None, *, out: str | Path, np: int = 1,
        reuse: bool = True, summarize_only: bool = False,
        progress: bool | None = None, include_unfinished: bool = False) -> SweepStudy:
    """Build, test and summarise every point; a finished folder is read back when ``reuse``,
    and a test killed part-way (interrupted, same parameters) resumes from its last restart;
    a test that did not reach its post-peak stop is left out of the statistics (and named)
    unless ``include_unfinished``.

    A point whose specimen or test fails (refused input, LAMMPS error) is recorded with its
    message and the study goes on; it is left out of the statistics, never replaced.
    """
    from .. import runner

    points, seed_list = plan(vary, seeds, specimen_base, test, test_base,
                             prepare=not summarize_only)
    out = Path(out)
    if summarize_only and not out.is_dir():
        raise InputError(f"study folder {out} does not exist; run the study (without "
                         "--summarize-only) or give the folder it was written to.")
    out.mkdir(parents=True, exist_ok=True)
    test_base = dict(test_base or {})
    for k, pt in enumerate(points, start=1):
        log.info("point %d of %d: %s", k, len(points), pt.name)
        sdir, tdir = out / pt.name / SPECIMEN, out / pt.name / test
        status = folder_status(tdir)
        if (reuse or summarize_only) and status == COMPLETE:
            collect(pt, tdir)
            continue
        if summarize_only:
            pt.status = status
            continue
        try:
            if not (reuse and folder_status(sdir) == COMPLETE):
                runner.run(SPECIMEN, pt.params, out=sdir, np=np, overwrite=True,
                           progress=progress)
            test_params = {**test_base, "specimen": str(sdir)}
            if not (reuse and resume_interrupted(tdir, test_params, np, progress)):
                runner.run(test, test_params, out=tdir, np=np, overwrite=True,
                           progress=progress)
        except (InputError, EngineError) as exc:
            pt.status, pt.error = "failed", str(exc)
            log.warning("%s failed: %s", pt.name, str(exc).splitlines()[0])
            continue
        collect(pt, tdir)
    st = SweepStudy(test, {"specimen": dict(specimen_base or {}), test: test_base},
                    list(vary), seed_list, "seed", points)
    st.groups = summarize_groups(points, [v.key for v in vary],
                                 include_unfinished=include_unfinished)
    return st


def write_jobs(vary: Sequence[Ladder], seeds: int | Sequence[int],
               specimen_base: dict[str, Any] | None, test: str,
               test_base: dict[str, Any] | None, job: Any, *, out: str | Path) -> Path:
    """Write every point's specimen folder and one batch script (a job array) into ``out``.

    Each array task runs ``lmpdem execute`` on its specimen folder, then writes the test's
    deck on that specimen (``lmpdem deck``) and runs it; summarise afterwards with
    :func:`run` ``(summarize_only=True)``. Returns the script's path.
    """
    from .. import hpc, runner

    points, _ = plan(vary, seeds, specimen_base, test, test_base)
    out = Path(out)
    dirs = [runner.write_deck(SPECIMEN, p.params, out=out / p.name / SPECIMEN,
                              overwrite=True).path for p in points]
    sets = [f"{k}={fmt_value(v)}" for k, v in (test_base or {}).items()]
    return hpc.write_job(job, dirs, out, followup=hpc.FollowUp(test, test, tuple(sets)))
