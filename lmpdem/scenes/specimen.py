"""``specimen``: the graded asphalt specimen of the method, end to end, as three stages.

1. deck (the ``compaction`` scene's): delivery of the coarse skeleton, top wall to the specimen
   height, held to its stated equilibrium;
2. step ``fill`` (Python, :mod:`lmpdem.specimen.fill`): the compacted poses read back, a lattice
   of fill spheres over the cylinder, spheres in an aggregate join it, the rest mortar, mortar
   removed at random to the target void content (``air_voids_pct``), bonds mortar-mortar and
   aggregate-mortar; the specimen's data file and infile;
3. deck ``check`` in ``fill/``: reads the specimen into LAMMPS (Burger's bonds when the plugin
   is there), makes every aggregate one ``fix rigid/small`` body with its solid's mass, centre
   and inertia, and writes a restart.

The specimen folder is the run folder (the format of :mod:`lmpdem.specimen.folder`):
``specimen.data``, ``bodies.infile``, ``specimen.json``, ``fill/specimen.restart``, and a
picture ``specimen_cut.png`` (a cut through the middle: aggregate, mortar, void).

Mortar density (stated): the mortar spheres carry the fines (< 4.75 mm) and the binder of the
mass calculation, so their density is ``(M_fines + M_binder) / (N_mortar v_sphere)``.

Example:
    >>> from lmpdem.scenes.specimen import SpecimenParams
    >>> SpecimenParams().fill_diameter_m
    0.0025
"""

from __future__ import annotations

import json
import logging
import math
import re
import time
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..deck import render
from ..errors import EngineError, InputError
from ..params import param
from ..plugin import is_built
from ..runlog import RunOutput
from ..specimen.datafile import data_text
from ..specimen.fill import check_end_mortar_layers, check_fill_size, fill
from ..specimen.folder import DATA, DENSITY_KEY, FILL_DIR, INFILE, META, RESTART, SpecimenFiles
from ..specimen.gradation import COARSE_LIMIT_MM
from .base import AnyParams, Deck, Outcome, Prepared, Results, Step, main_output
from .compaction import CompactionParams, CompactionScene, SkeletonPrepared

log = logging.getLogger(__name__)



@dataclass(frozen=True)
class SpecimenParams(CompactionParams):
    fill_diameter_m: float = param(0.0025, unit="m", doc="diameter of the fill spheres",
                                   lo=0.0, lo_open=True, hi=0.02)
    lattice: str = param("sc", doc="fill lattice (nearest neighbours one diameter apart)",
                         choices=("sc", "bcc", "fcc"))
    fill_rule: str = param("centre", doc="a sphere joins an aggregate when its centre is "
                           "inside the solid (centre) or when it overlaps it (overlap)",
                           choices=("centre", "overlap"))
    mortar_modulus_Pa: float = param(0.63e9, unit="Pa", doc="mortar Young's modulus (contacts "
                                     "of unbonded mortar spheres)", lo=1e5, hi=1e12)
    mortar_poisson: float = param(0.4, doc="mortar Poisson's ratio", lo=0.0, hi=0.5,
                                  hi_open=True)
    materials_file: str = param("", doc="Burger's/parallel-bond parameter set (default "
                                "potentials/mortar_20C.toml)")
    interior_spheres: str = param("keep", doc="aggregate spheres whose every lattice "
                                  "neighbour within sqrt(3) d is of the same aggregate: keep, or "
                                  "drop (fewer atoms; the bodies keep their solids' mass, centre "
                                  "and inertia)", choices=("keep", "drop"))
    end_mortar_layers: int = param(0, doc="lattice layers at the bottom and top faces kept "
                                   "mortar (no stone reaches the platens); 0 is the method's "
                                   "fill, which cuts stones flush with the faces "
                                   "(docs/specimen.md)", lo=0, hi=20)


class SpecimenScene(CompactionScene):
    name = "specimen"
    summary = "graded asphalt specimen: skeleton compacted, mortar fill, voids, bonds"
    Params = SpecimenParams

    def prepare(self, params: AnyParams) -> SkeletonPrepared:
        p = self.params(params)
        rc, h, d = p.specimen_diameter_m / 2, p.specimen_height_m, p.fill_diameter_m
        if 4 * d > min(2 * rc, h):
            raise InputError(f"fill_diameter_m = {d:g} m is too large for the {2 * rc:g} x "
                             f"{h:g} m specimen; allowed up to a quarter of the smaller size.")
        check_end_mortar_layers(p.end_mortar_layers, d, h)
        prepared = super().prepare(p)
        d_min = min(x["lower_mm"] for x in prepared.targets["groups"]) * 1e-3
        assert prepared.delivery is not None
        t0 = time.perf_counter()
        prepared.derived["fill_check"] = check_fill_size(d, prepared.delivery.placed, d_min)
        coarse = prepared.derived["mass_calculation"]["steps"]["coarse_volume_fraction"]["value"]
        if coarse + p.air_voids_pct / 100 > 0.95:
            raise InputError(
                f"coarse aggregate ({100 * coarse:.1f} %) and air voids ({p.air_voids_pct:g} %) "
                "leave almost no mortar; lower air_voids_pct or the coarse content.")
        prepared.derived["stage_times_s"]["fill_checks_s"] = time.perf_counter() - t0
        prepared.after = [Step("fill", partial(self._fill_step, prepared, p)),
                          Deck("check", partial(self._check_deck, prepared, p), folder=FILL_DIR)]
        return prepared

    def analyze(self, run_dir: Path, results: Results, prepared: Prepared,
                params: AnyParams) -> Outcome:
        p = params
        assert isinstance(p, SpecimenParams) and isinstance(prepared, SkeletonPrepared)
        made = results["fill"]
        fr, spec = made.values["fill_result"], made.values["specimen"]
        check = _check_values(run_dir / FILL_DIR, results["check"], fr, prepared,
                              burgers=made.values["burgers"])
        meta = {**spec.meta, "lammps_check": check}
        values = {**made.values["skeleton"], "fill": fr.stats, "lammps_check": check,
                  "specimen_folder": str(run_dir)}
        return Outcome(values, files={META: json.dumps(meta, indent=2, sort_keys=True) + "\n"})

    # ------------------------------------------------------------------ stages
    def _fill_step(self, prepared: SkeletonPrepared, p: SpecimenParams, run_dir: Path,
                   results: Results) -> Outcome:
        """The compacted skeleton (poses, its values and gradation check), then the fill."""
        skeleton = self.skeleton_outcome(run_dir, main_output(results), prepared, p)
        d = prepared.delivery
        assert d is not None
        rc, h, dia = p.specimen_diameter_m / 2, p.specimen_height_m, p.fill_diameter_m
        fr = fill(d.placed, radius_m=rc, height_m=h, fill_diameter_m=dia, lattice=p.lattice,
                  rule=p.fill_rule, void_fraction=p.air_voids_pct / 100, seed=p.seed,
                  interior=p.interior_spheres, end_mortar_layers=p.end_mortar_layers)
        spec = self._specimen(fr, prepared, p)
        files = {**skeleton.files, DATA: spec.data}
        if spec.infile is not None:
            files[INFILE] = spec.infile
        figures = {**skeleton.figures,
                   "specimen_cut.png": _cut_figure(fr, rc, h, dia,
                                                   title=f"{p.gradation}, seed {p.seed}")}
        # the check deck uses the Burger's bonds when the plugin is there
        return Outcome({"skeleton": skeleton.values, "fill_result": fr, "specimen": spec,
                        "burgers": is_built()}, files=files, figures=figures)

    @staticmethod
    def _check_deck(prepared: SkeletonPrepared, p: SpecimenParams, results: Results) -> str:
        burgers = bool(results["fill"].values["burgers"])
        lines: list[str] = []
        mfile = ""
        if burgers:
            from ..materials import bond_coeff_line, burgers_bond_coeffs, load_materials

            mats = load_materials(p.materials_file or None)
            mfile = mats.source
            r = p.fill_diameter_m / 2
            c = burgers_bond_coeffs(mats, r, r)
            lines = [bond_coeff_line(1, c), bond_coeff_line(2, c)]
        d = prepared.delivery
        assert d is not None
        bound = max(x.clump.bounding_radius for x in d.placed)
        context = {
            **p.to_dict(), "scene": "specimen fill check", "lmpdem_version": __version__,
            "title": "the specimen read back: bodies, bonds, restart",
            "comm_cutoff_m": 2 * bound + 4 * p.fill_diameter_m,
            "data_file": f"../{DATA}", "rigid_file": f"../{INFILE}", "restart_file": RESTART,
            "burgers": burgers, "bond_coeff_lines": lines, "materials_file": mfile,
            "skin_m": 0.1 * p.fill_diameter_m, "timestep_s": prepared.timestep.dt_s,
        }
        return render("specimen_fill.lmp.j2", context)

    # ------------------------------------------------------------------ pieces
    @staticmethod
    def _specimen(fr, prepared: SkeletonPrepared, p: SpecimenParams) -> SpecimenFiles:
        """The specimen in memory: data file, infile, description (``specimen.json``)."""
        from ..clumps import rigid_infile_text

        d = prepared.delivery
        assert d is not None
        dia = p.fill_diameter_m
        r = dia / 2
        v_sphere = 4.0 / 3.0 * math.pi * r**3
        steps = prepared.targets["steps"]
        g = prepared.gradation
        assert g is not None
        fines = steps["aggregate_mass_kg"]["value"] * g.passing_at(COARSE_LIMIT_MM) / 100
        binder = steps["binder_mass_kg"]["value"]
        n_mortar = int((fr.body < 0).sum())
        rho_mortar = (fines + binder) / (n_mortar * v_sphere)
        counts = np.bincount(fr.body[fr.body >= 0], minlength=len(d.placed))
        mass = np.array([x.mass_kg for x in d.placed])
        body = np.maximum(fr.body, 0)
        density = np.where(fr.body < 0, rho_mortar,
                           mass[body] / np.maximum(counts[body], 1) / v_sphere)
        rc = p.specimen_diameter_m / 2
        m = 2 * dia
        box = ((-rc - m, rc + m), (-rc - m, rc + m), (-m, p.specimen_height_m + m))
        data = data_text(fr.xyz, np.full(len(fr.xyz), r), density, mol=fr.body + 1,
                         types=np.where(fr.body < 0, 1, 2), box=box, n_types=2,
                         bonds=fr.bonds + 1, bond_types=fr.bond_types, n_bond_types=2,
                         title=f"lmpdem specimen {p.gradation} seed {p.seed}")
        infile = rigid_infile_text([(k + 1, x.clump, x.com_m, x.rotation)
                                    for k, x in enumerate(d.placed)])
        aggregates = [{"id": k + 1, "group_mm": x.group_mm, "mass_kg": x.mass_kg,
                       "volume_m3": x.volume_m3, "com_m": x.com_m.tolist(),
                       "rotation": x.rotation.tolist(), "spheres": int(counts[k]),
                       "solid_vertices_body_m": x.clump.solid_vertices.tolist()
                       if x.clump.solid_vertices is not None else None}
                      for k, x in enumerate(d.placed)]
        meta = {
            "kind": "graded asphalt specimen (lmpdem specimen scene)",
            "lmpdem_version": __version__, "gradation": p.gradation, "seed": p.seed,
            "diameter_m": p.specimen_diameter_m, "height_m": p.specimen_height_m,
            "z_bottom_m": 0.0, "z_top_m": p.specimen_height_m, "fill_diameter_m": dia,
            "lattice": p.lattice, "fill_rule": p.fill_rule,
            "n_atoms": int(len(fr.xyz)), "n_bonds": int(len(fr.bonds)),
            "n_bodies": len(d.placed),
            "atom_types": {"1": "mortar", "2": "aggregate"},
            "bond_types": {"1": "mortar-mortar", "2": "aggregate-mortar"},
            DENSITY_KEY: rho_mortar,
            "mortar_density_rule": "(M_fines + M_binder) / (N_mortar v_sphere)",
            "files": {"data": DATA, "infile": INFILE, "restart": f"{FILL_DIR}/{RESTART}"},
            "fill": fr.stats, "aggregates": aggregates,
        }
        return SpecimenFiles(data, meta, infile)



def _check_values(folder: Path, out: RunOutput, fr, prepared: SkeletonPrepared, *,
                  burgers: bool) -> dict[str, Any]:
    """What the check deck found: bodies, their atoms, bonds and atoms in LAMMPS."""
    text = (folder / "log.lammps").read_text()
    m = re.search(r"(\d+) rigid bodies with (\d+) atoms", text)
    if not m:
        raise EngineError(f"the check deck in {folder} did not report its rigid bodies.",
                          run_dir=str(folder))
    d = prepared.delivery
    assert d is not None
    bodies, atoms = int(m.group(1)), int(m.group(2))
    n_agg = int((fr.body >= 0).sum())
    last = out.thermo[-1] if out.thermo else {}
    return {"burgers_bonds": burgers, "rigid_bodies": bodies, "rigid_atoms": atoms,
            "aggregates": len(d.placed), "aggregate_spheres": n_agg,
            "every_aggregate_one_body": bodies == len(d.placed) and atoms == n_agg,
            "bonds_in_lammps": int(last["Bonds"][-1]) if "Bonds" in last else None,
            "bonds_written": int(len(fr.bonds)),
            "atoms_in_lammps": int(last["Atoms"][-1]) if "Atoms" in last else None,
            "wall_time_s": out.wall_time_s}


def _cut_figure(fr, rc: float, h: float, d: float, title: str) -> Any:
    """A vertical cut through the axis (|y| < d/2): aggregate spheres coloured by body,
    mortar grey, voids (removed sites) as open circles."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    from ..specimen.fill import lattice_sites

    sites = lattice_sites(fr.stats["lattice"], d, rc, h)
    band = np.abs(sites[:, 1]) < d / 2
    # interior aggregate spheres left out of the LAMMPS system are still aggregate here
    all_xyz = np.concatenate([fr.xyz, fr.interior_xyz])
    all_body = np.concatenate([fr.body, fr.interior_body])
    kept = {tuple(np.round(x / (1e-3 * d)).astype(int))
            for x in all_xyz[np.abs(all_xyz[:, 1]) < d / 2]}
    voids = [x for x in sites[band] if tuple(np.round(x / (1e-3 * d)).astype(int)) not in kept]
    sel = np.abs(all_xyz[:, 1]) < d / 2
    xyz, body = all_xyz[sel], all_body[sel]
    cmap = plt.get_cmap("tab20")
    fig, ax = plt.subplots(figsize=(5, 5 * h / (2 * rc) + 0.5))
    colours = ["0.75" if b < 0 else cmap(b % 20) for b in body]
    ax.add_collection(PatchCollection([Circle((x, z), d / 2) for x, _, z in xyz],
                                      facecolors=colours, edgecolors="none"))
    ax.add_collection(PatchCollection([Circle((x, z), d / 2) for x, _, z in voids],
                                      facecolors="white", edgecolors="red", linewidths=0.5))
    ax.set_xlim(-rc, rc)
    ax.set_ylim(0, h)
    ax.set_aspect("equal")
    ax.set_xlabel("x, m")
    ax.set_ylabel("z, m")
    ax.set_title(f"{title}: aggregate (colours), mortar (grey), void (red)", fontsize=8)
    fig.tight_layout()
    return fig
