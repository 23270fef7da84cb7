"""``creep``: a constant axial stress on the specimen's top layer, held; creep strain and
creep compliance ``J(t) = strain / stress`` against lab time (docs/viscoelastic_tests.md).

The stress is ramped in (``sin^2``, over ``ramp_time_s`` or, if longer, ten periods of the
specimen's estimated first axial resonance, so the step rings little) and held for
``hold_time_s``. Time scaling as the uniaxial test's: the Burger's viscosities are divided by
``rate_speedup`` and every lab time too; the curve is reported on lab time (run time x
``rate_speedup``). For a mortar-only specimen the macro Burger's parameters
``J(t) = 1/E1 + t/eta1 + (1/E2)(1 - exp(-E2 t/eta2))`` are fitted to the curve after the ramp.

Example:
    >>> from lmpdem.scenes.creep import CreepParams
    >>> CreepParams().stress_Pa
    100000.0
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..deck import render
from ..errors import InputError
from ..params import param
from ..viscoelastic import fit_burgers
from .base import AnyParams, Outcome, Prepared, Results, Scene
from .stress_control import RAMP_PERIODS, StressControlParams, contact_lines, setup, setup_values

log = logging.getLogger(__name__)

CURVE = "creep.txt"
MAX_STEPS = 50_000_000


@dataclass(frozen=True)
class CreepParams(StressControlParams):
    stress_Pa: float = param(1.0e5, unit="Pa", doc="axial creep stress (compression)", lo=0.0,
                             lo_open=True, hi=1.0e7)
    hold_time_s: float = param(100.0, unit="s", doc="lab time the stress is held after the ramp",
                               lo=0.0, lo_open=True, hi=1.0e6)
    ramp_time_s: float = param(0.1, unit="s", doc="lab time of the load ramp (sin^2); the run's "
                               "ramp is at least ten periods of the specimen's first axial "
                               "resonance", lo=0.0, lo_open=True, hi=1.0e4)
    rate_speedup: float = param(300.0, doc="factor on time: viscosities and lab times divided "
                                "by it (as the uniaxial test's); 300 keeps the compliance within "
                                "0.05 % and the fitted E2 within 5 % of rate 30 on the mortar "
                                "lattice (bench/viscoelastic_ladder.json)", lo=1.0, hi=1.0e7)
    curve_points: int = param(500, doc="points of the creep curve", lo=10, hi=1_000_000)


class CreepScene(Scene):
    name = "creep"
    summary = "constant axial stress held; creep strain, compliance J(t), macro Burger's fit"
    Params = CreepParams
    progress_key = "v_strain"

    def prepare(self, params: AnyParams) -> Prepared:
        p = self.params(params)
        s = setup(p, self.name, self.summary)
        S = p.rate_speedup
        f1 = s.resonance_hz()
        ramp_run = max(p.ramp_time_s / S, RAMP_PERIODS / f1)
        hold_run = p.hold_time_s / S
        steps = int(math.ceil((ramp_run + hold_run) / s.dt_s))
        if steps > MAX_STEPS:
            raise InputError(f"hold_time_s = {p.hold_time_s:g} s at rate_speedup = {S:g} and the "
                             f"time step {s.dt_s:.3g} s needs {steps:,} steps; allowed up to "
                             f"{MAX_STEPS:,}: raise rate_speedup or shorten hold_time_s.")
        every = max(1, steps // p.curve_points)
        c = s.coeffs
        tau_min = min(c["Cmn"] / c["Kmn"], c["Ckn"] / c["Kkn"]) / S
        warnings = []
        if tau_min < RAMP_PERIODS / (2.0 * math.pi * f1):
            warnings.append(
                f"the bonds' fastest Burger's time {tau_min:.3g} s (run time, rate_speedup = "
                f"{S:g}) is under ten radian periods of the specimen's first axial resonance "
                f"({f1:.3g} Hz, estimated): the creep is not quasi-static; lower rate_speedup")
        ctx = dict(s.context)
        ctx.update({"contact_lines": contact_lines(s.mats, p, S),
                    "bond_coeff_lines": s.bond_lines(S), "stress_Pa": p.stress_Pa,
                    "ramp_s": ramp_run, "ramp_twice_s": 2.0 * ramp_run, "steps": steps,
                    "print_every": every, "curve_file": CURVE,
                    "stress_max_Pa": p.stress_Pa, "guard_every": every,
                    "work_scale_J": p.stress_Pa * s.area_m2 * s.gauge_m})
        files: dict[str, str | bytes] = {**s.spec.files()}
        deck = render("creep.lmp.j2", ctx)
        derived = {"specimen": s.meta, "setup": setup_values(s), "rate_speedup": S,
                   "viscosity_scale": 1.0 / S, "ramp_run_s": ramp_run,
                   "ramp_lab_s": ramp_run * S, "hold_run_s": hold_run, "steps": steps,
                   "timestep_used_s": s.dt_s, "warnings": warnings,
                   "mortar_only": s.spec.infile is None}
        for w in warnings:
            log.warning(w)
        return Prepared(deck=deck, timestep=s.timestep, files=files, derived=derived)

    def analyze(self, run_dir: Path, results: Results, prepared: Prepared,
                params: AnyParams) -> Outcome:
        p = params
        assert isinstance(p, CreepParams)
        d = prepared.derived
        curve = read_curve(run_dir / CURVE)
        if len(curve) < 5:
            raise InputError(f"{run_dir / CURVE} holds {len(curve)} points; the run stopped "
                             "before loading.")
        S = p.rate_speedup
        t_lab = curve[:, 1] * S
        strain = curve[:, 3]
        J = strain / p.stress_Pa
        held = t_lab >= d["ramp_lab_s"]
        res: dict[str, Any] = {
            "stress_Pa": p.stress_Pa, "hold_time_s": p.hold_time_s,
            "ramp_lab_s": d["ramp_lab_s"],
            "strain_at_hold_start": float(strain[held][0]) if held.any() else float("nan"),
            "strain_final": float(strain[-1]), "compliance_final_1_Pa": float(J[-1]),
            "gauge_strain_at_hold_start": (float(curve[held, 5][0]) if held.any()
                                           else float("nan")),
            "gauge_strain_final": float(curve[-1, 5]),
            "time_final_s": float(t_lab[-1]), "broken_bonds_final": int(curve[-1, 4]),
            "points": int(len(curve)), "steps": int(d["steps"]),
            "time_scaling": {"rate_speedup": S, "viscosity_scale": 1.0 / S,
                             "run_time_s": float(curve[-1, 1])},
            **d["setup"],
        }
        warnings = list(d["warnings"])
        if d["mortar_only"] and held.sum() >= 5:
            fit = fit_burgers(t_lab[held], J[held], ramp_s=d["ramp_lab_s"])
            res["burgers_fit"] = fit.as_dict()
        else:
            res["burgers_fit"] = None
        if warnings:
            res["warning"] = "; ".join(warnings)
        csv = ["time_s,strain,stress_Pa,compliance_1_Pa,broken_bonds,gauge_strain"]
        csv += [f"{t:.10g},{e:.10g},{sg:.10g},{j:.10g},{int(b)},{g:.10g}"
                for t, e, sg, j, b, g in zip(t_lab, strain, curve[:, 2], J, curve[:, 4],
                                             curve[:, 5], strict=True)]
        return Outcome(res, files={"creep.csv": "\n".join(csv) + "\n"},
                       figures={"creep.png": creep_figure(t_lab, J, res)})


def read_curve(path: Path) -> np.ndarray:
    """The creep file: columns step, run time (s), stress (Pa), strain (the platens'), broken
    bonds, strain between the gauge points."""
    if not path.is_file():
        return np.zeros((0, 6))
    return np.loadtxt(path, comments="#", ndmin=2).reshape(-1, 6)


def creep_figure(t_lab: np.ndarray, J: np.ndarray, res: dict[str, Any]) -> Any:
    """Creep compliance against lab time, with the Burger's fit when there is one."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..viscoelastic import burgers_compliance

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(t_lab, J * 1e9, "k-", lw=1.2, label="J(t), the run")
    fit = res.get("burgers_fit")
    if fit:
        tt = t_lab[t_lab >= res["ramp_lab_s"]]
        ax.plot(tt, burgers_compliance(tt, fit["E1_Pa"], fit["eta1_Pa_s"], fit["E2_Pa"],
                                       fit["eta2_Pa_s"]) * 1e9, "r--", lw=1,
                label=f"Burger's fit (rms {fit['rms_residual_rel']:.1e})")
    ax.set_xlabel("time (s, lab)")
    ax.set_ylabel("creep compliance (1/GPa)")
    ax.set_title(f"creep at {res['stress_Pa'] / 1e3:.4g} kPa")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
