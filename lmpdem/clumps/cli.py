"""``lmpdem clumps ...``: generate cuboid-cut clumps, the template families, fill a mesh.

Examples::

    lmpdem clumps generate --sieve 9.5 --count 200 --seed 1 --out lib95   # r_e: default rule
                                                                          # + lib95/gallery.png
    lmpdem clumps ellipsoids --out ell
    lmpdem clumps polygons --out poly
    lmpdem clumps fill stone.stl --ratio 0.5 --smoothness-deg 150 --out stone
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from ..checks import check_number
from ..errors import LmpdemError
from ..shape.stats import SieveStatistics, load_statistics
from .generator import CuboidCutGenerator
from .lammps_io import write_library
from .massprops import LIMESTONE_DENSITY_KG_M3
from .model import measure_pgf, measure_sar
from .templates import ellipsoid_family, fill_mesh, polygon_family

log = logging.getLogger(__name__)


def _load_stats(path: str | None) -> dict[float, SieveStatistics] | None:
    """``--stats``: the output of ``lmpdem shape analyze`` or a list of SieveStatistics rows."""
    return None if path is None else load_statistics(path)


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``clumps`` subcommand."""
    p = subparsers.add_parser("clumps", help="aggregate clumps and LAMMPS molecule templates")
    sub = p.add_subparsers(dest="clumps_cmd", required=True)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--out", required=True, help="library folder to write")
    common.add_argument("--density", type=float, default=LIMESTONE_DENSITY_KG_M3, help="kg/m^3")
    common.add_argument("--overwrite", action="store_true")
    g = sub.add_parser("generate", parents=[common], help="cuboid-cut clumps of one sieve group")
    g.add_argument("--sieve", type=float, required=True, help="lower sieve of the group, mm")
    g.add_argument("--count", type=int, default=100)
    g.add_argument("--r-e-mm", type=float, default=None,
                   help="sphere radius r_e, mm (default: mean opening of the group / 10)")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--workers", type=int, default=1,
                   help="processes to generate with (the clumps do not depend on it)")
    g.add_argument("--stats", help="statistics JSON: `lmpdem shape analyze --out` output, or a "
                                   "list of SieveStatistics dicts (default: the published fits)")
    g.add_argument("--rule", choices=["sieve", "published"], default="sieve")
    g.add_argument("--size-check", choices=["diameter", "radius", "none"], default="diameter")
    g.add_argument("--gallery", type=int, default=24, metavar="N",
                   help="draw the first N clumps (target and measured PGF/SAR) into "
                        "OUT/gallery.png (0: no gallery; 24)")
    sub.add_parser("ellipsoids", parents=[common], help="ellipsoid clumps by SAR 1.5-3.5")
    sub.add_parser("polygons", parents=[common], help="regular-polygon disk clumps by PGF 4-8")
    f = sub.add_parser("fill", parents=[common], help="pack spheres into a closed mesh (m)")
    f.add_argument("mesh", help="STL/OBJ/PLY file, metres")
    f.add_argument("--ratio", type=float, default=0.5)
    f.add_argument("--smoothness-deg", type=float, default=150.0)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run a ``clumps`` subcommand; prints a one-line summary per library."""
    try:
        meta: dict = {}
        if args.clumps_cmd == "generate":
            gen = CuboidCutGenerator(
                args.sieve, r_e_m=None if args.r_e_mm is None else args.r_e_mm * 1e-3,
                stats=_load_stats(args.stats),
                seed=args.seed, density_kg_m3=args.density, rule=args.rule,
                size_check=args.size_check,
            )
            clumps = gen.generate(args.count, workers=args.workers)
            meta = {**gen.describe(), "report": gen.report.to_dict()}
        elif args.clumps_cmd == "ellipsoids":
            clumps = ellipsoid_family(density_kg_m3=args.density)
        elif args.clumps_cmd == "polygons":
            clumps = polygon_family(density_kg_m3=args.density)
        else:
            clumps = [fill_mesh(args.mesh, ratio=args.ratio, smoothness_deg=args.smoothness_deg,
                                density_kg_m3=args.density, name=Path(args.mesh).stem)]
            meta = {"volume_match": clumps[0].drawn["volume_match"]}
        if args.clumps_cmd == "generate" and args.gallery:
            check_number("--gallery", args.gallery, lo=0, hi=200, integer=True)
        out = write_library(clumps, args.out, meta=meta, overwrite=args.overwrite)
        gallery = None
        if args.clumps_cmd == "generate" and args.gallery:
            from .gallery import GALLERY_NAME, write_gallery

            gallery = write_gallery(clumps, out / GALLERY_NAME, max_clumps=args.gallery,
                                    title=f"sieve {args.sieve:g} mm, seed {args.seed}")
    except (LmpdemError, OSError) as exc:
        print(f"lmpdem: error: {exc}", file=sys.stderr)
        return 2
    n = sum(c.n_spheres for c in clumps)
    line = f"wrote {len(clumps)} templates ({n} spheres) to {out}"
    if args.clumps_cmd == "generate":
        pgf = sum(measure_pgf(c) for c in clumps) / len(clumps)
        sar = sum(measure_sar(c) for c in clumps) / len(clumps)
        line += (f"; rejection rate {meta['report']['rejection_rate']:.1%}, measured mean "
                 f"PGF {pgf:.2f}, SAR {sar:.3f}")
        if gallery is not None:
            line += f"; gallery {gallery}"
    if args.clumps_cmd == "fill":
        line += f"; union/solid volume {meta['volume_match']:.3f}"
    print(line)
    return 0
