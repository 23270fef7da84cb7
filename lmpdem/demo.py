"""``lmpdem demo``: the whole pipeline on built-in data, the main job of ``make demo``.

    statistics (the method's published PGF/SAR fits, or ``--stats FILE`` from
    ``lmpdem shape analyze``) -> clumps -> graded specimen -> uniaxial compression to 80 %
    post-peak at the scene's default time scaling -> the same test at cheaper loading-rate
    speed-ups, and twice more at the default with the time step factor x (1 +/- 1e-5) (the
    noise floor of this chaotic test) -> stress-strain PNG, peak stress, and the
    error-against-run-time table (each deviation against the noise floor, the zero-rate
    limit) and figure.

Pure Python over :func:`lmpdem.runner.run` and :func:`lmpdem.study.errortime`; every step is
a normal run folder under ``OUT`` (``OUT/specimen``, ``OUT/uniaxial/<point>``), and the summary
goes to ``OUT/demo.json`` and ``OUT/demo.txt``. The demo replaces its own previous folders.

Sizes (the method's specimen is ``full``):

* ``small`` (default): AC-16, 50 mm x 50 mm, about 10-15 minutes on 2 cores (the two noise
  runs cost as much as the default test each, about as much as the whole ladder). AC-20 is not the
  small default because its 26.5 mm stones jam a 50 mm specimen between the platens (measured:
  peak 43 and 113 MPa at the 5 % strain cap, bench/strength_study.json, D/d_max = 1.9).
* ``full``: AC-20, 100 mm x 100 mm, the scene defaults; about 2-3 hours on one core.
"""

from __future__ import annotations

import json
import logging
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import InputError
from .runfolder import write_atomic

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class DemoSize:
    """One demo size: the specimen's parameters and the rate ladder of the uniaxial test."""

    name: str
    specimen: dict[str, Any]
    ladder: tuple[float, ...]
    why: str


SIZES = {
    "small": DemoSize(
        "small",
        {"gradation": "AC-16", "specimen_diameter_m": 0.05, "specimen_height_m": 0.05,
         "column_height_m": 0.125},
        (300.0, 1000.0, 3000.0),
        "AC-16 in a 50 mm x 50 mm specimen so the demo runs in minutes; AC-20's 26.5 mm stones "
        "jam a 50 mm specimen (D/d_max 1.9). The method's AC-20 100 mm specimen: --size full.",
    ),
    "full": DemoSize(
        "full", {"gradation": "AC-20"}, (300.0, 1000.0, 3000.0),
        "the method's AC-20 specimen, 100 mm x 100 mm, at the scene defaults.",
    ),
}
METRICS = ("peak_stress_Pa", "strain_at_peak", "initial_modulus_Pa")
NOISE_RUNS = 2  # runs of the reference with the time step factor x (1 + k 1e-5), k = +1, -1


def check(size: str, stats: str | Path | None) -> DemoSize:
    """Everything the demo can check before any run: the size and the statistics file.

    >>> check("huge", None)
    Traceback (most recent call last):
    ...
    lmpdem.errors.InputError: demo size 'huge' is not one of: small, full.
    """
    if size not in SIZES:
        raise InputError(f"demo size {size!r} is not one of: {', '.join(SIZES)}.")
    if stats is not None:
        from .shape.stats import load_statistics

        load_statistics(stats)  # raises InputError naming the file and what is wrong
    return SIZES[size]


def _statistics(out: Path, stats: str | Path | None) -> tuple[Path, str]:
    """Write the statistics the specimen uses to ``out/statistics.json``; return path, source."""
    from .shape.stats import load_statistics, published_statistics

    table = published_statistics() if stats is None else load_statistics(stats)
    rows = [s.to_dict() for s in table.values()]
    path = out / "statistics.json"
    write_atomic(path, json.dumps(rows, indent=2) + "\n")
    source = "the method's published fits (Tables 1-2)" if stats is None else str(stats)
    return path, source


def run_demo(out: str | Path = "runs/demo", *, size: str = "small",
             stats: str | Path | None = None, np: int = 1,
             progress: bool | None = None) -> dict[str, Any]:
    """Run the demo into ``out``; return (and write) its summary."""
    from . import runner, study

    spec = check(size, stats)
    out = Path(out)
    specimen_params = {**spec.specimen}
    if stats is not None:
        specimen_params["shape_statistics"] = str(Path(stats).resolve())
    log.info("demo (%s): specimen %s", size, specimen_params)
    # the specimen scene checks everything (the fits' ranges too) before its folder is made,
    # so a bad statistics file leaves nothing behind; the demo's own files come after it
    sp = runner.run("specimen", specimen_params, out=out / "specimen", np=np, overwrite=True,
                    progress=progress)
    stats_path, stats_source = _statistics(out, stats)
    # the study folder is the demo's own: its points are rerun each time, never read back
    udir = out / "uniaxial"
    if udir.exists():
        shutil.rmtree(udir)
    st = study.errortime("uniaxial", [study.Ladder("rate_speedup", spec.ladder)],
                         {"specimen": str(sp.run_dir)}, out=udir, metrics=METRICS,
                         np=np, noise_runs=NOISE_RUNS, reuse=False, verify=False,
                         progress=progress)
    files = study.write_errortime(st, udir)
    main = st.ladder_points("rate_speedup")[0]  # the scene default (first value)
    summary = {
        "size": size, "why": spec.why, "statistics": stats_source,
        "statistics_file": str(stats_path), "specimen": str(sp.run_dir),
        "specimen_values": _specimen_values(sp.values),
        "main_test": str(udir / main.name), "main_status": main.status,
        "main_values": {k: main.values.get(k) for k in
                        (*METRICS, "broken_bonds_at_peak", "post_peak_reached", "inertial_number",
                         "quasi_static", "time_scaling", "steps", "n_atoms")},
        "noise_floor": _noise_summary(st),
        "errortime": st.to_dict(), "errortime_files": {k: str(v) for k, v in files.items()},
        "errortime_table": study.errortime_table(st),
    }
    write_atomic(out / "demo.json", json.dumps(summary, indent=2, default=str) + "\n")
    text = summary_text(summary)
    write_atomic(out / "demo.txt", text + "\n")
    return summary


def _noise_summary(st: Any) -> dict[str, Any]:
    """The noise floor of the rate ladder's reference: per metric, and its runs' folders."""
    nf = st.noise.get("rate_speedup")
    if nf is None:
        return {}
    return {"reference": nf.reference, "runs": [p.name for p in nf.runs],
            "complete": len(nf.deviations), "floor": nf.floor, "std": nf.std}


def _specimen_values(v: dict[str, Any]) -> dict[str, Any]:
    g, f = v.get("gradation_check") or {}, v.get("fill") or {}
    return {"clumps": v.get("clumps"), "gradation R^2": g.get("r2"),
            "all sieves in band": g.get("all_in_band"), "spheres": f.get("spheres"),
            "bonds": f.get("bonds"), "void fraction": f.get("void_fraction"),
            "compaction settled": v.get("settled")}


def summary_text(s: dict[str, Any]) -> str:
    """The demo's printed summary."""
    v = s["main_values"]

    def mpa(x: Any) -> str:
        return "-" if x is None else f"{x / 1e6:.3f} MPa"

    ts = v.get("time_scaling") or {}

    def g(x: Any) -> str:
        return "-" if x is None else (f"{x:.3g}" if isinstance(x, float) else str(x))

    lines = [
        f"lmpdem demo ({s['size']}): {s['why']}",
        f"shape statistics: {s['statistics']} -> {s['statistics_file']}",
        f"specimen: {s['specimen']}  " + ", ".join(f"{k} {val:.4g}" if isinstance(val, float)
                                                  else f"{k} {val}"
                                                  for k, val in s["specimen_values"].items()),
        f"uniaxial test at the default time scaling: {s['main_test']} ({s['main_status']})",
        f"  peak stress {mpa(v.get('peak_stress_Pa'))} at strain "
        f"{(v.get('strain_at_peak') or 0) * 100:.3f} %, initial modulus "
        f"{mpa(v.get('initial_modulus_Pa'))}, broken bonds at peak {v.get('broken_bonds_at_peak')}",
        f"  80 % post-peak reached: {v.get('post_peak_reached')}; inertial number "
        f"{g(v.get('inertial_number'))} (quasi-static: {v.get('quasi_static')})",
        f"  time scaling: rate speed-up {g(ts.get('rate_speedup'))}, mass scale "
        f"{g(ts.get('mass_scale'))}, Burger's viscosities x {g(ts.get('viscosity_scale'))}, "
        f"strain rate {g(ts.get('strain_rate_1_s'))} 1/s",
        f"  stress-strain: {s['main_test']}/stress_strain.csv and .png",
        "error against run time of the loading-rate speed-up (reference: the most expensive;",
        "  /noise = |deviation| / noise floor, <= 1: indistinguishable from the reference):",
        s["errortime_table"],
        f"  figure: {s['errortime_files'].get('png')}",
    ]
    return "\n".join(lines)
