"""The method-size packing study's bookkeeping and rules (bench/packing_method.py), on made-up
records: the job list, the rate ladder's paired changes and its convergence rule at 10 /s and
at the slow protocol's rate, and the statements' verdicts. No engine: the records are built
here with known porosities, so every number below is computed by hand."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"


@pytest.fixture(scope="module")
def pm():
    sys.path.insert(0, str(BENCH))
    spec = importlib.util.spec_from_file_location("packing_method", BENCH / "packing_method.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    yield mod
    sys.path.remove(str(BENCH))


def _rec(pm, case, seed, rate, porosity, approach=None, gradation="AC-20", glob=None):
    scene = "biaxial" if case == "disk" or case.startswith("PGF") else "triaxial"
    return {"scene": scene, "case": case, "gradation": gradation, "seed": seed,
            "servo_strain_rate_per_s": rate, "approach_solid_fraction": approach,
            "status": "ok", "kind": pm.kind(scene, case), "porosity": porosity,
            "global_porosity": porosity + 0.05 if glob is None else glob,
            "coordination_number": 4.0, "inertial_number_loaded_max": 3e-4 * rate,
            "wall_s": 100.0, "steps": int(1e5 / rate), "n_bodies": 800, "n_spheres": 6400,
            "simulated_time_s": 0.04 * 10 / rate, "equilibrated": True}


def test_jobs_are_unique_and_the_slow_protocol_comes_before_the_other_gradations(pm):
    jobs = pm.jobs()
    keys = [pm.key(*j) for j in jobs]
    assert len(keys) == len(set(keys))

    def grid(scene, g):  # a slow grid's jobs: the slow rate at its scene's hand-over
        return [i for i, j in enumerate(jobs) if j[0] == scene and j[2] == g
                and j[4] == pm.SLOW_RATE and j[5] == pm.slow_approach(scene)]

    slow = grid("triaxial", "AC-20")
    # five seeds of spheres and every SAR at AC-20; seed by seed (a whole curve per seed)
    assert len(slow) == len(pm.SEEDS) * len(pm.SLOW_CASES)
    assert [jobs[i][3] for i in slow] == sorted(jobs[i][3] for i in slow)
    later = [i for i, j in enumerate(jobs) if j[1].startswith("SAR") and j[2] != "AC-20"
             and j[4] == pm.RATE]
    assert max(slow) < min(later)
    # the SAR 3.5 ladder's 1 /s run (approach to 0.3) is the slow grid's seed 1: one job
    assert keys.count(pm.key("triaxial", "SAR 3.5", "AC-20", 1, 1.0, 0.3)) == 1
    # the 0.3 /s rung only on SAR 1.5 and PGF 6, each with its ladder's approach
    assert {(j[1], j[5]) for j in jobs if j[4] == 0.3} == {("SAR 1.5", pm.APPROACH["SAR 1.5"]),
                                                          ("PGF 6", pm.APPROACH["PGF 6"])}
    # the 2D slow grid: five seeds of disks and every PGF at AC-20 with the 2D hand-over (PGF
    # 6's seeds 1-3 are its ladder's 1 /s runs); its first curve before PGF 6's 0.3 /s rung,
    # the other seeds after it (but those ladder runs), all before the 3D grid
    slow2 = grid("biaxial", "AC-20")
    ladder_03 = [i for i, j in enumerate(jobs) if j[1] == "PGF 6" and j[4] == 0.3]
    curve = [i for i in slow2 if jobs[i][3] == 1]
    rest = [i for i in slow2 if jobs[i][3] > 1 and not (jobs[i][1] == "PGF 6"
                                                        and jobs[i][3] <= 3)]
    assert {jobs[i][1] for i in curve} == set(pm.SLOW_CASES_2D)
    assert max(curve) < min(ladder_03) and max(ladder_03) < min(rest)
    assert len({keys[i] for i in slow2}) == len(pm.SEEDS) * len(pm.SLOW_CASES_2D)
    assert max(slow2) < min(slow)
    # then the other gradations: their 2D slow grids, the 10 /s grids, their 3D slow grids,
    # each a whole grid (five seeds, every case) at its scene's hand-over
    for g in ("AC-16", "AC-25"):
        g2, g3 = grid("biaxial", g), grid("triaxial", g)
        assert len(g2) == len(pm.SEEDS) * len(pm.SLOW_CASES_2D)
        assert len(g3) == len(pm.SEEDS) * len(pm.SLOW_CASES)
        assert max(slow) < min(g2) and max(g2) < min(later) and max(later) < min(g3)
    p = pm.job_params("SAR 1.5", "AC-20", 1, 0.3, 0.4)
    assert p["max_time_s"] == pytest.approx(pm.MAX_TIME_S * pm.RATE / 0.3)
    assert p["approach_strain_rate_per_s"] == pm.RATE and p["approach_solid_fraction"] == 0.4


def test_ladder_pairs_by_seed_and_judges_convergence_at_each_protocol_rate(pm):
    ap = pm.APPROACH["SAR 1.5"]
    recs = []
    at10 = {1: 0.36, 2: 0.37, 3: 0.35, 4: 0.365, 5: 0.355}
    for s, v in at10.items():
        recs.append(_rec(pm, "SAR 1.5", s, 10.0, v))
    # 1 /s with the ladder's approach: 0.02 below each seed; 0.3 /s: a further 0.001
    for s in (1, 2, 3):
        recs.append(_rec(pm, "SAR 1.5", s, 1.0, at10[s] - 0.02, ap))
        recs.append(_rec(pm, "SAR 1.5", s, 0.3, at10[s] - 0.021, ap))
    # the slow protocol's five seeds of SAR 1.5, spread 0.30-0.34
    for s, v in {1: 0.30, 2: 0.31, 3: 0.32, 4: 0.33, 5: 0.34}.items():
        recs.append(_rec(pm, "SAR 1.5", s, pm.SLOW_RATE, v, pm.SLOW_APPROACH))
    summary = pm.summarize({"records": {}}, recs)
    e = summary["rate_ladder"][f"triaxial SAR 1.5 AC-20 (approach 10 /s to {ap:g})"]
    assert e["seeds"] == [1, 2, 3] and e["complete"]
    assert e["change_from_rate_used"]["1"]["changes"] == pytest.approx([-0.02] * 3)
    assert e["change_from_rate_used"]["0.3"]["mean_change"] == pytest.approx(-0.021)
    # 0.021 is far beyond the five seeds' CI at 10 /s (2.776 x 0.0079 / sqrt 5 = 0.0098)
    assert e["seeds_ci95_at_rate"] == pytest.approx(2.776 * 0.0079057 / 5**0.5, rel=1e-4)
    assert not e["converged_within_ci"]
    # from 1 /s to 0.3 /s: -0.001, within the slow protocol's CI (2.776 x 0.0158 / sqrt 5)
    assert e["change_from_slow_rate"]["0.3"]["mean_change"] == pytest.approx(-0.001)
    assert e["seeds_ci95_at_slow_rate"] == pytest.approx(2.776 * 0.0158114 / 5**0.5, rel=1e-4)
    assert e["converged_at_slow_rate"]
    slow = summary["slow_protocol"]["by_gradation"]["AC-20"]["SAR 1.5"]["porosity"]
    assert slow["mean"] == pytest.approx(0.32) and slow["n"] == 5
    # the 10 /s table keeps the plain runs only
    assert summary["by_gradation"]["AC-20"]["SAR 1.5"]["porosity"]["n"] == 5
    # a rung of 0.3 /s that moves by more than the slow CI is not converged
    for r in recs:
        if r["servo_strain_rate_per_s"] == 0.3:
            r["porosity"] -= 0.03
    e = pm.summarize({"records": {}}, recs)["rate_ladder"][
        f"triaxial SAR 1.5 AC-20 (approach 10 /s to {ap:g})"]
    assert e["change_from_slow_rate"]["0.3"]["mean_change"] == pytest.approx(-0.031)
    assert not e["converged_at_slow_rate"]


def test_statements_at_the_slow_protocol_get_their_own_verdicts(pm):
    recs = []
    for s in pm.SEEDS:
        jitter = 0.002 * (s - 3)
        recs.append(_rec(pm, "sphere", s, pm.SLOW_RATE, 0.33 + jitter, pm.SLOW_APPROACH))
        for x in pm.SARS:  # rising by 0.03 per unit SAR at the slow protocol
            recs.append(_rec(pm, f"SAR {x:g}", s, pm.SLOW_RATE, 0.30 + 0.03 * x + jitter,
                             pm.SLOW_APPROACH))
            recs.append(_rec(pm, f"SAR {x:g}", s, pm.RATE, 0.40 + jitter))  # flat at 10 /s
    summary = pm.summarize({"records": {}}, recs)
    slow = summary["slow_protocol"]["trends"]["AC-20"]
    assert slow["porosity_rises_with_SAR"]["verdict"] == pm.REPRODUCED
    assert slow["porosity_rises_with_SAR"]["fit_over_runs"]["slope"] == pytest.approx(0.03)
    assert slow["spheres_vs_ellipsoids"]["verdict"] == pm.REPRODUCED
    assert slow["porosity_rises_with_SAR"]["ladder_converged_at_rate"] is None  # no ladder
    fast = summary["trends"]["AC-20"]["porosity_rises_with_SAR"]
    assert fast["verdict"] == pm.NOT_RESOLVED and fast["fit_over_runs"]["slope"] == \
        pytest.approx(0.0, abs=1e-12)
    table = pm.markdown(summary, recs)
    assert "Slow protocol (1 /s, approach 10 /s to 0.3 in 3D, 0.5 in 2D):" in table
    assert "| AC-20 | SAR 2 | 5 | 0.3600 +- " in table  # all equilibrated, none halved
    recs[1] = {**recs[1], "step_halvings": 1, "equilibrated": False}  # SAR 1.5 seed 1
    table = pm.markdown(pm.summarize({"records": {}}, recs), recs)
    assert ("| AC-20 | SAR 1.5 | 5 (not all equilibrated) (seed 1 at a halved step) | "
            in table), table
    assert "| AC-20 | porosity_rises_with_SAR | reproduced | slope +0.0300" in table


def test_cost_of_a_case_not_yet_run_scales_its_protocols_runs_by_cpu_time(pm):
    def rec(case, rate, approach, cpu=None, wall=100.0):
        r = _rec(pm, case, 1, rate, 0.35, approach)
        r["wall_s"] = wall
        if cpu is not None:
            r["cpu_s"] = cpu
        return r

    recs = [rec("SAR 1.5", 10.0, None, cpu=100.0), rec("SAR 3.5", 10.0, None, cpu=300.0),
            # a run without a CPU time, on a loaded machine: 10x its cost, left out of the mean
            rec("SAR 2.5", 10.0, None, cpu=None, wall=2000.0),
            rec("SAR 2.5", 10.0, None, cpu=200.0, wall=210.0),
            rec("SAR 1.5", 1.0, pm.SLOW_APPROACH, cpu=1200.0),
            rec("SAR 3.5", 1.0, pm.SLOW_APPROACH, cpu=2000.0),
            rec("SAR 1.5", 1.0, None, cpu=9000.0)]  # another protocol at the same rate
    data = {"records": {str(i): r for i, r in enumerate(recs)}}
    job = ("triaxial", "SAR 2.5", "AC-20", 2, 1.0, pm.SLOW_APPROACH)
    # (1200 + 2000) / 2 x 200 / ((100 + 300) / 2)
    assert pm.cost_s(data, job) == pytest.approx(1600.0)
    assert pm.cost_s(data, ("triaxial", "SAR 1.5", "AC-20", 2, 1.0, pm.SLOW_APPROACH)) == 1200.0
    # no run of the kind under that protocol: unknown, not the other protocol's cost
    assert pm.cost_s(data, ("triaxial", "SAR 2.5", "AC-20", 2, 1.0, 0.4)) is None
    # a case already run: the same mean as the factor's, the loaded wall time left out ...
    at_used = ("triaxial", "SAR 2.5", "AC-20", 2, 10.0, None)
    assert pm.cost_s(data, at_used) == pytest.approx(200.0)
    assert not pm.cost_from_wall(data, at_used)
    # ... but a deadline needs the wall times of all of them
    assert pm.cost_s(data, at_used, wall=True) == pytest.approx((2000.0 + 210.0) / 2)
    # a basis with no CPU time at all rests on wall times
    walled = {"records": {"w": rec("SAR 2", 10.0, None, cpu=None, wall=500.0)}}
    job2 = ("triaxial", "SAR 2", "AC-20", 2, 10.0, None)
    assert pm.cost_s(walled, job2) == 500.0 and pm.cost_from_wall(walled, job2)


def test_deadline_takes_a_job_at_the_recent_pace_when_that_is_slower_than_measured(pm):
    now = 1e9
    job = ("triaxial", "SAR 3.5", "AC-20", 2, pm.SLOW_RATE, pm.SLOW_APPROACH)

    def rec(case, seed, wall, ago=None):
        r = _rec(pm, case, seed, pm.SLOW_RATE, 0.35, pm.SLOW_APPROACH)
        r["wall_s"] = wall  # 6400 spheres x 100,000 steps = 6.4e8 sphere-steps
        if ago is not None:
            r["finished_unix_s"] = now - ago
        return r

    data = {"records": {"a": rec("SAR 3.5", 1, 1000.0)}}
    # no run has finished lately: the measured wall time, no pace
    assert pm.recent_pace(data, now, "3D ellipsoid clumps") is None
    assert pm.deadline_wall_s(data, job, now) == (1000.0, None)
    # the two runs finished last (3,000 s and 1,000 s: 1.28e9 sphere-steps in 4,000 s) set the
    # pace; one finished before them and one 7 h ago (both fast) do not count
    data["records"].update(b=rec("SAR 1.5", 1, 100.0, ago=300.0),
                           c=rec("SAR 1.5", 2, 3000.0, ago=200.0),
                           d=rec("SAR 1.5", 3, 1000.0, ago=100.0),
                           e=rec("SAR 2", 1, 10.0, ago=7 * 3600.0))
    assert pm.recent_pace(data, now, "3D ellipsoid clumps") == pytest.approx(1.28e9 / 4000.0)
    # the SAR 3.5 run's 6.4e8 sphere-steps at 3.2e5 /s: 2,000 s, slower than its 1,000 s
    wall, pace = pm.deadline_wall_s(data, job, now)
    assert wall == pytest.approx(2000.0) and pace == pytest.approx(3.2e5)
    # a faster pace now does not shorten the measured wall time
    data["records"]["c"]["wall_s"] = data["records"]["d"]["wall_s"] = 10.0
    assert pm.deadline_wall_s(data, job, now)[0] == 1000.0
    # a case never run: unknown
    assert pm.deadline_wall_s(data, ("triaxial", "SAR 2.5", "AC-20", 2, 0.3, 0.3), now) is None


def test_short_runs_of_another_kind_do_not_slow_the_reckoning_of_a_job(pm):
    """Two 47-disk runs (set-up bound: a fifth of a polygon run's pace) finished last must not
    make a polygon job look five times its cost; the polygon runs' own pace counts."""
    now = 1e9
    job = ("biaxial", "PGF 8", "AC-25", 3, pm.SLOW_RATE, pm.slow_approach("biaxial"))

    def rec(case, seed, n_spheres, steps, wall, ago):
        r = _rec(pm, case, seed, pm.SLOW_RATE, 0.18, job[5], gradation="AC-25")
        r.update(n_spheres=n_spheres, steps=steps, wall_s=wall, finished_unix_s=now - ago)
        return r

    # the polygon runs: 1,000 spheres x 500,000 steps in 200 s and 250 s (2.5 M and 2.0 M /s)
    data = {"records": {"p1": rec("PGF 8", 1, 1000, 500_000, 200.0, ago=900.0),
                        "p2": rec("PGF 6", 1, 1000, 500_000, 250.0, ago=600.0)}}
    wall, pace = pm.deadline_wall_s(data, job, now)
    assert pace == pytest.approx(1e9 / 450.0)
    assert wall == pytest.approx(225.0)  # PGF 8's 5e8 sphere-steps at that pace: 225 s > 200 s
    # two disk runs finish after them: 47 spheres x 250,000 steps in 25 s (0.47 M /s)
    data["records"].update(d1=rec("disk", 1, 47, 250_000, 25.0, ago=300.0),
                           d2=rec("disk", 2, 47, 250_000, 25.0, ago=100.0))
    assert pm.recent_pace(data, now, "2D disks") == pytest.approx(47 * 250_000 / 25.0)
    assert pm.deadline_wall_s(data, job, now) == (pytest.approx(225.0),
                                                  pytest.approx(1e9 / 450.0))
    # with no polygon run lately, the measured wall time, no pace (not the disks')
    for k in ("p1", "p2"):
        data["records"][k]["finished_unix_s"] = now - 7 * 3600.0
    assert pm.deadline_wall_s(data, job, now) == (200.0, None)


def test_a_deadline_earlier_in_the_day_than_now_is_tomorrows_and_a_bad_one_is_refused(pm):
    import time
    evening = time.mktime((2026, 12, 31, 22, 50, 0, 0, 0, -1))
    later = pm.deadline_unix("23:30", evening)
    assert later - evening == pytest.approx(40 * 60)
    past_midnight = pm.deadline_unix("01:25", evening)  # the next 01:25: New Year's day
    assert past_midnight - evening == pytest.approx((2 * 60 + 35) * 60, abs=3600)  # DST aside
    assert time.localtime(past_midnight)[:5] == (2027, 1, 1, 1, 25)
    for bad in ("25:00", "12:60", "noon", "1"):
        with pytest.raises(SystemExit, match="--deadline"):
            pm.deadline_unix(bad, evening)


def test_the_slow_protocol_takes_each_scene_at_its_own_hand_over(pm):
    recs = [_rec(pm, "PGF 6", s, pm.SLOW_RATE, 0.20 + 0.001 * s, pm.SLOW_APPROACH_2D)
            for s in pm.SEEDS]
    recs += [_rec(pm, "PGF 5", 1, pm.SLOW_RATE, 0.25, pm.SLOW_APPROACH)]  # the 3D hand-over
    recs += [_rec(pm, "sphere", 1, pm.SLOW_RATE, 0.33, pm.SLOW_APPROACH),
             _rec(pm, "sphere", 2, pm.SLOW_RATE, 0.34, pm.SLOW_APPROACH_2D)]
    slow = pm.summarize({"records": {}}, recs)["slow_protocol"]["by_gradation"]["AC-20"]
    assert slow["PGF 6"]["porosity"]["n"] == 5
    assert slow["PGF 6"]["porosity"]["mean"] == pytest.approx(0.203)
    assert "PGF 5" not in slow  # a 2D run at the 3D hand-over is not the protocol's
    assert slow["sphere"]["porosity"]["n"] == 1 and slow["sphere"]["seeds"] == [1]


class _FakeResult:
    """What ``finished_record`` reads of a :class:`lmpdem.runner.Result`."""

    def __init__(self, dt: float, stalled: bool):
        self.manifest = {"timestep": {"dt_s": dt}, "timings_s": {"lammps": 10.0}}
        self.values = {"porosity": 0.2, "global_area_fraction": 0.75, "equilibrated": not stalled,
                       "stalled": stalled, "pressure_error": 0.001,
                       "unbalanced_force_ratio": 0.55 if stalled else 0.005, "steps": 1000,
                       "n_bodies": 47, "n_spheres": 1000, "coordination_number": 3.0}


def _fake_runner(pm, monkeypatch, tmp_path, stalls_above: float, fails_at: float = 0.0):
    """``runner.run`` stand-in, with the study's run folders under ``tmp_path``: the step is
    the scene's 4e-7 s unless ``timestep_s`` is given; a run at a step above ``stalls_above``
    stalls, one at ``fails_at`` raises. Each run writes its step into its folder. Returns the
    list of the steps run."""
    from lmpdem import runner

    monkeypatch.setattr(pm, "RUNS", tmp_path / "runs")
    ran: list[float] = []

    def run(scene, params, out, overwrite):
        dt = params.get("timestep_s", 4e-7)
        ran.append(dt)
        out.mkdir(parents=True, exist_ok=True)
        (out / "step").write_text(repr(dt))
        if dt == fails_at:
            raise RuntimeError("LAMMPS failed")
        return _FakeResult(dt, stalled=dt > stalls_above)

    monkeypatch.setattr(runner, "run", run)
    return ran


JOB = ("biaxial", "PGF 8", "AC-25", 2, 1.0, 0.5)
STEPS = {("PGF 8", "AC-25"): 4e-7}  # the step the scene proposes, as stale_step caches it


def test_a_stalled_run_runs_again_at_half_its_step_and_keeps_the_stalled_one(
        pm, monkeypatch, tmp_path):
    ran = _fake_runner(pm, monkeypatch, tmp_path, stalls_above=3e-7)
    rec = pm.run_one(*JOB)
    assert ran == [4e-7, 2e-7]
    assert rec["equilibrated"] and not pm.stalled(rec)
    assert rec["timestep_s"] == 2e-7 and rec["step_halvings"] == 1
    assert [a["timestep_s"] for a in rec["attempts"]] == [4e-7]
    assert rec["attempts"][0]["unbalanced_force_ratio"] == 0.55
    # the stalled run's folder is kept aside, the record's own holds the last run
    assert Path(rec["attempts"][0]["run_dir"], "step").read_text() == "4e-07"
    assert Path(rec["run_dir"], "step").read_text() == "2e-07"
    assert rec["params"] == pm.job_params(*JOB[1:])  # the job's own: the record stands
    # the halved step is the record's step, not a stale one; without the halving it would be
    assert not pm.stale_step(rec, JOB, STEPS)
    assert pm.stale_step({**rec, "step_halvings": 0}, JOB, STEPS)


def test_a_run_that_stalls_at_every_step_stops_after_the_last_halving(pm, monkeypatch, tmp_path):
    ran = _fake_runner(pm, monkeypatch, tmp_path, stalls_above=0.0)
    rec = pm.run_one(*JOB)
    assert ran == [4e-7, 2e-7, 1e-7] and pm.MAX_HALVINGS == 2
    assert pm.stalled(rec) and not rec["equilibrated"] and rec["step_halvings"] == 2
    data = {"records": {pm.key(*JOB): rec}}
    assert pm._recorded(data, JOB, STEPS, retry_failed=True)  # it stands, flagged
    assert pm._stalled_before(data, JOB, STEPS) is None


def test_a_stall_near_the_deadline_is_left_to_go_on_from_later(pm, monkeypatch, tmp_path):
    ran = _fake_runner(pm, monkeypatch, tmp_path, stalls_above=3e-7)
    rec = pm.run_one(*JOB, may_go_on=lambda wall_s: False)  # no time left for a rerun
    assert ran == [4e-7] and pm.stalled(rec) and "attempts" not in rec
    data = {"records": {pm.key(*JOB): rec}}
    assert not pm._recorded(data, JOB, STEPS, retry_failed=False)  # the next lane goes on
    rec = pm.run_one(*JOB, before=pm._stalled_before(data, JOB, STEPS))
    assert ran == [4e-7, 2e-7] and rec["equilibrated"] and rec["step_halvings"] == 1


def test_a_run_that_fails_at_a_halved_step_is_retried_at_that_step(pm, monkeypatch, tmp_path):
    ran = _fake_runner(pm, monkeypatch, tmp_path, stalls_above=3e-7, fails_at=2e-7)
    rec = pm.run_one(*JOB)
    assert ran == [4e-7, 2e-7] and rec["status"] == "failed" and rec["step_halvings"] == 1
    data = {"records": {pm.key(*JOB): rec}}
    assert pm._recorded(data, JOB, STEPS, retry_failed=False)  # failed runs stand unless retried
    assert not pm._recorded(data, JOB, STEPS, retry_failed=True)
    _fake_runner(pm, monkeypatch, tmp_path, stalls_above=3e-7)  # the failure mended
    again = pm.run_one(*JOB, before=pm._stalled_before(data, JOB, STEPS))
    assert again["status"] == "ok" and again["timestep_s"] == 2e-7
    assert again["attempts"] == rec["attempts"] and again["step_halvings"] == 1


def test_a_record_from_before_the_stall_check_that_stalled_runs_again_at_half_its_step(
        pm, monkeypatch, tmp_path):
    """AC-25 PGF 8 seed 2: on target (pressure error 4e-5), unbalanced (0.55) at the cap."""
    ran = _fake_runner(pm, monkeypatch, tmp_path, stalls_above=3e-7)
    old = {**pm.new_record(JOB, Path("x")), "status": "ok", "equilibrated": False,
           "pressure_error": 4.3e-5, "unbalanced_force_ratio": 0.555, "timestep_s": 4e-7,
           "steps": 6_470_000, "wall_s": 3090.0, "porosity": 0.1748}
    assert pm.stalled(old)
    assert not pm.stalled({**old, "unbalanced_force_ratio": 0.005})  # balanced: the cap
    assert not pm.stalled({**old, "pressure_error": 0.05})  # off target: the cap
    data = {"records": {pm.key(*JOB): old}}
    assert not pm._recorded(data, JOB, STEPS, retry_failed=False)
    before = pm._stalled_before(data, JOB, STEPS)
    assert before is old
    rec = pm.run_one(*JOB, before=before)
    assert ran == [2e-7]
    assert rec["step_halvings"] == 1 and rec["attempts"][0]["wall_s"] == 3090.0
    assert pm._recorded({"records": {pm.key(*JOB): rec}}, JOB, STEPS, retry_failed=False)
