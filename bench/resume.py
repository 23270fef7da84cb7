"""Resume on a specimen with aggregates: the deviation a kill-and-resume causes, against the
spread that changes of no physical meaning cause (the time step x (1 +- k 1e-5)), and the cost
and neighbour builds per step of a resumed segment against the uninterrupted run's over the
same steps. Writes bench/resume.json.

    .venv/bin/python bench/resume.py [--work runs/bench_resume] [--perturbations 3] [--kills 2]

A granular test with rigid aggregates is chaotic: two runs whose time steps differ by 1e-5
reach peaks tens of per cent apart, so a resumed run can only be judged against that spread.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from lmpdem import runner
from lmpdem.logparse import parse_log

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import machine  # noqa: E402

OUT = Path(__file__).with_name("resume.json")
SPECIMEN = {"gradation": "AC-16", "specimen_diameter_m": 0.03, "specimen_height_m": 0.03,
            "column_height_m": 0.06, "hold_max_time_s": 0.01, "seed": 2}


def _writes(folder: Path) -> set[tuple[str, int]]:
    return {(f.name, f.stat().st_mtime_ns) for f in folder.glob("restart.*.bin")}


def killed_and_resumed(out: Path, params: dict, kills: int) -> runner.Result:
    """Run through the CLI, SIGKILL the process group after each new restart write (so between
    restarts), ``kills`` times, resuming after each; the last resume runs to the end."""
    sets = [x for k, v in params.items() for x in ("--set", f"{k}={v}")]
    args = ["run", "uniaxial", "--out", str(out), *sets, "--overwrite"]
    for _ in range(kills):
        proc = subprocess.Popen([sys.executable, "-m", "lmpdem.cli", *args],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)
        seen = _writes(out) if out.exists() else set()
        while proc.poll() is None and not (_writes(out) - seen if out.exists() else set()):
            time.sleep(0.05)
        time.sleep(0.3)
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        args = ["run", "uniaxial", "--out", str(out), "--resume"]
    subprocess.run([sys.executable, "-m", "lmpdem.cli", *args], check=True,
                   stdout=subprocess.DEVNULL)
    return runner.Result.load(out)


def per_step(log: Path, start: int, end: int) -> dict[str, float]:
    """CPU seconds and neighbour builds per step between two thermo steps of one log."""
    t = parse_log(log).thermo[0]
    i, j = int(np.nonzero(t["Step"] == start)[0][0]), int(np.nonzero(t["Step"] == end)[0][0])
    n = end - start
    return {"cpu_s_per_step": float(t["CPU"][j] - t["CPU"][i]) / n,
            "builds_per_step": float(t["Nbuild"][j] - t["Nbuild"][i]) / n}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", default="runs/bench_resume")
    ap.add_argument("--perturbations", type=int, default=3, help="k = 1..K, both signs")
    ap.add_argument("--kills", type=int, default=2)
    ap.add_argument("--json", default=str(OUT))
    args = ap.parse_args()
    work = Path(args.work)
    spec = runner.run("specimen", SPECIMEN, out=work / "specimen", overwrite=True, progress=False)
    params = {"specimen": str(spec.run_dir), "rate_speedup": 1000.0, "restart_every": 2000}
    ref = runner.run("uniaxial", params, out=work / "ref", overwrite=True, progress=False)
    dt = ref["timestep_s"]
    spread = []
    for k in range(1, args.perturbations + 1):
        for sign in (1, -1):
            f = 1 + sign * k * 1e-5
            r = runner.run("uniaxial", {**params, "timestep_s": dt * f},
                           out=work / f"dt_{f:.5f}", overwrite=True, progress=False)
            spread.append({"timestep_factor": f, "peak_stress_Pa": r["peak_stress_Pa"],
                           "strain_at_peak": r["strain_at_peak"]})
            print(f"dt x {f:.5f}: peak {r['peak_stress_Pa'] / 1e6:.3f} MPa", flush=True)
    resumed = killed_and_resumed(work / "killed", params, args.kills)
    last = resumed.manifest["resumed"][-1]
    start = int(last["step"])
    seg_log = resumed.run_dir / last["log"]
    end = int(min(parse_log(seg_log).thermo[0]["Step"][-1],
                  parse_log(ref.run_dir / "log.lammps").thermo[0]["Step"][-1]))
    end -= end % 1000
    start += (-start) % 1000
    cost = {"resumed_segment": per_step(seg_log, start, end),
            "uninterrupted": per_step(ref.run_dir / "log.lammps", start, end),
            "steps": [start, end]}
    peaks = np.array([s["peak_stress_Pa"] for s in spread] + [ref["peak_stress_Pa"]])
    dev = resumed["peak_stress_Pa"] / ref["peak_stress_Pa"] - 1
    record = {
        "what": __doc__.splitlines()[0], "machine": machine(),
        "date": time.strftime("%Y-%m-%d"),
        "specimen": SPECIMEN, "test": params, "n_atoms": ref["n_atoms"],
        "uninterrupted_peak_Pa": ref["peak_stress_Pa"],
        "resumed_peak_Pa": resumed["peak_stress_Pa"], "resumed_deviation": dev,
        "segments": [{"segment": e["segment"], "from_step": e["step"],
                      "restart": e["restart_file"]} for e in resumed.manifest["resumed"]],
        "perturbed_runs": spread,
        "perturbation_peak_spread": {"min_Pa": float(peaks.min()), "max_Pa": float(peaks.max()),
                                     "std_over_mean": float(peaks.std(ddof=1) / peaks.mean())},
        "resumed_within_spread": bool(peaks.min() <= resumed["peak_stress_Pa"] <= peaks.max()),
        "cost_per_step": cost,
        "cost_ratio_resumed_over_uninterrupted": cost["resumed_segment"]["cpu_s_per_step"]
        / cost["uninterrupted"]["cpu_s_per_step"],
        "builds_ratio_resumed_over_uninterrupted": cost["resumed_segment"]["builds_per_step"]
        / cost["uninterrupted"]["builds_per_step"],
    }
    Path(args.json).write_text(json.dumps(record, indent=1) + "\n")
    print(f"resumed peak {dev:+.1%} from the uninterrupted; time-step perturbations spread "
          f"{record['perturbation_peak_spread']['std_over_mean']:.1%} (std/mean), "
          f"range {peaks.min() / 1e6:.2f}-{peaks.max() / 1e6:.2f} MPa; within: "
          f"{record['resumed_within_spread']}; cost/step ratio "
          f"{record['cost_ratio_resumed_over_uninterrupted']:.3f}, builds/step ratio "
          f"{record['builds_ratio_resumed_over_uninterrupted']:.3f}")


if __name__ == "__main__":
    main()
