"""Studies over specimens (lmpdem.study.specimens): a specimen per setting and seed, a test on
each, statistics over seeds; the same study written as a batch job array."""

from __future__ import annotations

import json
import os
import subprocess

import pytest

from lmpdem import study
from lmpdem.errors import ConfigError, InputError
from lmpdem.study import specimens as ss

# a 30 mm AC-16 specimen builds in a few seconds; the test is cut at 0.4 % strain
SMALL = {"specimen_diameter_m": 0.03, "specimen_height_m": 0.03, "column_height_m": 0.075}
FAST = {"rate_speedup": 10000, "strain_max": 0.004}


@pytest.mark.parametrize("vary, spec, test, match", [
    (["no_such=1,2"], {}, {}, "not a parameter of scene 'specimen'"),
    (["gradation=AC-16"], {}, {"specimen": "x"}, "set by the study"),
    (["gradation=AC-16"], {}, {"rate_speedup": 0}, r"rate_speedup = 0 .* \[1, 1e\+07\]"),
    (["gradation=AC-16"], {}, {"no_such": 1}, "not a parameter of scene 'uniaxial'"),
])
def test_bad_settings_stop_before_any_folder(tmp_path, vary, spec, test, match):
    with pytest.raises((ConfigError, InputError), match=match):
        ss.run([study.parse_ladder(v, "--vary", min_values=1) for v in vary], 2, spec,
               "uniaxial", test, out=tmp_path / "s")
    assert not (tmp_path / "s").exists()


@pytest.mark.engine
def test_runs_builds_tests_and_summarises(tmp_path):
    vary = [study.parse_ladder("gradation=AC-16", "--vary", min_values=1)]
    # FAST tests stop at their strain cap before the post-peak drop: counted only when asked
    st = ss.run(vary, 2, SMALL, "uniaxial", FAST, out=tmp_path / "s", progress=False,
                include_unfinished=True)
    assert [p.name for p in st.points] == ["gradation-AC-16_seed-1", "gradation-AC-16_seed-2"]
    for p in st.points:
        assert p.status == "complete", p.error
        spec = json.loads((tmp_path / "s" / p.name / "specimen" / "result.json").read_text())
        assert spec["values"]["gradation_check"]["gradation"] == "AC-16"
        man = json.loads((tmp_path / "s" / p.name / "uniaxial" / "manifest.json").read_text())
        assert man["parameters"]["rate_speedup"] == 10000
        assert man["parameters"]["specimen"].endswith(f"{p.name}/specimen")
        # the test carries the specimen's stones at the faces, and names them in its warning
        faces = spec["values"]["fill"]["end_faces"]
        assert p.values["specimen_end_faces"] == faces
        assert (f"{faces['top']['clumps']} stones flush with the top face and "
                f"{faces['bottom']['clumps']} with the bottom one") in p.values["warning"]
    peaks = [p.values["peak_stress_Pa"] for p in st.points]
    assert peaks[0] != peaks[1] and min(peaks) > 0  # two seeds, two different specimens
    g = st.groups[0]["stats"]["peak_stress_Pa"]
    assert g["n"] == 2 and g["mean"] == pytest.approx(sum(peaks) / 2) and g["ci95"] > 0
    assert st.groups[0]["unfinished_seeds"] == [1, 2]
    # read back: the same numbers, nothing rerun; by default the capped tests are left out
    again = ss.run(vary, 2, SMALL, "uniaxial", FAST, out=tmp_path / "s", summarize_only=True)
    assert [p.values["peak_stress_Pa"] for p in again.points] == peaks
    left = again.groups[0]
    assert left["in_statistics"] == 0 and "peak_stress_Pa" not in left["stats"]
    assert "2 at strain cap" in study.sweep_table(again, ["peak_stress_Pa"])
    paths = study.write_sweep(again, tmp_path / "s", metrics=["peak_stress_Pa"])
    assert paths["png"].stat().st_size > 0 and "gradation" in paths["csv"].read_text()


def test_write_jobs_is_a_job_array_that_builds_then_tests(tmp_path):
    from lmpdem import hpc

    vary = [study.parse_ladder("pgf_xc=5,7", "--vary")]
    job = hpc.JobSpec.from_mapping({"scheduler": "slurm", "ntasks": 4, "walltime": "02:00:00"})
    script = ss.write_jobs(vary, 2, {"gradation": "AC-16", **SMALL}, "uniaxial",
                           {"rate_speedup": 3000}, job, out=tmp_path / "s")
    text = script.read_text()
    assert "#SBATCH --array=0-3" in text
    assert text.count("/specimen") == 4  # one specimen folder per point
    assert "deck uniaxial" in text and "--set rate_speedup=3000" in text
    assert 'execute "$TEST_DIR" --np 4 --launcher srun' in text
    for name in ("pgf_xc-5_seed-1", "pgf_xc-7_seed-2"):
        man = json.loads((tmp_path / "s" / name / "specimen" / "manifest.json").read_text())
        assert man["status"] == "incomplete" and man["parameters"]["pgf_xc"] in (5, 7)
    assert subprocess.run(["bash", "-n", str(script)]).returncode == 0


def test_a_killed_test_with_the_same_parameters_is_resumed_not_rerun(tmp_path, monkeypatch):
    """study specimens: an interrupted test folder (its process gone) of the same parameters is
    handed to runner.resume; other parameters, a live or complete folder, or a folder without
    a usable restart are run afresh (the caller's False)."""
    import socket

    from lmpdem import runner
    from lmpdem.errors import RunFolderError
    from lmpdem.study.points import resume_interrupted

    tdir = tmp_path / "uniaxial"
    tdir.mkdir()
    params = {"rate_speedup": 1000, "specimen": str(tmp_path / "specimen")}

    def manifest(status, pid=2**22 + 12345, **par):
        (tdir / "manifest.json").write_text(json.dumps({
            "status": status, "parameters": {**params, **par, "strain_max": 0.015},
            "process": {"pid": pid, "host": socket.gethostname()}}))

    calls = []
    monkeypatch.setattr(runner, "resume", lambda d, **kw: calls.append(d))
    assert not resume_interrupted(tmp_path / "none", params, 1, False)  # no folder
    manifest("running")  # its pid is not alive: interrupted
    assert resume_interrupted(tdir, params, 1, False) and calls == [tdir]
    manifest("running", rate_speedup=3000)  # another setting: rerun
    assert not resume_interrupted(tdir, params, 1, False) and len(calls) == 1
    manifest("complete")
    assert not resume_interrupted(tdir, params, 1, False)
    manifest("running", pid=os.getppid())  # still running (a live process)
    assert not resume_interrupted(tdir, params, 1, False)

    def no_restart(d, **kw):
        raise RunFolderError("no usable restart")

    monkeypatch.setattr(runner, "resume", no_restart)
    manifest("running")
    assert not resume_interrupted(tdir, params, 1, False)
