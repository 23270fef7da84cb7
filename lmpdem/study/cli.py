"""``lmpdem study``: error against run time, and parameter sweeps with replicate seeds.

    lmpdem study errortime SCENE --ladder KEY=V1,V2,... [--ladder ...] [--set KEY=V ...]
                           --out DIR [--reference KEY=V] [--tolerance 0.05] [--noise-runs 2]
    lmpdem study sweep SCENE --vary KEY=V1,V2 [--vary ...] --seeds N [--set ...] --out DIR

Every point is a run folder under DIR (``lmpdem status DIR``); the summary goes to
``DIR/errortime.{json,csv,png}`` or ``DIR/sweep.{json,csv,png}``. ``--write-only`` writes the
folders without running them (run them as a job array, e.g. ``lmpdem execute`` per folder),
``--summarize-only`` reads finished folders back.

``lmpdem/cli.py`` adds :func:`add_parser` to its commands; :func:`run` returns an exit code.
"""

from __future__ import annotations

import argparse
import logging
from typing import Any

from ..errors import InputError

log = logging.getLogger(__name__)


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", metavar="SCENE", help="scene to study, e.g. uniaxial")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="base value of a parameter (repeatable)")
    p.add_argument("--out", required=True, metavar="DIR", help="study folder (one run folder "
                   "per point inside)")
    p.add_argument("--np", type=int, default=1, help="MPI ranks per run (default 1)")
    p.add_argument("--no-reuse", action="store_true", help="rerun points whose folder is "
                   "already complete")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--write-only", action="store_true", help="write the run folders, run nothing")
    g.add_argument("--summarize-only", action="store_true", help="only read finished folders")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--include-unfinished", action="store_true",
                   help="count in the statistics the tests that ended at their strain cap "
                        "before the post-peak drop (left out and named by default)")


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``study`` subcommand (``errortime``, ``sweep``) to ``subparsers``."""
    p = subparsers.add_parser("study", help="error against run time; parameter sweeps with seeds")
    sub = p.add_subparsers(dest="study_command", required=True)
    e = sub.add_parser("errortime", help="run a test at a ladder of settings; deviation from "
                       "the most expensive one against run time; recommended setting")
    _common(e)
    e.add_argument("--ladder", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="a setting and its values (repeatable), e.g. rate_speedup=300,1000,3000")
    e.add_argument("--reference", action="append", default=[], metavar="KEY=V",
                   help="reference point of a ladder (default: its most expensive point)")
    e.add_argument("--tolerance", type=float, default=0.05,
                   help="largest accepted relative deviation (default 0.05 = 5 %%)")
    e.add_argument("--metric", action="append", default=[], help="result key(s) to compare "
                   "(default: peak_stress_Pa for uniaxial, porosity for packing)")
    e.add_argument("--no-verify", action="store_true", help="do not run the combined "
                   "recommended setting")
    e.add_argument("--noise-runs", type=int, default=2, metavar="N",
                   help="extra runs of each ladder's reference with timestep_factor x "
                   "(1 + k 1e-5), k = +1, -1, +2, ...: their largest deviation is the noise "
                   "floor; a point within it is indistinguishable from the reference "
                   "(default 2; 0: none)")
    s = sub.add_parser("sweep", help="parameter study with replicate seeds (mean, std, 95 %% CI)")
    _common(s)
    s.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="a parameter and its values (repeatable: all combinations)")
    s.add_argument("--seeds", type=int, default=5, help="replicate seeds 1..N (default 5)")
    s.add_argument("--seed-key", help="seed parameter (default: seed or specimen_seed)")
    s.add_argument("--metric", action="append", default=[], help="result key(s) to tabulate")
    c = sub.add_parser("specimens", help="build a specimen per setting and seed, test each "
                       "(strength against gradation, PGF, SAR); mean, std, 95 %% CI")
    c.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="a specimen parameter and its values, e.g. gradation=AC-16,AC-20,AC-25 "
                   "or pgf_xc=5,7 (repeatable: all combinations)")
    c.add_argument("--seeds", type=int, default=5, help="replicate specimen seeds 1..N (default 5)")
    c.add_argument("--set-specimen", action="append", default=[], metavar="KEY=VALUE",
                   help="a specimen parameter for every point (repeatable)")
    c.add_argument("--test", default="uniaxial", choices=("uniaxial",),
                   help="test on each specimen")
    c.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a test parameter for every point, e.g. rate_speedup=3000 (repeatable)")
    c.add_argument("--out", required=True, metavar="DIR", help="study folder")
    c.add_argument("--np", type=int, default=1, help="MPI ranks per run (default 1)")
    c.add_argument("--no-reuse", action="store_true", help="rebuild and retest finished points")
    g = c.add_mutually_exclusive_group()
    g.add_argument("--write-only", action="store_true", help="write the specimen folders and a "
                   "batch job array (see --job), run nothing")
    g.add_argument("--summarize-only", action="store_true", help="only read finished folders")
    c.add_argument("--job", metavar="TOML", help="batch job settings for --write-only "
                   "(scheduler, ntasks, walltime, ...; see `lmpdem submit --help`)")
    c.add_argument("--metric", action="append", default=[], help="result key(s) to tabulate")
    c.add_argument("--include-unfinished", action="store_true",
                   help="count in the statistics the tests that ended at their strain cap "
                        "before the post-peak drop (left out and named by default)")
    c.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)
    return p


def _specimens(args: argparse.Namespace) -> int:
    from .. import hpc, study
    from ..params import load_toml

    vary = [study.parse_ladder(t, "--vary", min_values=1) for t in args.vary]
    spec_base = study.parse_overrides(args.set_specimen, "--set-specimen")
    test_base = study.parse_overrides(args.set)
    if args.write_only:
        spec = hpc.JobSpec.from_mapping(load_toml(args.job) if args.job else {},
                                        source=args.job)
        script = study.write_specimen_jobs(vary, args.seeds, spec_base, args.test, test_base,
                                           spec, out=args.out)
        print(f"specimen folders and batch script written: {script}\nsubmit it with: "
              f"{hpc.SUBMIT_COMMAND[spec.scheduler]} {script}; then summarise with "
              f"`lmpdem study specimens ... --summarize-only`")
        return 0
    st = study.run_specimens(vary, args.seeds, spec_base, args.test, test_base, out=args.out,
                             np=args.np, reuse=not args.no_reuse,
                             summarize_only=args.summarize_only,
                             progress=False if args.no_progress else None,
                             include_unfinished=args.include_unfinished)
    _refuse_empty_summary(args, st.points)
    mets = args.metric or ["peak_stress_Pa", "strain_at_peak", "initial_modulus_Pa"]
    paths = study.write_sweep(st, args.out, metrics=mets)
    print(study.sweep_table(st, mets))
    failed = [f"{p.name}: {p.status} {p.error.splitlines()[0] if p.error else ''}"
              for p in st.points if p.status != "complete"]
    for f in failed:
        print("not complete: " + f)
    print("summary: " + ", ".join(str(p) for p in paths.values()))
    return 0


def _refuse_empty_summary(args: argparse.Namespace, points: list) -> None:
    """``--summarize-only`` over a study with no complete run has nothing to summarise."""
    if args.summarize_only and not any(p.status == "complete" for p in points):
        raise InputError(f"--summarize-only: no run below {args.out} is complete yet "
                         f"({len(points)} points); run the study (or its batch jobs) first.")


def run(args: argparse.Namespace) -> int:
    """Run the parsed ``study`` command; prints the table and where the summary went."""
    from .. import study

    if isinstance(args.np, int) and args.np < 1:
        raise InputError(f"--np = {args.np} MPI ranks is outside the allowed range [1, cores]; "
                         "give 1 or more.")
    if args.study_command == "specimens":
        return _specimens(args)
    base = study.parse_overrides(args.set)
    progress = False if args.no_progress else None
    common = dict(out=args.out, np=args.np, reuse=not args.no_reuse, write_only=args.write_only,
                  summarize_only=args.summarize_only, progress=progress)
    if args.study_command == "errortime":
        ladders = [study.parse_ladder(t) for t in args.ladder]
        st = study.errortime(args.scene, ladders, base,
                             reference=study.parse_overrides(args.reference, "--reference"),
                             tolerance=args.tolerance, metrics=args.metric or None,
                             verify=not args.no_verify, noise_runs=args.noise_runs, **common)
        if args.write_only:
            n_noise = sum(len(nf.runs) for nf in {id(nf): nf for nf in st.noise.values()}.values())
            print(f"{len(st.points) + n_noise} run folders written under {args.out}; run them, "
                  f"then `lmpdem study errortime ... --summarize-only`")
            for n in st.notes:
                print(f"note: {n}")
            return 0
        _refuse_empty_summary(args, st.points)
        paths = study.write_errortime(st, args.out)
        print(study.errortime_table(st))
    else:
        vary = [study.parse_ladder(t, "--vary", min_values=1) for t in args.vary]
        st2 = study.sweep(args.scene, vary, args.seeds, base, seed_key=args.seed_key,
                          include_unfinished=args.include_unfinished, **common)
        if args.write_only:
            print(f"{len(st2.points)} run folders written under {args.out}; run them, then "
                  f"`lmpdem study sweep ... --summarize-only`")
            return 0
        _refuse_empty_summary(args, st2.points)
        paths = study.write_sweep(st2, args.out, metrics=args.metric or None)
        print(study.sweep_table(st2, args.metric or None))
    print("summary: " + ", ".join(str(p) for p in paths.values()))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry (``python -m lmpdem.study.cli ...``) of the ``lmpdem study`` commands."""
    import sys

    from ..errors import LmpdemError

    ap = argparse.ArgumentParser(prog="lmpdem")
    sub = ap.add_subparsers(dest="command", required=True)
    add_parser(sub)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="lmpdem: %(levelname)s: %(message)s",
                        stream=sys.stderr)
    try:
        return int(args.func(args))
    except LmpdemError as exc:
        print(f"lmpdem: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
