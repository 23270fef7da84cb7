"""``lmpdem``: the command line. Every subcommand maps onto one API call.

Errors that lmpdem raises on purpose print one message (no traceback) and exit with code 2.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import tomllib
from typing import Any

from . import __version__
from .errors import ConfigError, LmpdemError
from .scenes import SCENES, get_scene

log = logging.getLogger("lmpdem")


def _scene_list() -> str:
    return "\n".join(f"  {name:<10} {cls.summary}" for name, cls in sorted(SCENES.items()))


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
    p_deck = sub.add_parser("deck", help="write a scene's deck and files without running",
                            description="Write SCENE's deck into --out; run it later with "
                                        "`cd OUT && lmp -in in.lmp`.")
    scene_args(p_deck)
    p_par = sub.add_parser("params", help="list a scene's parameters")
    p_par.add_argument("scene", metavar="SCENE")
    sub.add_parser("scenes", help="list the scenes")
    p_show = sub.add_parser("show", help="print the result of a run folder")
    p_show.add_argument("run_dir")
    return ap


def _dispatch(args: argparse.Namespace) -> int:
    from . import runner

    if args.command == "scenes":
        print(_scene_list())
        return 0
    if args.command == "params":
        sc = get_scene(args.scene)
        print(f"{sc.name}: {sc.summary}\n{sc.Params.describe()}")
        return 0
    if args.command == "show":
        res = runner.Result.load(args.run_dir)
        print(json.dumps(res.values, indent=2, sort_keys=True))
        return 0
    overrides = _overrides(args.set)
    if args.command == "deck":
        rf = runner.write_deck(args.scene, overrides, out=args.out, config=args.config,
                               overwrite=args.overwrite, command=sys.argv)
        print(f"deck written: {rf.path / 'in.lmp'}  (run: cd {rf.path} && lmp -in in.lmp)")
        return 0
    if args.command == "run":
        res = runner.run(args.scene, overrides, out=args.out, config=args.config, np=args.np,
                         mode=args.mode, overwrite=args.overwrite, command=sys.argv)
        print(json.dumps({"run_dir": str(res.run_dir), **res.values}, indent=2, sort_keys=True))
        return 0
    raise AssertionError(args.command)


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
