"""``lmpdem``: the command line. Every subcommand maps onto one API call.

Errors that lmpdem raises on purpose print one message (no traceback) and exit with code 2.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import tomllib
from pathlib import Path
from typing import Any

from . import __version__
from .errors import ConfigError, LmpdemError
from .scenes import SCENES, get_scene

log = logging.getLogger("lmpdem")


def _scene_list() -> str:
    return "\n".join(f"  {name:<16} {cls.summary}" for name, cls in sorted(SCENES.items()))


def _overrides(pairs: list[str]) -> dict[str, Any]:
    """``--set key=value`` pairs; values are read as TOML values (numbers, strings, booleans)."""
    out: dict[str, Any] = {}
    for pair in pairs:
        if "=" not in pair:
            raise ConfigError(f"--set {pair!r} is not of the form key=value.")
        key, raw = pair.split("=", 1)
        try:
            out[key.strip()] = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            out[key.strip()] = raw
    return out


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="lmpdem",
        description="Virtual asphalt-mixture specimens and laboratory tests on LAMMPS.",
        epilog="scenes:\n" + _scene_list() + "\n\n`lmpdem params SCENE` lists a scene's "
               "parameters with units, defaults and ranges.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--version", action="version", version=f"lmpdem {__version__}")
    ap.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")

    def scene_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("scene", metavar="SCENE", help="one of: " + ", ".join(sorted(SCENES)))
        p.add_argument("--out", required=True, help="run folder to create")
        p.add_argument("--config", help="TOML file of parameters (see `lmpdem params SCENE`)")
        p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help="override one parameter (repeatable), e.g. --set n_spheres=500")
        p.add_argument("--overwrite", action="store_true", help="replace an existing run folder")

    p_run = sub.add_parser("run", help="write a scene's deck and run it",
                           description="Write SCENE's deck into --out and run it with LAMMPS.")
    scene_args(p_run)
    p_run.add_argument("--np", type=int, default=1, help="MPI ranks (>1 uses mpiexec)")
    p_run.add_argument("--mode", choices=("inprocess", "lmp", "mpiexec"),
                       help="how LAMMPS runs (default: inprocess for 1 rank, mpiexec above)")
    p_run.add_argument("--resume", action="store_true",
                       help="pick up the killed or interrupted run in --out from its last "
                            "restart file (the scene's restart_every must have been set)")
    p_deck = sub.add_parser("deck", help="write a scene's deck and files without running",
                            description="Write SCENE's deck into --out; run it later with "
                                        "`cd OUT && lmp -in in.lmp`.")
    scene_args(p_deck)
    p_par = sub.add_parser("params", help="list a scene's parameters (or write a TOML config)")
    p_par.add_argument("scene", metavar="SCENE")
    p_par.add_argument("--toml", action="store_true",
                       help="print a TOML config with every parameter documented")
    sub.add_parser("scenes", help="list the scenes")
    p_ana = sub.add_parser("analyze", help="finish a folder whose deck ran under plain lmp",
                           description="After `lmpdem deck` and `cd OUT && lmp -in in.lmp`: read "
                                       "the log, run the scene's later stages and analysis, and "
                                       "mark the folder complete.")
    p_ana.add_argument("run_dir")
    p_show = sub.add_parser("show", help="print the result of a run folder")
    p_show.add_argument("run_dir")
    p_exe = sub.add_parser("execute",
                           help="run a folder written by `deck` or `submit` (batch jobs)",
                           description="Run the deck of an existing run folder and analyse it.")
    p_exe.add_argument("run_dir")
    p_exe.add_argument("--np", type=int, default=1, help="MPI ranks")
    p_exe.add_argument("--launcher", choices=("mpiexec", "srun"),
                       help="MPI launcher (default: in-process for 1 rank, mpiexec above)")
    p_exe.add_argument("--resume", action="store_true",
                       help="a folder that already ran (killed, interrupted, requeued) is resumed "
                            "from its last restart; a complete one is left as it is")
    p_sub = sub.add_parser(
        "submit", help="write run folder(s) and a SLURM/PBS batch script, and submit it",
        description="Write SCENE's run folder (or one per --sweep value, as a job array) and a "
                    "batch script; submit it with sbatch/qsub when present, else print the "
                    "command to run.")
    scene_args(p_sub)
    p_sub.add_argument("--sweep", metavar="KEY=V1,V2,...",
                       help="one run folder per value under --out, submitted as a job array")
    p_sub.add_argument("--job", metavar="FILE.toml",
                       help="job settings: a TOML file with the keys scheduler, nodes, ntasks, "
                            "walltime, partition, account, modules (a list: the repeatable "
                            "--module), launcher; flags given here override it")
    p_sub.add_argument("--scheduler", choices=("slurm", "pbs"))
    p_sub.add_argument("--nodes", type=int)
    p_sub.add_argument("--ntasks", type=int, help="MPI ranks")
    p_sub.add_argument("--walltime", help="HH:MM:SS")
    p_sub.add_argument("--partition")
    p_sub.add_argument("--account")
    p_sub.add_argument("--module", action="append", dest="modules",
                       help="module to load (repeatable)")
    p_sub.add_argument("--launcher", choices=("auto", "srun", "mpiexec"))
    p_sub.add_argument("--dry-run", action="store_true", help="write everything, submit nothing")
    from .calibrate import cli as calibrate_cli
    from .clumps import cli as clumps_cli
    from .shape import cli as shape_cli
    from .study import cli as study_cli

    shape_cli.add_parser(sub)
    clumps_cli.add_parser(sub)
    study_cli.add_parser(sub)
    calibrate_cli.add_parser(sub)
    p_rep = sub.add_parser("report", help="a table of results over run folders (CSV or text)")
    p_rep.add_argument("paths", nargs="+", help="run folders or folders of run folders")
    p_rep.add_argument("--keys", help="result keys, comma-separated (default: every number)")
    p_rep.add_argument("--csv", metavar="FILE", help="write the table as CSV")
    p_stat = sub.add_parser("status",
                            help="status of run folders (or of the folders below a folder)")
    p_stat.add_argument("paths", nargs="+")
    p_demo = sub.add_parser("demo", help="the whole pipeline on built-in data (`make demo`): "
                            "statistics, specimen, uniaxial test, error against run time")
    p_demo.add_argument("--out", default="runs/demo", help="demo folder (replaced each time)")
    p_demo.add_argument("--size", choices=("small", "full"), default="small",
                        help="small: AC-16 50 mm (minutes); "
                             "full: the method's AC-20 100 mm (hours)")
    p_demo.add_argument("--stats", metavar="JSON",
                        help="shape statistics from `lmpdem shape analyze` (default: published)")
    p_demo.add_argument("--np", type=int, default=1, help="MPI ranks per run")
    p_plug = sub.add_parser("plugin", help="build or locate lmpdem's plugin",
                            description="lmpdem's plugin (Burger's bond and contact, compute "
                                        "wall/radial) is built on first use into a user cache "
                                        "folder; `lmpdem plugin build` does it ahead (e.g. on a "
                                        "cluster's login node).")
    p_plug.add_argument("action", choices=("build", "path"))
    p_plug.add_argument("--force", action="store_true", help="rebuild even if up to date")
    return ap


def _dispatch(args: argparse.Namespace) -> int:
    from . import engine, runner

    if args.command in ("shape", "clumps", "study", "calibrate"):
        from .calibrate import cli as calibrate_cli
        from .clumps import cli as clumps_cli
        from .shape import cli as shape_cli
        from .study import cli as study_cli

        tool = {"shape": shape_cli, "clumps": clumps_cli, "study": study_cli,
                "calibrate": calibrate_cli}[args.command]
        return tool.run(args)
    if args.command == "demo":
        from .demo import run_demo, summary_text

        print(summary_text(run_demo(args.out, size=args.size, stats=args.stats, np=args.np)))
        return 0
    if args.command == "scenes":
        print(_scene_list())
        return 0
    if args.command == "plugin":
        from . import plugin

        print(plugin.build(force=args.force) if args.action == "build" else plugin.plugin_path())
        return 0
    if args.command == "params":
        sc = get_scene(args.scene)
        if args.toml:
            from .params import toml_template

            print(toml_template(sc.Params, f"lmpdem {sc.name}: {sc.summary}"))
        else:
            print(f"{sc.name}: {sc.summary}\n{sc.Params.describe()}")
        return 0
    if args.command == "show":
        res = runner.Result.load(args.run_dir)
        print(json.dumps(res.values, indent=2, sort_keys=True))
        return 0
    if args.command == "analyze":
        res = runner.finish(args.run_dir)
        print(f"{res.run_dir}: complete; result in {res.run_dir / 'result.json'}")
        return 0
    if args.command == "execute":
        launcher = (None if args.launcher is None
                    else engine.launcher_command(args.launcher, args.np))
        res = runner.execute(args.run_dir, np=args.np, launcher=launcher, resume_ok=args.resume)
        print(summary(res))
        return 0
    if args.command == "report":
        print(report(args.paths, args.keys.split(",") if args.keys else None, args.csv))
        return 0
    if args.command == "status":
        for line in status_lines(args.paths):
            print(line)
        return 0
    overrides = _overrides(args.set)
    if args.command == "submit":
        return _submit(args, overrides)
    if args.command == "deck":
        rf = runner.write_deck(args.scene, overrides, out=args.out, config=args.config,
                               overwrite=args.overwrite, command=sys.argv)
        print(f"deck written: {rf.path / 'in.lmp'}  (run: cd {rf.path} && lmp -in in.lmp)")
        return 0
    if args.command == "run" and args.resume:
        res = runner.resume(args.out, np=args.np, mode=args.mode)
        print(summary(res))
        return 0
    if args.command == "run":
        res = runner.run(args.scene, overrides, out=args.out, config=args.config, np=args.np,
                         mode=args.mode, overwrite=args.overwrite, command=sys.argv)
        print(summary(res))
        return 0
    raise AssertionError(args.command)


def _submit(args: argparse.Namespace, overrides: dict[str, Any]) -> int:
    from . import hpc, runner
    from .params import load_toml

    job: dict[str, Any] = load_toml(args.job) if args.job else {}
    for key in ("scheduler", "nodes", "ntasks", "walltime", "partition", "account", "launcher"):
        if getattr(args, key) is not None:
            job[key] = getattr(args, key)
    if args.modules:
        job["modules"] = args.modules
    spec = hpc.JobSpec.from_mapping(job, source=args.job)
    out = Path(args.out)
    if args.sweep:
        key, values = _sweep(args.sweep)
        folders = []
        for v in values:
            rf = runner.write_deck(args.scene, {**overrides, key: v}, out=out / f"{key}-{v}",
                                   config=args.config, overwrite=args.overwrite, command=sys.argv)
            folders.append(rf.path)
    else:
        folders = [runner.write_deck(args.scene, overrides, out=out, config=args.config,
                                     overwrite=args.overwrite, command=sys.argv).path]
    script = hpc.write_job(spec, folders, out)
    if args.dry_run:
        print(f"batch script written: {script}\n"
              f"submit it with: {hpc.SUBMIT_COMMAND[spec.scheduler]} {script}")
        return 0
    sub = hpc.submit(script, spec.scheduler)
    if sub.job_id is None:
        print(f"{sub.command[0]} is not available here; batch script written: {script}\n"
              f"submit it on the cluster with: {' '.join(sub.command)}")
    else:
        print(f"submitted job {sub.job_id}: {script} ({len(folders)} run folder(s))")
    return 0


def _sweep(text: str) -> tuple[str, list[Any]]:
    if "=" not in text:
        raise ConfigError(f"--sweep {text!r} is not of the form KEY=V1,V2,...")
    key, raw = text.split("=", 1)
    values = [_overrides([f"v={v}"])["v"] for v in raw.split(",") if v.strip()]
    if not values:
        raise ConfigError(f"--sweep {text!r} lists no values.")
    return key.strip(), values


def summary(res: Any, limit: int = 14) -> str:
    """A few lines for a person: the folder, the scene's scalar results (numbers to 4 figures),
    any warning, and where the whole result is; `lmpdem show DIR` prints all of it as JSON."""
    lines = [f"{res.scene} complete: {res.run_dir}"]
    scalars = [(k, v) for k, v in res.values.items()
               if isinstance(v, (int, float, bool, str)) and k not in ("warning", "measurement")
               and not (isinstance(v, str) and len(v) > 60)]
    for k, v in scalars[:limit]:
        shown = f"{v:.4g}" if isinstance(v, float) else str(v)
        lines.append(f"  {k:<28} {shown}")
    if len(scalars) > limit:
        lines.append(f"  ... {len(scalars) - limit} more")
    if "warning" in res.values:
        lines.append(f"  warning: {res.values['warning']}")
    lines.append(f"full result: {res.run_dir / 'result.json'} (or `lmpdem show {res.run_dir}`)")
    return "\n".join(lines)


def _folders(paths: list[str]) -> list[Path]:
    from .runfolder import MANIFEST

    folders: list[Path] = []
    for p in map(Path, paths):
        if (p / MANIFEST).is_file():
            folders.append(p)
        elif p.is_dir():  # any depth: a study's point folders hold a specimen and a test each
            folders.extend(sorted(q.parent for q in p.rglob(MANIFEST)))
        else:
            raise ConfigError(f"{p} is neither a run folder nor a folder of run folders.")
    return folders


def report(paths: list[str], keys: list[str] | None, csv_path: str | None) -> str:
    """Results of the complete runs among ``paths`` as a table per scene (parameters that
    differ, then the chosen result keys; a test that did not reach its stopping criterion is
    marked); incomplete runs are listed with their status. ``csv_path`` takes one scene's
    table (the first, or the only one)."""
    from .runfolder import RunFolder

    by_scene: dict[str, list[tuple[Path, dict[str, Any], dict[str, Any]]]] = {}
    skipped = []
    for f in _folders(paths):
        rf = RunFolder.open(f)
        if rf.manifest.get("status") != "complete":
            skipped.append(f"{f}: {rf.live_status()}")
            continue
        by_scene.setdefault(str(rf.manifest.get("scene")), []).append(
            (f, rf.manifest.get("parameters", {}), rf.result()["values"]))
    if not by_scene:
        return "no complete runs" + ("".join(f"\n  {s}" for s in skipped))
    if keys is not None and all(all(k not in r[2] for r in rows for k in keys)
                                for rows in by_scene.values()):
        have = sorted({k for rows in by_scene.values() for r in rows for k in r[2]})
        raise ConfigError(f"result key(s) {', '.join(keys)} are in none of the runs; they have: "
                          f"{', '.join(have)}.")
    parts = []
    for n, (scene, rows) in enumerate(sorted(by_scene.items(), key=lambda kv: -len(kv[1]))):
        table = _scene_table(rows, keys, csv_path if n == 0 else None)
        parts.append((f"{scene} ({len(rows)} runs)\n" if len(by_scene) > 1 else "") + table)
    return "\n\n".join(parts) + "".join(f"\nnot complete: {s}" for s in skipped)


def _scene_table(rows: list[tuple[Path, dict[str, Any], dict[str, Any]]],
                 keys: list[str] | None, csv_path: str | None) -> str:
    from .runfolder import write_atomic

    varying = sorted(k for k in rows[0][1] if len({json.dumps(r[1].get(k)) for r in rows}) > 1)
    if keys is None:
        keys = [k for k, v in rows[0][2].items() if isinstance(v, (int, float))
                and not isinstance(v, bool)]
    keys = [k for k in keys if any(k in r[2] for r in rows)]
    flagged = any("post_peak_reached" in r[2] for r in rows)
    header = ["run", *varying, *keys, *(["stopped"] if flagged else [])]
    table = [[str(f), *(str(p.get(k)) for k in varying),
              *(f"{v[k]:.6g}" if isinstance(v.get(k), float) else str(v.get(k, "")) for k in keys),
              *([("post-peak" if v.get("post_peak_reached") else "NOT at post-peak (cap)")]
                if flagged else [])]
             for f, p, v in rows]
    if csv_path:
        write_atomic(csv_path, "\n".join(",".join(r) for r in [header, *table]) + "\n")
    widths = [max(len(r[i]) for r in [header, *table]) for i in range(len(header))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True))
                     for r in [header, *table])


def status_lines(paths: list[str]) -> list[str]:
    """One line per run folder: path, scene, status, start and end."""
    from .runfolder import RunFolder

    folders = _folders(paths)
    rows = []
    for f in folders:
        rf = RunFolder.open(f)
        m = rf.manifest
        status = rf.live_status()
        note = ""
        if status != m.get("status"):
            note = f"  (process gone{_last_step_note(rf)}; `lmpdem run ... --out {f} --resume`)"
        rows.append(f"{str(f):<40} {m.get('scene', '?'):<12} {status:<11} "
                    f"{m.get('created', '')}  {m.get('ended', '')}{note}")
    return rows or ["no run folders found"]


def _last_step_note(rf: Any) -> str:
    """``, last step N`` from the newest log of a run, or nothing."""
    from .logparse import parse_log
    from .runner import segment_files

    path = rf.path / segment_files(len(rf.manifest.get("resumed", [])))[1]
    try:
        thermo = parse_log(path).thermo if path.exists() else []
    except Exception:  # noqa: BLE001 - a log cut by a kill may end mid-line
        return ""
    if thermo and len(thermo[-1].get("Step", [])):
        return f", last step {int(thermo[-1]['Step'][-1])}"
    return ""


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="lmpdem: %(levelname)s: %(message)s", stream=sys.stderr)
    if args.command is None:
        ap.print_help()
        return 2
    try:
        return _dispatch(args)
    except LmpdemError as exc:
        print(f"lmpdem: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("lmpdem: interrupted; the run folder is marked interrupted.", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
