"""Shared helpers of the benchmarks: machine description and JSON records."""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent


def machine() -> dict:
    """What ran the benchmark (the machine is shared and noisy: compare ratios, not rates)."""
    cpu = ""
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "machine": platform.machine(),
            "python": platform.python_version(), "platform": platform.platform(),
            "date": time.strftime("%Y-%m-%dT%H:%M:%S%z")}


def write_record(name: str, record: dict) -> Path:
    """Write ``bench/<name>.json`` with the machine description beside the figures."""
    path = BENCH / f"{name}.json"
    path.write_text(json.dumps({"machine": machine(), **record}, indent=2, sort_keys=True) + "\n")
    return path
