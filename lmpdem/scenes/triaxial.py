"""``triaxial``: 3D packing under a servo-controlled confining pressure (docs/method.md s. 7).

A loose random assembly of spheres or SAR ellipsoid clumps (rigid bodies) fills the initial
specimen, a cylinder ``cylinder_diameter_m`` x ``height_m`` (100 mm x 200 mm); the lateral
wall (a cylinder region whose radius is a variable) and the top platen (a plane region moved
by a variable) are servo-controlled to the confining pressure, the bottom platen is fixed.

Servo law (stated): each wall moves at ``v = -v_max clip((s_t - s) / (band s_t), -1, 1)``
(inwards while its stress ``s`` is below the target ``s_t``), ``s`` from the contact forces
the wall exerts: lateral ``sum F_radial / (2 pi R H)``, top ``sum F_z / (pi R^2)``. The
position is the start value plus the integral of ``v`` (a running mean kept by
``fix ave/time``).

Equilibrium (stated): checked every ``check_every`` steps, both stresses within
``pressure_tolerance`` of the target and the rms unbalanced force of the bodies below
``unbalanced_force_ratio`` times the mean contact force (``fix halt``); or the cap
``max_time_s``, and the result says which.

Porosity (stated): in a measurement cylinder ``wall_margin`` largest body sizes inside the
final walls (side, floor, top), the share of volume covered by the union of spheres: exact
for lone spheres (caps, lens-area quadrature at the side), a voxel union (spacing a fifth of
the smallest sphere radius) for clumps, so a clump's own overlaps count once. The global
value (all solid, as the union volume of each body's spheres, over pi R^2 H) is reported too.
Coordination: mean number of other bodies touched by the bodies centred in the measurement
region (walls and a clump's own spheres do not count).

Example:
    >>> TriaxialParams(particle="ellipsoid", sar=2.5).confining_pressure_Pa
    10000000.0
"""

from __future__ import annotations

import math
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
class TriaxialParams(pk.PackingParams):
    particle: str = param("sphere", doc="body shape: spheres or the method's SAR ellipsoid clumps",
                          choices=("sphere", "ellipsoid"))
    sar: float = param(2.0, doc="section aspect ratio of the ellipsoid clumps (method: 1.5-3.5)",
                       lo=1.0, lo_open=True, hi=3.5)
    cylinder_diameter_m: float = param(0.1, unit="m", doc="initial specimen diameter",
                                       lo=0.0, lo_open=True, hi=1.0)
    height_m: float = param(0.2, unit="m", doc="initial specimen height", lo=0.0, lo_open=True,
                            hi=2.0)


class TriaxialScene(Scene):
    name = "triaxial"
    summary = "3D packing of spheres or SAR ellipsoid clumps under servo-controlled confinement"
    Params = TriaxialParams
    progress_key = "v_sigma_r"

    def prepare(self, params: AnyParams) -> Prepared:
        p = self.params(params)
        r0, h0 = p.cylinder_diameter_m / 2.0, p.height_m
        approach = pk.approach_stage(p, f"v_radius*v_radius*v_ztop/{r0 * r0 * h0!r}")
        classes = pk.size_classes(p.gradation, p.diameter_m)
        tpl = pk.templates_3d(p.particle, p.sar, classes, p.density_kg_m3)
        d_max = max(t.d_eq_m for t in tpl)
        extent = max(2.0 * t.clump.bounding_radius for t in tpl)
        pk.check_sizes(p, d_max, extent, p.cylinder_diameter_m, "cylinder diameter")
        counts = pk.body_counts(tpl, math.pi * r0 * r0 * h0, p.initial_solid_fraction)
        if sum(counts) > 200_000:
            raise InputError(f"{sum(counts)} bodies is above the 200000 this scene allows; use "
                             "larger bodies or a smaller specimen.")

        def inside(pts: np.ndarray, rad: np.ndarray) -> bool:
            return bool((np.hypot(pts[:, 0], pts[:, 1]) + rad < r0).all()
                        and (pts[:, 2] - rad > 0).all() and (pts[:, 2] + rad < h0).all())

        def sample(rng: np.random.Generator, rb: float) -> np.ndarray:
            rr = max(r0 - rb, 0.0) * math.sqrt(rng.uniform())
            a = rng.uniform(0, 2 * math.pi)
            return np.array([rr * math.cos(a), rr * math.sin(a), rng.uniform(rb, max(rb, h0 - rb))])

        placed = pk.random_assembly(tpl, counts, inside=inside, sample=sample, dim=3, seed=p.seed)
        molecules, include, rigid = pk.body_files(tpl, placed, p.seed)
        files: dict[str, str | bytes] = {**molecules, "bodies.lmp": include}
        if rigid is not None:
            files["bodies_rigid.txt"] = rigid
        ts = pk.packing_timestep(tpl, p, pk.largest_strain_rate(p) * max(r0, h0))
        r_max_sphere = max(float(t.clump.radii.max()) for t in tpl)
        margin = 2.0 * extent
        context: dict[str, Any] = {
            **p.to_dict(),
            "scene": self.name, "title": self.summary, "lmpdem_version": __version__,
            "timestep_s": ts.dt_s, "rigid": rigid is not None, "approach": approach,
            "molecules": [t.clump.name for t in tpl], "n_bodies": len(placed),
            "dimension": 3, "boundary": "f f f", "components": ["x", "y", "z"],
            "radius0_m": r0, "height0_m": h0,
            # servo axes: the side wall's radius and the top platen's height
            "servo_axes": [{"axis": "r", "wall": "radius", "start_m": r0},
                           {"axis": "z", "wall": "ztop", "start_m": h0}],
            "box_xlo_m": -(r0 + margin), "box_xhi_m": r0 + margin,
            "box_ylo_m": -(r0 + margin), "box_yhi_m": r0 + margin,
            "box_zlo_m": -margin, "box_zhi_m": h0 + margin,
            "comm_cutoff_m": extent + 0.4 * r_max_sphere,
            "skin_m": 0.2 * r_max_sphere,
            # the walls' power on the bodies: the side wall's inward force times its inward
            # speed, the top platen's z force times its z speed (the floor is fixed)
            "wall_power": "-c_f_side*v_vel_r+c_f_top*v_vel_z",
            "work_floor_J": 1e-6 * p.confining_pressure_Pa * math.pi * r0**2 * h0,
            "wall_modulus_Pa": wall_gran_modulus(p.youngs_modulus_Pa, p.poisson),
            **pk.servo_stops(p, ts.dt_s),
        }
        deck = render("triaxial.lmp.j2", context)
        derived = {
            "n_bodies": len(placed), "n_spheres": int(sum(tpl[b.template].clump.n_spheres
                                                          for b in placed)),
            "bodies_per_class": counts, "size_classes_m": [c[0] for c in classes],
            "volume_shares": [c[1] for c in classes], "d_max_m": d_max, "body_extent_m": extent,
            "max_steps": context["max_steps"], "wall_modulus_Pa": context["wall_modulus_Pa"],
            "template_union_over_solid": [t.clump.union_volume() / t.solid_m if t.rigid else 1.0
                                          for t in tpl],
        }
        return Prepared(deck=deck, timestep=ts, files=files, derived=derived)

    def analyze(self, run_dir: Path, results: Results, prepared: Prepared,
                params: AnyParams) -> Outcome:
        p = params
        assert isinstance(p, TriaxialParams)
        output = main_output(results)
        _, cols, data = read_dump_frames(run_dir / "final.dump")[-1]
        col = {c: data[:, i] for i, c in enumerate(cols)}
        xyz = np.column_stack([col["x"], col["y"], col["z"]])
        r, mol = col["radius"], col["mol"].astype(int)
        last = output.thermo[0]  # the servo run's last line (at the halt)
        radius, ztop = float(last["v_radius"][-1]), float(last["v_ztop"][-1])
        d_max = prepared.derived["d_max_m"]
        m = p.wall_margin * d_max
        rm, z_lo, z_hi = radius - m, m, ztop - m
        if 2 * rm < d_max or z_hi - z_lo < 2 * d_max:
            raise InputError(
                f"the measurement region (radius {rm * 1e3:.1f} mm, height "
                f"{(z_hi - z_lo) * 1e3:.1f} mm) is smaller than the bodies ({d_max * 1e3:.1f} mm); "
                f"lower wall_margin = {p.wall_margin} or use a larger specimen.")
        v_region = math.pi * rm * rm * (z_hi - z_lo)
        rigid = bool((np.bincount(mol) > 1).any())
        if rigid:
            h = float(r.min()) / 5.0
            lo = np.array([-rm, -rm, z_lo])
            hi = np.array([rm, rm, z_hi])
            phi = measure.union_fraction(xyz, r, lo, hi,
                                    lambda ax: ax[0] ** 2 + ax[1] ** 2 < rm * rm, h)
            method = (f"voxel union of the clump spheres (spacing {h:.3g} m) in the measurement "
                      "cylinder; own overlaps counted once")
        else:
            phi = float(measure.sphere_volume_in_cylinder(xyz, r, rm, z_lo, z_hi).sum() / v_region)
            method = "exact sphere volume in the measurement cylinder (caps, lens quadrature)"
        ids, cen = measure.body_centres(xyz, mol, col["mass"])
        in_region = ids[(np.hypot(cen[:, 0], cen[:, 1]) < rm)
                        & (cen[:, 2] > z_lo) & (cen[:, 2] < z_hi)]
        pairs, ov = measure.body_contacts(xyz, r, mol)
        z_mean, rattlers = measure.coordination(pairs, in_region)
        union = prepared.derived["template_union_over_solid"]
        sr, sz = float(last["f_window[1]"][-1]), float(last["f_window[2]"][-1])
        steps = int(last["Step"][-1])
        end = pk.servo_end(last, prepared.derived["max_steps"])
        dt = prepared.timestep.dt_s
        class_solid = [n * (math.pi / 6 * d**3)
                       for n, d in zip(prepared.derived["bodies_per_class"],
                                       prepared.derived["size_classes_m"], strict=True)]
        solid_global = sum(u * s for u, s in zip(union, class_solid, strict=True))
        result = {
            "n_bodies": int(len(ids)),
            "n_spheres": int(len(r)),
            "packing_fraction": phi,
            "porosity": 1.0 - phi,
            "global_packing_fraction": solid_global / (math.pi * radius**2 * ztop),
            "measurement": {"method": method, "radius_m": rm, "z_lo_m": z_lo, "z_hi_m": z_hi,
                            "bodies_in_region": int(len(in_region))},
            "coordination_number": z_mean,
            "rattler_fraction": rattlers,
            "final_radius_m": radius, "final_height_m": ztop,
            "sigma_r_Pa": sr, "sigma_z_Pa": sz,
            "pressure_error": max(abs(sr / p.confining_pressure_Pa - 1),
                                  abs(sz / p.confining_pressure_Pa - 1)),
            "unbalanced_force_ratio": float(last["v_ufr"][-1]),
            **end,
            "equilibrium_criterion": (f"|sigma/target - 1| < {p.pressure_tolerance:g} on side and "
                                      f"top, rms unbalanced force < {p.unbalanced_force_ratio:g} "
                                      "x mean contact force"),
            "equilibrium_time_s": steps * dt,
            "steps": steps,
            "max_overlap_over_d": float(ov.max() / d_max) if ov.size else 0.0,
            "mean_overlap_over_d": float(ov.mean() / d_max) if ov.size else 0.0,
            "pressure_over_modulus": p.confining_pressure_Pa / p.youngs_modulus_Pa,
            **pk.energy_balance(last),
            **pk.servo_inertial_numbers(last, ["radius", "ztop"], p, prepared.timestep.dt_s,
                                        list(zip(prepared.derived["size_classes_m"],
                                                 prepared.derived["volume_shares"],
                                                 strict=True))),
        }
        pk.warn_unsettled(self.name, run_dir, p, result, prepared.timestep.dt_s)
        return Outcome(result)
