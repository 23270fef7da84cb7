"""``biaxial``: 2D packing of disks or PGF polygon clumps under a servo-controlled confining
pressure on four walls (docs/method.md s. 7).

LAMMPS ``dimension 2`` with ``enforce2d``: bodies are disks (plain spheres in the plane) or
the method's regular-polygon disk clumps (rigid bodies), sized by the area-equivalent
diameter of the disk or polygon. The initial specimen is a ``width_m`` x ``height_m``
rectangle (100 mm x 200 mm); the four walls (plane regions moved by variables, opposite
walls symmetric about the centre) follow the servo law of :mod:`lmpdem.scenes.triaxial`
with the stress of a wall pair ``sigma = mean |F| / (L t)``: ``L`` the current length of
the walls, ``t`` the out-of-plane thickness, the volume-share weighted mean body size (the
disks and polygon prisms are one body size thick, so their masses are those of that slab).

Equilibrium: as in ``triaxial`` (both stresses within tolerance, rms unbalanced body force
small against the mean contact force). Area fraction (stated): in the measurement rectangle
``wall_margin`` largest body sizes inside the final walls, the share of area covered by the
union of disks: exact for lone disks (chord quadrature at the sides), a pixel union (spacing
a tenth of the smallest disk radius) for clumps. ``solid_area_fraction`` is the same region
measured with the polygons (the solids the clumps stand for) counted by body centre.

Example:
    >>> BiaxialParams(particle="polygon", pgf=6).width_m
    0.1
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__, measure
from ..contact import wall_gran_modulus
from ..deck import render
from ..errors import InputError
from ..logparse import read_dump_frames
from ..params import param
from . import packing as pk
from .base import AnyParams, Outcome, Prepared, Results, Scene, main_output


@dataclass(frozen=True)
class BiaxialParams(pk.PackingParams):
    particle: str = param("disk", doc="body shape: disks or the method's PGF polygon clumps",
                          choices=("disk", "polygon"))
    pgf: int = param(6, doc="plane geometry factor (polygon edges) of the clumps (method: 4-8)",
                     lo=3, hi=12)
    width_m: float = param(0.1, unit="m", doc="initial specimen width", lo=0.0, lo_open=True,
                           hi=2.0)
    height_m: float = param(0.2, unit="m", doc="initial specimen height", lo=0.0, lo_open=True,
                            hi=4.0)


class BiaxialScene(Scene):
    name = "biaxial"
    summary = "2D packing of disks or PGF polygon clumps under servo-controlled confinement"
    Params = BiaxialParams
    progress_key = "v_sigma_x"

    def prepare(self, params: AnyParams) -> Prepared:
        p = self.params(params)
        xw, yw = p.width_m / 2.0, p.height_m / 2.0
        approach = pk.approach_stage(p, f"v_xw*v_yw/{xw * yw!r}")
        classes = pk.size_classes(p.gradation, p.diameter_m)
        tpl = pk.templates_2d(p.particle, p.pgf, classes, p.density_kg_m3)
        d_max = max(t.d_eq_m for t in tpl)
        extent = max(2.0 * t.clump.bounding_radius for t in tpl)
        pk.check_sizes(p, d_max, extent, min(p.width_m, p.height_m), "specimen width")
        counts = pk.body_counts(tpl, p.width_m * p.height_m, p.initial_solid_fraction)
        if sum(counts) > 200_000:
            raise InputError(f"{sum(counts)} bodies is above the 200000 this scene allows; use "
                             "larger bodies or a smaller specimen.")

        def inside(pts: np.ndarray, rad: np.ndarray) -> bool:
            return bool((np.abs(pts[:, 0]) + rad < xw).all()
                        and (np.abs(pts[:, 1]) + rad < yw).all())

        def sample(rng: np.random.Generator, rb: float) -> np.ndarray:
            return np.array([rng.uniform(-max(xw - rb, 0), max(xw - rb, 0)),
                             rng.uniform(-max(yw - rb, 0), max(yw - rb, 0)), 0.0])

        placed = pk.random_assembly(tpl, counts, inside=inside, sample=sample, dim=2, seed=p.seed)
        molecules, include, rigid = pk.body_files(tpl, placed, p.seed)
        files: dict[str, str | bytes] = {**molecules, "bodies.lmp": include}
        if rigid is not None:
            files["bodies_rigid.txt"] = rigid
        thickness = sum(d * s for d, s in classes)
        dashpot = pk.face_dashpot_limit(tpl, p, thickness)
        ts = pk.packing_timestep(tpl, p, pk.largest_strain_rate(p) * max(xw, yw),
                                 extra=[dashpot] if dashpot is not None else None)
        r_max_sphere = max(float(t.clump.radii.max()) for t in tpl)
        margin = 2.0 * extent
        context: dict[str, Any] = {
            **p.to_dict(),
            "scene": self.name, "title": self.summary, "lmpdem_version": __version__,
            "timestep_s": ts.dt_s, "rigid": rigid is not None, "approach": approach,
            "molecules": [t.clump.name for t in tpl], "n_bodies": len(placed),
            "dimension": 2, "boundary": "f f p", "components": ["x", "y"],
            "half_width0_m": xw, "half_height0_m": yw, "thickness_m": thickness,
            "left_x0_m": -xw, "bottom_y0_m": -yw,
            # servo axes: the half width and half height of the walls
            "servo_axes": [{"axis": "x", "wall": "xw", "start_m": xw},
                           {"axis": "y", "wall": "yw", "start_m": yw}],
            "box_xlo_m": -(xw + margin), "box_xhi_m": xw + margin,
            "box_ylo_m": -(yw + margin), "box_yhi_m": yw + margin,
            "box_zlo_m": -extent, "box_zhi_m": extent,
            "comm_cutoff_m": extent + 0.4 * r_max_sphere,
            "skin_m": 0.2 * r_max_sphere,
            # the walls' power on the bodies: each wall's normal force times its speed (the
            # right and top walls move at vel_x, vel_y, the left and bottom ones opposite)
            "wall_power": "v_vel_x*(c_f_right-c_f_left)+v_vel_y*(c_f_top-c_f_bottom)",
            "work_floor_J": 1e-6 * p.confining_pressure_Pa * 4.0 * xw * yw * thickness,
            "wall_modulus_Pa": wall_gran_modulus(p.youngs_modulus_Pa, p.poisson),
            **pk.servo_stops(p, ts.dt_s),
        }
        deck = render("biaxial.lmp.j2", context)
        derived = {
            "n_bodies": len(placed),
            "n_spheres": int(sum(tpl[b.template].clump.n_spheres for b in placed)),
            "bodies_per_class": counts, "size_classes_m": [c[0] for c in classes],
            "volume_shares": [c[1] for c in classes], "d_max_m": d_max, "body_extent_m": extent,
            "thickness_m": thickness, "max_steps": context["max_steps"],
            "wall_modulus_Pa": context["wall_modulus_Pa"],
            "template_solid_area_m2": [t.solid_m for t in tpl],
        }
        return Prepared(deck=deck, timestep=ts, files=files, derived=derived)

    def analyze(self, run_dir: Path, results: Results, prepared: Prepared,
                params: AnyParams) -> Outcome:
        p = params
        assert isinstance(p, BiaxialParams)
        output = main_output(results)
        _, cols, data = read_dump_frames(run_dir / "final.dump")[-1]
        col = {c: data[:, i] for i, c in enumerate(cols)}
        xy = np.column_stack([col["x"], col["y"]])
        r, mol = col["radius"], col["mol"].astype(int)
        last = output.thermo[0]  # the servo run's last line (at the halt)
        xw, yw = float(last["v_xw"][-1]), float(last["v_yw"][-1])
        d_max = prepared.derived["d_max_m"]
        m = p.wall_margin * d_max
        ax, ay = xw - m, yw - m
        if 2 * ax < d_max or 2 * ay < d_max:
            raise InputError(
                f"the measurement rectangle ({2 * ax * 1e3:.1f} x {2 * ay * 1e3:.1f} mm) is "
                f"smaller than the bodies ({d_max * 1e3:.1f} mm); lower wall_margin = "
                f"{p.wall_margin} or use a larger specimen.")
        rigid = bool((np.bincount(mol) > 1).any())
        if rigid:
            h = float(r.min()) / 10.0
            phi = measure.union_fraction(xy, r, np.array([-ax, -ay]), np.array([ax, ay]),
                                    lambda g: np.ones((1, 1), bool), h)
            method = (f"pixel union of the clump disks (spacing {h:.3g} m) in the measurement "
                      "rectangle; own overlaps counted once")
        else:
            phi = float(measure.disk_area_in_rect(xy, r, -ax, ax, -ay, ay).sum() / (4 * ax * ay))
            method = "exact disk area in the measurement rectangle (chord quadrature at the sides)"
        ids, cen = measure.body_centres(np.column_stack([xy, np.zeros(len(r))]), mol, col["mass"])
        inside = (np.abs(cen[:, 0]) < ax) & (np.abs(cen[:, 1]) < ay)
        in_region = ids[inside]
        areas = np.array(prepared.derived["template_solid_area_m2"])
        solid_area = areas[0] * inside.sum() if len(areas) == 1 else float("nan")
        # every body's solid (disk or polygon) over the area the walls enclose
        solid_all = sum(n * a for n, a in zip(prepared.derived["bodies_per_class"], areas,
                                              strict=True))
        pairs, ov = measure.body_contacts(np.column_stack([xy, np.zeros(len(r))]), r, mol)
        z_mean, rattlers = measure.coordination(pairs, in_region)
        steps = int(last["Step"][-1])
        end = pk.servo_end(last, prepared.derived["max_steps"])
        sx, sy = float(last["f_window[1]"][-1]), float(last["f_window[2]"][-1])
        result = {
            "n_bodies": int(len(ids)),
            "n_spheres": int(len(r)),
            "area_fraction": phi,
            "porosity": 1.0 - phi,
            "solid_area_fraction": solid_area / (4 * ax * ay),
            "global_area_fraction": solid_all / (4 * xw * yw),
            "measurement": {"method": method, "half_width_m": ax, "half_height_m": ay,
                            "bodies_in_region": int(len(in_region)),
                            "solid_area_fraction": "body solids (disk or polygon) counted by "
                                                   "centre, mono only"},
            "coordination_number": z_mean,
            "rattler_fraction": rattlers,
            "final_width_m": 2 * xw, "final_height_m": 2 * yw,
            "sigma_x_Pa": sx, "sigma_y_Pa": sy,
            "pressure_error": max(abs(sx / p.confining_pressure_Pa - 1),
                                  abs(sy / p.confining_pressure_Pa - 1)),
            "unbalanced_force_ratio": float(last["v_ufr"][-1]),
            **end,
            "equilibrium_criterion": (f"|sigma/target - 1| < {p.pressure_tolerance:g} on both wall "
                                      f"pairs, rms unbalanced force < {p.unbalanced_force_ratio:g}"
                                      " x mean contact force"),
            "equilibrium_time_s": steps * prepared.timestep.dt_s,
            "steps": steps,
            "max_overlap_over_d": float(ov.max() / d_max) if ov.size else 0.0,
            "mean_overlap_over_d": float(ov.mean() / d_max) if ov.size else 0.0,
            "pressure_over_modulus": p.confining_pressure_Pa / p.youngs_modulus_Pa,
            **pk.energy_balance(last),
            **pk.servo_inertial_numbers(last, ["xw", "yw"], p, prepared.timestep.dt_s,
                                        list(zip(prepared.derived["size_classes_m"],
                                                 prepared.derived["volume_shares"],
                                                 strict=True))),
        }
        pk.warn_unsettled(self.name, run_dir, p, result, prepared.timestep.dt_s)
        return Outcome(result)
