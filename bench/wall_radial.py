"""The triaxial deck's side-wall force: compute wall/radial (lmpdem's plugin) against the atom-style
variable it replaced, run side by side on the same deck.

The variable formulation summed ``-(f_side[2]*x+f_side[3]*y)/r`` over a dynamic group of the
spheres within 1.05 largest sphere radii of the wall (a per-atom variable is evaluated by walking
its expression tree for every atom, each step); the compute does the same sum in one loop over
the fix's per-atom forces. Both decks are the scene's own deck (``lmpdem deck triaxial``), one
of them edited back to the variable; they run at the same time (one core each), so the ratio of
their loop times is compared under the same load. The final dumps must be byte-identical (the
same sum in the same order). Writes ``bench/wall_radial.json``.

    python bench/wall_radial.py [--set KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import re
import shutil
import sys
import tempfile
import threading
from pathlib import Path

from common import write_record

from lmpdem import runner
from lmpdem.engine import run_deck

#: a small graded ellipsoid specimen (AC-16, SAR 2.5, 60 x 120 mm: some 1,300 spheres)
DEFAULT = {"particle": "ellipsoid", "sar": 2.5, "gradation": "AC-16",
           "cylinder_diameter_m": 0.06, "height_m": 0.12, "initial_solid_fraction": 0.15,
           "wall_margin": 0.5}
COMPUTE = "compute         f_side all wall/radial side 0.0 0.0\n"


def largest_radius(folder: Path) -> float:
    """The largest sphere radius over the deck's molecule files (their Diameters sections)."""
    d = 0.0
    for mol in folder.glob("*.mol"):
        text = mol.read_text().split("Diameters", 1)[1]
        for line in text.strip().splitlines():
            parts = line.split()
            if len(parts) != 2:
                break
            d = max(d, float(parts[1]))
    if d <= 0.0:
        raise SystemExit(f"no sphere diameters in the molecule files of {folder}")
    return d / 2


def variable_deck(deck: str, band_m: float) -> str:
    """The deck with its compute wall/radial replaced by the earlier variable formulation."""
    if deck.count(COMPUTE) != 1:
        raise SystemExit("the triaxial deck has no single `compute f_side ... wall/radial` line; "
                         "this benchmark follows templates/triaxial.lmp.j2")
    box = re.search(r"region\s+side cylinder z 0\.0 0\.0 v_radius (\S+) (\S+) side in", deck)
    if box is None:
        raise SystemExit("the triaxial deck's side region is not `cylinder z 0.0 0.0 v_radius`")
    lo, hi = box.groups()
    old = (f"variable        r_near equal v_radius-{band_m!r}\n"
           f"region          near_side cylinder z 0.0 0.0 v_r_near {lo} {hi} side out units box\n"
           "group           near_side dynamic all region near_side every 1\n"
           "variable        f_out atom -(f_side[2]*x+f_side[3]*y)/sqrt(x*x+y*y+1e-30)\n"
           "compute         f_side near_side reduce sum v_f_out\n")
    return deck.replace(COMPUTE, old)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a triaxial parameter (default: a small AC-16 SAR 2.5 case)")
    args = ap.parse_args()
    params = dict(DEFAULT)
    for kv in args.set:
        k, _, v = kv.partition("=")
        params[k] = v
    work = Path(tempfile.mkdtemp(prefix="wall_radial_"))
    a = runner.write_deck("triaxial", params, out=work / "compute").path
    b = work / "variable"
    shutil.copytree(a, b)
    band = 1.05 * largest_radius(a)
    (b / "in.lmp").write_text(variable_deck((a / "in.lmp").read_text(), band))
    out: dict[str, object] = {}

    def go(name: str, folder: Path) -> None:
        try:
            out[name] = run_deck("in.lmp", folder, mode="lmp")
        except Exception as exc:  # noqa: BLE001 - reported below, with the other run's result
            out[name] = exc

    threads = [threading.Thread(target=go, args=(n, f)) for n, f in (("compute", a),
                                                                     ("variable", b))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for name, res in out.items():
        if isinstance(res, Exception):
            raise SystemExit(f"the {name} deck failed: {res}")
    identical = (a / "final.dump").read_bytes() == (b / "final.dump").read_bytes()
    loop = {n: out[n].loop_time_s for n in ("compute", "variable")}  # type: ignore[union-attr]
    atoms = sum(1 for _ in open(a / "final.dump")) - 9
    steps = int(out["compute"].thermo[-2]["Step"][-1])  # type: ignore[union-attr]
    ratio = loop["variable"] / loop["compute"]
    rec = {"params": params, "band_m": band, "atoms": atoms, "steps": steps,
           "loop_time_s": loop, "speedup": ratio, "final_dump_identical": identical}
    path = write_record("wall_radial", rec)
    print(f"{atoms} spheres, {steps} steps: loop time {loop['variable']:.1f} s with the variable, "
          f"{loop['compute']:.1f} s with compute wall/radial: {ratio:.2f}x; final dumps "
          f"{'identical' if identical else 'DIFFER'} ({path}; runs in {work})")
    if not identical:
        sys.exit(1)


if __name__ == "__main__":
    main()
