"""Speed of the shape pipeline: one photo with 200 particles -> bench/shape.json.

    python bench/bench_shape.py
"""

from __future__ import annotations

import json
import os
import platform
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from lmpdem.shape.batch import AnalysisParams, PhotoJob, analyze_image
from lmpdem.shape.synth import grid_photo


def main() -> None:
    cv2.setNumThreads(1)  # one core
    rng = np.random.default_rng(0)
    img, truth = grid_photo(200, rng, size_px=150, noise_sigma=5.0)
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "p200.png"
        cv2.imwrite(str(p), img)
        job = PhotoJob(p, p.name, 9.5, 13.2)
        params = AnalysisParams(pixel_size_mm=0.05)
        analyze_image(job, params)  # warm-up
        times = []
        for _ in range(3):
            t = time.perf_counter()
            res = analyze_image(job, params)
            times.append(time.perf_counter() - t)
    best = min(times)
    n = len(res.rows)
    doc = {
        "photo_px": list(img.shape), "particles": n, "particle_size_px": 150,
        "seconds_best_of_3": best, "seconds_all": times, "particles_per_second": n / best,
        "opencv_threads": 1, "cpu": platform.processor() or platform.machine(),
        "cpus_on_machine": os.cpu_count(), "note": "read + segment + polygon fit + indices",
    }
    out = Path(__file__).with_name("shape.json")
    out.write_text(json.dumps(doc, indent=2))
    print(f"{n} particles in {best:.3f} s: {n / best:.0f} particles per second -> {out}")


if __name__ == "__main__":
    main()
