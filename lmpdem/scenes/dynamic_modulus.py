"""``dynamic_modulus``: a sinusoidal axial stress about a small seating stress at the
frequencies of the standard sweep; ``|E*|`` and the phase angle per frequency from
least-squares sinusoids (docs/viscoelastic_tests.md).

Per frequency ``f`` (a block of ``cycles`` cycles, in the order given): the stress is
``seating + w(tau) A_f sin(2 pi f_run tau)``, ``w`` a ``sin^2`` ramp over the block's first
cycle (the seating itself ramps in with the first block). Time scaling: each frequency runs
at ``f_run = f S_f`` with the Burger's viscosities divided by the same ``S_f`` (so ``omega
C`` and the response are the lab's): ``S_f = run_frequency_hz / f`` (every frequency at the
same run frequency; default) or one ``rate_speedup`` for all. ``|E*| = stress amplitude /
strain amplitude`` and the phase angle (strain behind stress) come from fits of
``drift (quadratic) + a cos + b sin`` to the last ``fit_cycles`` cycles of each block; the
first ``cycles - fit_cycles`` are discarded (the ramp and the transient).

Amplitude rule: ``A_f = target_strain x E_est(f)``, ``E_est`` the specimen's modulus from one
bond's complex stiffness at ``f`` (:func:`lmpdem.scenes.stress_control.elastic_estimate_Pa`);
the measured strain amplitude is checked against 50-150 microstrain.

Example:
    >>> from lmpdem.scenes.dynamic_modulus import parse_frequencies
    >>> parse_frequencies("25, 10, 0.1")
    (25.0, 10.0, 0.1)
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
from ..viscoelastic import fit_sinusoid
from .base import AnyParams, Outcome, Prepared, Results, Scene
from .stress_control import StressControlParams, contact_lines, setup, setup_values

log = logging.getLogger(__name__)

CURVE = "cycles.txt"
MAX_STEPS = 50_000_000
#: the strain amplitudes of the standard test (AASHTO T 342 / T 378: 50 to 150 microstrain)
STRAIN_BAND = (50e-6, 150e-6)
#: a run frequency above this share of the estimated first axial resonance gets a warning
INERTIA_SHARE = 0.1
#: a strain fit whose rms residual is above this share of its amplitude gets a warning (the
#: response is not one sinusoid: on specimens with stones, contacts that open in tension)
FIT_RESIDUAL_MAX = 0.03


@dataclass(frozen=True)
class DynamicModulusParams(StressControlParams):
    frequencies_hz: str = param("25,10,5,1,0.5,0.1", doc="lab frequencies of the sweep, Hz, "
                                "comma-separated, run in this order (each > 0, at most 1000)")
    cycles: int = param(6, doc="load cycles per frequency", lo=2, hi=100_000)
    fit_cycles: int = param(3, doc="last cycles of each frequency fitted (the first cycles - "
                            "fit_cycles are discarded: the ramp and the transient)", lo=1,
                            hi=100_000)
    target_strain: float = param(1.0e-4, doc="strain amplitude the stress amplitude is chosen "
                                 "for (from the specimen's elastic estimate)", lo=50e-6,
                                 hi=150e-6)
    stress_amplitude_Pa: float = param(0.0, unit="Pa", doc="stress amplitude at every "
                                       "frequency (0: target_strain x the estimate at each "
                                       "frequency)", lo=0.0, hi=1.0e8)
    seating_fraction: float = param(0.05, doc="seating stress / the sweep's largest amplitude "
                                    "(at 1 or more the stress stays compressive, as the "
                                    "standard's haversine: specimens with stones, whose contacts "
                                    "open in tension)", lo=0.0, hi=2.0)
    run_frequency_hz: float = param(50.0, unit="Hz", doc="the frequency every block runs at "
                                    "(speed-up run_frequency_hz / f, viscosities divided by "
                                    "it), used when rate_speedup = 0; keep it under 0.1 of the "
                                    "specimen's first axial resonance (|E*| within 0.6 %, "
                                    "bench/viscoelastic_ladder.json; 50 Hz is 0.05 of the "
                                    "default 100 x 150 mm cylinder's)", lo=0.0, lo_open=True,
                                    hi=1.0e6)
    rate_speedup: float = param(0.0, doc="one speed-up for all frequencies (run frequency f x "
                                "rate_speedup); 0: per frequency, from run_frequency_hz",
                                lo=0.0, hi=1.0e7)
    points_per_cycle: int = param(40, doc="samples per cycle written and fitted", lo=8,
                                  hi=100_000)

    def __post_init__(self) -> None:
        # one frequency given as a number (`--set frequencies_hz=25`, TOML `frequencies_hz =
        # 25`) is a one-frequency sweep: kept as its text so the manifest reads back the same
        f = self.frequencies_hz
        if isinstance(f, int | float) and not isinstance(f, bool):
            object.__setattr__(self, "frequencies_hz", repr(f))
        super().__post_init__()


def parse_frequencies(text: str) -> tuple[float, ...]:
    """``"25,10,5"`` -> ``(25.0, 10.0, 5.0)``; each must be a number in (0, 1000] Hz.

    Raises:
        InputError: naming the bad entry and the allowed range.
    """
    out = []
    for raw in str(text).split(","):
        try:
            f = float(raw)
        except ValueError:
            raise InputError(f"frequencies_hz entry {raw.strip()!r} (of {text!r}) is not a "
                             "number; give comma-separated frequencies in (0, 1000] Hz.") from None
        if not (0.0 < f <= 1000.0) or not math.isfinite(f):
            raise InputError(f"frequencies_hz entry {f:g} Hz (of {text!r}) is outside the "
                             "allowed range (0, 1000] Hz.")
        out.append(f)
    if not out:
        raise InputError("frequencies_hz is empty; give at least one frequency in (0, 1000] Hz.")
    return tuple(out)


def stress_expression(seat_Pa: float, amp_Pa: float, f_run_hz: float, ramp_s: float,
                      ramp_seating: bool) -> str:
    """The block's stress as a LAMMPS equal-style formula of ``v_tau``."""
    w = (f"((v_tau<{ramp_s!r})*sin(PI*v_tau/{2.0 * ramp_s!r})^2+(v_tau>={ramp_s!r}))")
    osc = f"{amp_Pa!r}*{w}*sin({2.0 * math.pi * f_run_hz!r}*v_tau)"
    seat = f"{seat_Pa!r}*{w}" if ramp_seating else f"{seat_Pa!r}"
    return f"{seat}+{osc}"


class DynamicModulusScene(Scene):
    name = "dynamic_modulus"
    summary = "sinusoidal axial stress over a frequency sweep; |E*| and phase angle"
    Params = DynamicModulusParams
    progress_key = "v_strain"

    def prepare(self, params: AnyParams) -> Prepared:
        p = self.params(params)
        freqs = parse_frequencies(p.frequencies_hz)
        if p.fit_cycles > p.cycles - 1:
            raise InputError(f"fit_cycles = {p.fit_cycles} with cycles = {p.cycles}: at least the "
                             f"first cycle (the ramp) is discarded; allowed 1 to {p.cycles - 1}.")
        if p.rate_speedup == 0.0 and p.run_frequency_hz < max(freqs):
            raise InputError(f"run_frequency_hz = {p.run_frequency_hz:g} Hz is below the sweep's "
                             f"{max(freqs):g} Hz (a speed-up below 1); allowed from "
                             f"{max(freqs):g} Hz, or set rate_speedup >= 1.")
        if 0.0 < p.rate_speedup < 1.0:
            raise InputError(f"rate_speedup = {p.rate_speedup:g} is below 1; allowed 0 (per "
                             "frequency, from run_frequency_hz) or [1, 1e7].")
        s = setup(p, self.name, self.summary)
        f1 = s.resonance_hz()
        dt = s.dt_s
        speedups = [p.rate_speedup if p.rate_speedup > 0 else p.run_frequency_hz / f
                    for f in freqs]
        estimates = [s.modulus_estimate_Pa(2.0 * math.pi * f) for f in freqs]
        amps = [p.stress_amplitude_Pa or p.target_strain * e for e in estimates]
        seat = p.seating_fraction * max(amps)
        blocks: list[dict[str, Any]] = []
        start = 0
        for k, (f, S, amp, e) in enumerate(zip(freqs, speedups, amps, estimates, strict=True)):
            f_run = f * S
            spc = 1.0 / (f_run * dt)
            steps = int(round(p.cycles * spc))
            every = max(1, int(round(spc / p.points_per_cycle)))
            if spc < 2 * p.points_per_cycle and spc < 40:
                raise InputError(f"at {f:g} Hz the run frequency {f_run:.4g} Hz gives "
                                 f"{spc:.1f} steps per cycle at the time step {dt:.3g} s; "
                                 "at least 40 are needed: lower run_frequency_hz or "
                                 "rate_speedup.")
            blocks.append({"frequency_hz": f, "speedup": S, "run_frequency_hz": f_run,
                           "amplitude_Pa": amp, "modulus_estimate_Pa": e,
                           "start_step": start, "steps": steps, "cycles": p.cycles,
                           "print_every": every, "ramp_run_s": 1.0 / f_run,
                           "stress": stress_expression(seat, amp, f_run, 1.0 / f_run, k == 0),
                           "bond_coeff_lines": s.bond_lines(S),
                           "contact_lines": contact_lines(s.mats, p, S)})
            start += steps
        if start > MAX_STEPS:
            raise InputError(f"the sweep needs {start:,} steps at the time step {dt:.3g} s; "
                             f"allowed up to {MAX_STEPS:,}: raise run_frequency_hz / rate_speedup "
                             "or fewer cycles.")
        warnings = []
        f_run_max = max(b["run_frequency_hz"] for b in blocks)
        if f_run_max > INERTIA_SHARE * f1:
            warnings.append(
                f"the run frequency {f_run_max:.4g} Hz is above {INERTIA_SHARE:g} of the "
                f"specimen's estimated first axial resonance ({f1:.4g} Hz): inertia enters "
                "|E*| and the phase angle; lower run_frequency_hz or rate_speedup")
        if s.glue_mode_hz is not None and f_run_max > INERTIA_SHARE * s.glue_mode_hz:
            warnings.append(
                f"the run frequency {f_run_max:.4g} Hz is above {INERTIA_SHARE:g} of the lowest "
                f"mode of a stone on the platens' glue ({s.glue_mode_hz:.4g} Hz, a lower bound): "
                "the platen's own response may enter; raise platen_glue_scale or lower "
                "run_frequency_hz")
        for w in warnings:
            log.warning(w)
        ctx = dict(s.context)
        ctx.update({"contact_lines": blocks[0]["contact_lines"],
                    "bond_coeff_lines": blocks[0]["bond_coeff_lines"], "blocks": blocks,
                    "curve_file": CURVE, "stress_max_Pa": seat + max(amps),
                    "guard_every": min(b["print_every"] for b in blocks),
                    "work_scale_J": (seat + max(amps)) * s.area_m2 * s.gauge_m})
        deck = render("dynamic_modulus.lmp.j2", ctx)
        keep = ("frequency_hz", "speedup", "run_frequency_hz", "amplitude_Pa",
                "modulus_estimate_Pa", "start_step", "steps", "print_every", "ramp_run_s")
        derived = {"specimen": s.meta, "setup": setup_values(s), "seating_stress_Pa": seat,
                   "blocks": [{k: b[k] for k in keep} for b in blocks], "steps": start,
                   "timestep_used_s": dt, "warnings": warnings}
        return Prepared(deck=deck, timestep=s.timestep, files={**s.spec.files()},
                        derived=derived)

    def analyze(self, run_dir: Path, results: Results, prepared: Prepared,
                params: AnyParams) -> Outcome:
        p = params
        assert isinstance(p, DynamicModulusParams)
        d = prepared.derived
        data = read_cycles(run_dir / CURVE)
        rows = []
        warnings = list(d["warnings"])
        for k, b in enumerate(d["blocks"]):
            blk = data[data[:, 0] == k]
            f_run = b["run_frequency_hz"]
            tau_end = b["steps"] * d["timestep_used_s"]
            win = blk[blk[:, 2] >= tau_end - p.fit_cycles / f_run - 1e-12]
            if len(win) < 8:
                raise InputError(f"{run_dir / CURVE} holds {len(win)} samples of the last "
                                 f"{p.fit_cycles} cycles at {b['frequency_hz']:g} Hz; the run "
                                 "stopped early.")
            w = 2.0 * math.pi * f_run
            sig = fit_sinusoid(win[:, 2], win[:, 3], w)
            eps = fit_sinusoid(win[:, 2], win[:, 4], w)
            gauge = fit_sinusoid(win[:, 2], win[:, 6], w)
            phase = math.degrees(sig.phase_rad - eps.phase_rad)
            phase = (phase + 180.0) % 360.0 - 180.0
            phase_gauge = math.degrees(sig.phase_rad - gauge.phase_rad)
            phase_gauge = (phase_gauge + 180.0) % 360.0 - 180.0
            row = {"frequency_hz": b["frequency_hz"], "speedup": b["speedup"],
                   "run_frequency_hz": f_run,
                   "dynamic_modulus_Pa": sig.amplitude / eps.amplitude,
                   "phase_angle_deg": phase, "stress_amplitude_Pa": sig.amplitude,
                   "strain_amplitude": eps.amplitude,
                   "strain_fit_rms_rel": eps.rms_residual / eps.amplitude,
                   "dynamic_modulus_gauge_Pa": sig.amplitude / gauge.amplitude,
                   "phase_angle_gauge_deg": phase_gauge,
                   "gauge_strain_amplitude": gauge.amplitude,
                   "modulus_estimate_Pa": b["modulus_estimate_Pa"],
                   "cycles_fitted": p.fit_cycles, "cycles_discarded": p.cycles - p.fit_cycles,
                   "samples_fitted": eps.samples}
            if not STRAIN_BAND[0] <= eps.amplitude <= STRAIN_BAND[1]:
                warnings.append(f"at {b['frequency_hz']:g} Hz the strain amplitude "
                                f"{eps.amplitude * 1e6:.1f} microstrain is outside "
                                f"{STRAIN_BAND[0] * 1e6:g}-{STRAIN_BAND[1] * 1e6:g}: the elastic "
                                "estimate is off for this specimen; set stress_amplitude_Pa")
            if row["strain_fit_rms_rel"] > FIT_RESIDUAL_MAX:
                warnings.append(f"at {b['frequency_hz']:g} Hz the strain is not sinusoidal (fit "
                                f"residual {row['strain_fit_rms_rel']:.1%} of its amplitude, "
                                f"over {FIT_RESIDUAL_MAX:.0%}): the specimen is stiffer in "
                                "compression than in tension (its stones' contacts open); load "
                                "in compression only, seating_fraction = 1")
            rows.append(row)
        res: dict[str, Any] = {
            "frequencies": rows, "seating_stress_Pa": d["seating_stress_Pa"],
            "cycles": p.cycles, "fit_cycles": p.fit_cycles,
            "broken_bonds_final": int(data[-1, 5]) if len(data) else 0,
            "time_scaling": {"rule": ("per frequency: S_f = run_frequency_hz / f"
                                      if p.rate_speedup == 0 else "common: rate_speedup"),
                             "speedups": [b["speedup"] for b in d["blocks"]],
                             "run_frequency_hz": [b["run_frequency_hz"] for b in d["blocks"]]},
            "steps": d["steps"], **d["setup"]}
        if warnings:
            res["warning"] = "; ".join(warnings)
            for w_ in warnings[len(d["warnings"]):]:
                log.warning(w_)
        csv = ["frequency_hz,dynamic_modulus_Pa,phase_angle_deg,stress_amplitude_Pa,"
               "strain_amplitude,speedup,run_frequency_hz,dynamic_modulus_gauge_Pa,"
               "phase_angle_gauge_deg"]
        csv += [f"{r['frequency_hz']:.6g},{r['dynamic_modulus_Pa']:.10g},"
                f"{r['phase_angle_deg']:.8g},{r['stress_amplitude_Pa']:.10g},"
                f"{r['strain_amplitude']:.10g},{r['speedup']:.8g},{r['run_frequency_hz']:.8g},"
                f"{r['dynamic_modulus_gauge_Pa']:.10g},{r['phase_angle_gauge_deg']:.8g}"
                for r in rows]
        return Outcome(res, files={"dynamic_modulus.csv": "\n".join(csv) + "\n"},
                       figures={"dynamic_modulus.png": modulus_figure(rows)})


def read_cycles(path: Path) -> np.ndarray:
    """The sweep's samples: columns block, step, tau (s), stress (Pa), strain (the platens'),
    broken bonds, strain between the gauge points."""
    if not path.is_file():
        return np.zeros((0, 7))
    return np.loadtxt(path, comments="#", ndmin=2).reshape(-1, 7)


def modulus_figure(rows: list[dict[str, Any]]) -> Any:
    """|E*| and the phase angle against frequency (log axis)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = [r["frequency_hz"] for r in rows]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogx(f, [r["dynamic_modulus_Pa"] / 1e6 for r in rows], "ko-", label="|E*|")
    ax.set_xlabel("frequency (Hz, lab)")
    ax.set_ylabel("|E*| (MPa)")
    ax2 = ax.twinx()
    ax2.semilogx(f, [r["phase_angle_deg"] for r in rows], "bs--", label="phase angle")
    ax2.set_ylabel("phase angle (deg)", color="b")
    fig.legend(loc="upper center", fontsize=8, ncol=2)
    fig.tight_layout()
    return fig
