"""``lmpdem shape``: analyse aggregate photos, print the published fits.

    lmpdem shape analyze PHOTOS_DIR --pixel-size MM --out stats.json
    lmpdem shape published [--json]

The lead wires :func:`add_parser` into ``lmpdem/cli.py``; :func:`run` returns an exit code.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Any

from ..errors import LmpdemError

log = logging.getLogger(__name__)


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``shape`` subcommand (with ``analyze`` and ``published``) to ``subparsers``."""
    p = subparsers.add_parser("shape", help="aggregate shape from photos: PGF, SAR, Gauss fits")
    sub = p.add_subparsers(dest="shape_command", required=True)
    y = sub.add_parser("synth", help="write synthetic photos (polygons with known answers)")
    y.add_argument("out", help="folder to create; one subfolder per sieve")
    y.add_argument("--sieve", type=float, nargs="+", default=None,
                   help="lower sieves, mm (default: every coarse group, 4.75 to 26.5)")
    y.add_argument("--photos", type=int, default=2, help="photos per sieve")
    y.add_argument("--particles", type=int, default=16, help="particles per photo")
    y.add_argument("--pixel-size", type=float, default=0.08, metavar="MM",
                   help="mm per pixel: each sieve's particles are drawn at their size (the "
                        "middle of the group) at this scale; analyse with the same value")
    y.add_argument("--size-px", type=float, default=None,
                   help="draw every sieve's particles this size across instead, px")
    y.add_argument("--seed", type=int, default=1)
    a = sub.add_parser("analyze", help="analyse a folder of photos (one subfolder per sieve)")
    a.add_argument("photos_dir", help="folder with one subfolder per sieve group, e.g. 9.5/")
    a.add_argument("--pixel-size", type=float, metavar="MM", help="pixel size in mm per pixel")
    a.add_argument("--scale-bar-mm", type=float, metavar="MM",
                   help="length of a scale bar in every photo (used instead of --pixel-size)")
    a.add_argument("--reference-disk-mm", type=float, metavar="MM",
                   help="diameter of a round reference object (a coin) in every photo (used "
                        "instead of --pixel-size)")
    a.add_argument("--split-method", choices=("defects", "watershed"), default="defects",
                   help="touching particles: cuts between concave corners of the outline "
                        "(defects, default) or distance-transform watershed")
    a.add_argument("--neck-ratio", type=float, default=0.85,
                   help="watershed: touching particles are split where the neck is narrower "
                        "than this x the smaller one's inscribed radius (0 < r <= 1; 0.85)")
    a.add_argument("--no-split", action="store_true", help="do not split touching particles")
    a.add_argument("--thickness", metavar="CSV", help="thickness table image,particle,thickness_mm")
    a.add_argument("--side-view", metavar="DIR", help="side-view photos, same relative paths")
    a.add_argument("--sieve-map", metavar="CSV",
                   help="image,lower_mm[,upper_mm] instead of subfolders")
    a.add_argument("--out", required=True, metavar="JSON", help="per-sieve statistics (JSON)")
    a.add_argument("--particles-csv", metavar="CSV",
                   help="per-particle rows (default: OUT with .particles.csv)")
    a.add_argument("--sar-bin", type=float, default=0.25, help="SAR histogram bin width (0.25)")
    a.add_argument("--plots", metavar="DIR",
                   help="write an overlay per photo (outline, polygon, PGF) and histograms here")
    a.add_argument("--polarity", choices=("auto", "bright", "dark"), default="auto")
    a.add_argument("--min-area-px", type=int, default=200, help="smaller objects are dust")
    a.add_argument("--no-progress", action="store_true", help="no progress bar")
    q = sub.add_parser("published", help="print the built-in fits (Tables 1 and 2)")
    q.add_argument("--json", action="store_true", help="as JSON")
    p.set_defaults(func=run)
    return p


def _published(as_json: bool) -> int:
    from .stats import published_statistics

    stats = published_statistics()
    if as_json:
        print(json.dumps({f"{k:g}": v.to_dict() for k, v in stats.items()}, indent=2))
        return 0
    print("sieve mm      | what | y0      xc      w       A       R")
    for k, s in stats.items():
        for what, f in (("PGF", s.pgf), ("SAR", s.sar)):
            r = "  -   " if f.R is None else f"{f.R:.3f}"
            print(f"{k:5g}-{s.upper_mm:<6g} | {what}  | {f.y0:<7.3f} {f.xc:<7.3f} {f.w:<7.3f} "
                  f"{f.A:<7.3f} {r}")
    print("source:", stats[4.75].source)
    return 0


def _analyze(args: argparse.Namespace) -> int:
    from .batch import AnalysisParams, analyze_batch
    from .segment import SegmentParams
    from .split import SplitParams

    params = AnalysisParams(
        pixel_size_mm=args.pixel_size, scale_bar_mm=args.scale_bar_mm,
        reference_disk_mm=args.reference_disk_mm,
        segment=SegmentParams(polarity=args.polarity, min_area_px=args.min_area_px,
                              split=SplitParams(enabled=not args.no_split,
                                                method=args.split_method,
                                                neck_ratio=args.neck_ratio).validate()),
    )
    res = analyze_batch(
        args.photos_dir, args.out, params, particles_csv=args.particles_csv,
        sieve_map=args.sieve_map, thickness_csv=args.thickness, side_view_dir=args.side_view,
        sar_bin_width=args.sar_bin, plots_dir=args.plots,
        progress=False if args.no_progress else None,
    )
    n_split = sum(r.split for r in res.rows)
    print(f"{len(res.rows)} particles ({n_split} split off touching ones) from "
          f"{res.n_images - len(res.errors)} of {res.n_images} "
          f"photos -> {res.out_json}, {res.particles_csv}")
    for key, s in res.stats.items():
        f = s["pgf"]["fit"]
        g = s["sar"]["fit"]
        pf = f"PGF xc={f['xc']:.3f} w={f['w']:.3f}" if f else "PGF: no fit"
        sf = f"SAR xc={g['xc']:.3f} w={g['w']:.3f}" if g else "SAR: no fit"
        print(f"  sieve {key} mm: n={s['n_particles']}  {pf}  {sf}"
              + (f"  ({len(s['warnings'])} warning(s), logged above)" if s["warnings"] else ""))
    if res.errors:  # each one was logged (stderr) as it happened
        print(f"  {len(res.errors)} photo(s) skipped; their reasons are in {res.out_json}")
    return 0 if not res.errors else 3


def _synth(args: argparse.Namespace) -> int:
    """Synthetic photos of convex polygons (known answers) in OUT/<sieve>/, their edge counts
    drawn from the sieve's published PGF fit, and a thickness table OUT/thickness.csv (each
    particle's thickness from a SAR drawn from its published SAR fit), so `shape analyze`
    gives PGF and SAR statistics for every sieve that a specimen can be built from."""
    import csv
    import io

    import cv2
    import numpy as np

    from ..checks import check_number
    from ..errors import InputError
    from ..runfolder import write_atomic
    from .gauss import sample_pgf, sample_sar
    from .segment import segment
    from .stats import published_statistics
    from .synth import grid_photo

    out = Path(args.out)
    if out.exists() and any(out.iterdir()):
        raise InputError(f"{out} is not empty; choose a new folder for the synthetic photos.")
    published = published_statistics()
    sieves = args.sieve or sorted(published)
    unknown = [s for s in sieves if s not in published]
    if unknown:
        raise InputError(f"--sieve {', '.join(f'{s:g}' for s in unknown)} is not a coarse sieve "
                         f"group; allowed: {', '.join(f'{s:g}' for s in sorted(published))}.")
    px_mm = check_number("pixel_size", args.pixel_size, lo=0.0, lo_open=True, hi=10.0)
    rng = np.random.default_rng(int(check_number("seed", args.seed, lo=0, integer=True)))
    n = int(check_number("particles", args.particles, lo=1, hi=400, integer=True))
    photos = int(check_number("photos", args.photos, lo=1, hi=100, integer=True))
    rows = []
    for sieve in sieves:
        st = published[sieve]
        size_px = args.size_px or 0.5 * (st.lower_mm + st.upper_mm) / px_mm
        check_number("particle size", size_px, lo=40.0, hi=2000.0, unit="px")
        folder = out / f"{sieve:g}"
        folder.mkdir(parents=True, exist_ok=True)
        for i in range(photos):
            pgf = sample_pgf(st.pgf, n, rng)  # edge counts as the method measured them
            img, truth = grid_photo(n, rng, size_px=float(size_px), edge_counts=pgf)
            name = f"{sieve:g}/photo{i + 1}.png"
            cv2.imwrite(str(out / name), img)
            sar = sample_sar(st.sar, len(truth), rng)
            centres = np.array([t.centre_px for t in truth])
            for blob in segment(img).particles:  # numbered as `shape analyze` numbers them
                k = int(np.argmin(np.hypot(*(centres - np.array(blob.centroid_px)).T)))
                rows.append((name, blob.id, truth[k].feret_max_px * px_mm / sar[k]))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["image", "particle", "thickness_mm"])
    w.writerows((im, pid, f"{th:.4f}") for im, pid, th in rows)
    write_atomic(out / "thickness.csv", buf.getvalue())
    print(f"wrote {photos} photo(s) of {n} particles for sieve(s) "
          f"{', '.join(f'{x:g}' for x in sieves)} mm into {out}, and {out / 'thickness.csv'}\n"
          f"analyse them with: lmpdem shape analyze {out} --pixel-size {px_mm:g} "
          f"--thickness {out / 'thickness.csv'} --out STATS.json")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run ``lmpdem shape ...``; 0 ok, 2 bad input, 3 some photos skipped."""
    try:
        if args.shape_command == "published":
            return _published(args.json)
        if args.shape_command == "synth":
            return _synth(args)
        return _analyze(args)
    except LmpdemError as exc:
        print(f"lmpdem: error: {exc}", file=sys.stderr)
        return 2
