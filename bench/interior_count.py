"""How many aggregate spheres ``interior_spheres = "drop"`` leaves out, per gradation (issue 16).

Not part of the test suite. For each specimen folder (default: the seed-1 100 x 100 mm
specimens of the contact study, AC-16/20/25, ``bench/out/contact_study``), the specimen scene
is prepared again from the folder's recorded parameters (the delivery is a function of the
seed), the compacted poses are read from the folder's ``skeleton.dump``, and the mortar fill
is made twice, keeping and dropping the interior spheres. The kept fill must give the folder's
own sphere and bond counts (else the reconstruction is refused); the dropped one gives the
count that the option saves. No LAMMPS run: about a minute per specimen.

    .venv/bin/python bench/interior_count.py [FOLDER ...]     # -> bench/interior_count.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from common import write_record  # noqa: E402

from lmpdem.logparse import read_dump_frames  # noqa: E402
from lmpdem.scenes import get_scene  # noqa: E402
from lmpdem.scenes.compaction import DUMP_FILE  # noqa: E402
from lmpdem.specimen.fill import fill  # noqa: E402
from lmpdem.specimen.skeleton import read_poses  # noqa: E402

DEFAULT = [HERE / "out" / "contact_study" / "gradation_method" / f"gradation-{g}_seed-1" /
           "specimen" for g in ("AC-16", "AC-20", "AC-25")]


def count(folder: Path) -> dict:
    man = json.loads((folder / "manifest.json").read_text())
    res = json.loads((folder / "result.json").read_text())["values"]
    sc = get_scene("specimen")
    p = sc.Params.from_mapping(man["parameters"])
    prep = sc.prepare(p)
    d = prep.delivery
    _, cols, data = read_dump_frames(folder / DUMP_FILE)[-1]
    col = {c: data[:, i] for i, c in enumerate(cols)}
    read_poses(d, col["id"].astype(int), data[:, [cols.index(c) for c in ("x", "y", "z")]])
    kw = dict(radius_m=p.specimen_diameter_m / 2, height_m=p.specimen_height_m,
              fill_diameter_m=p.fill_diameter_m, lattice=p.lattice, rule=p.fill_rule,
              void_fraction=p.air_voids_pct / 100, seed=p.seed)
    keep = fill(d.placed, interior="keep", **kw)
    if keep.stats != res["fill"]:
        diff = {k: (keep.stats.get(k), res["fill"].get(k)) for k in res["fill"]
                if keep.stats.get(k) != res["fill"].get(k)}
        raise SystemExit(f"{folder}: the fill made again differs from the folder's: {diff}")
    drop = fill(d.placed, interior="drop", **kw)
    n_keep, n_drop = len(keep.xyz), len(drop.xyz)
    agg_keep = int((keep.body >= 0).sum())
    return {"folder": str(folder.relative_to(HERE.parent)), "gradation": p.gradation,
            "seed": p.seed, "clumps": len(d.placed), "spheres_keep": n_keep,
            "aggregate_spheres_keep": agg_keep, "spheres_drop": n_drop,
            "dropped": n_keep - n_drop, "dropped_share": (n_keep - n_drop) / n_keep,
            "dropped_share_of_aggregate": (n_keep - n_drop) / agg_keep if agg_keep else None,
            "bonds_keep": len(keep.bonds), "bonds_drop": len(drop.bonds)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="*", type=Path, default=DEFAULT)
    a = ap.parse_args()
    rows = [count(f) for f in a.folders]
    write_record("interior_count", {
        "what": "spheres left out by interior_spheres=drop (every lattice site within "
                "sqrt(3) d of the same aggregate), fill made again from each folder's poses",
        "rows": rows})
    for r in rows:
        print(f"{r['gradation']} seed {r['seed']}: {r['dropped']:,} of {r['spheres_keep']:,} "
              f"spheres ({r['dropped_share']:.1%}; {r['dropped_share_of_aggregate']:.1%} of the "
              f"aggregate spheres), bonds {r['bonds_keep']:,} -> {r['bonds_drop']:,}")


if __name__ == "__main__":
    main()
