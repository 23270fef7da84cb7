"""The README's pipeline runs as written, each step feeding the next: its command lines are
read from the README and run in an empty folder, at smaller sizes (a table of substitutions,
every one of which must match, so a changed README line fails here instead of drifting)."""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parent.parent / "README.md"

#: README text -> what the test runs instead (smaller specimen, faster test; same commands)
SMALLER = {
    "shape synth runs/photos": "shape synth runs/photos --photos 1 --particles 9",
    "specimen_diameter_m=0.05": "specimen_diameter_m=0.03",
    "specimen_height_m=0.05": "specimen_height_m=0.03",
    "column_height_m=0.125": "column_height_m=0.075",
    "--set specimen=runs/s50": "--set specimen=runs/s50 --set rate_speedup=10000",
}


def pipeline_commands() -> list[str]:
    """The ``lmpdem`` lines of the README block marked ``# readme-pipeline``."""
    text = README.read_text()
    block = text.split("# readme-pipeline\n", 1)[1].split("```", 1)[0]
    joined = block.replace("\\\n", " ")
    return [ln.split("  #", 1)[0].strip() for ln in joined.splitlines()
            if ln.startswith(".venv/bin/lmpdem")]


def test_every_substitution_matches_a_readme_line():
    cmds = " ".join(pipeline_commands())
    for old in SMALLER:
        assert old in cmds, f"README no longer has {old!r}: update tests/test_readme.py"


@pytest.mark.engine
def test_readme_pipeline_runs_end_to_end(tmp_path):
    for cmd in pipeline_commands():
        for old, new in SMALLER.items():
            cmd = cmd.replace(old, new)
        args = shlex.split(cmd)
        r = subprocess.run([sys.executable, "-m", "lmpdem.cli", *args[1:]], cwd=tmp_path,
                           capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, f"{cmd}\n{r.stderr[-3000:]}"
    spec = json.loads((tmp_path / "runs/s50/manifest.json").read_text())
    assert spec["parameters"]["shape_statistics"] == "runs/stats.json"  # the step fed the next
    stats = json.loads((tmp_path / "runs/stats.json").read_text())
    assert len(stats["sieves"]) == 6  # every coarse sieve synthesised and analysed
    result = json.loads((tmp_path / "runs/u50/result.json").read_text())["values"]
    assert result["peak_stress_Pa"] > 0
