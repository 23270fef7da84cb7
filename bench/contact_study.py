"""The method's strength studies under its contact models (issue 17), at the method's size.

Not part of the test suite: hours of runs. Each point builds a 100 x 100 mm specimen
(``specimen`` scene) and compresses it (``uniaxial``, rate speed-up 1000) to 80 % post-peak,
through :func:`lmpdem.study.run_specimens`, in ``bench/out/contact_study/<set>/<point>``.
Each finished test's record (results, cost, a decimated stress-strain curve) is written to
``bench/contact_study/<set>/<point>.json`` (and committed with ``--commit``) as it lands; a
point with a record is skipped, and a test killed part-way resumes from its last restart, so
an interrupted study carries on where it stopped, in this session or the next. Run two lanes,
one per core: each takes the next point in study order that no other lane holds (a claim file
beside the point's folder; a dead lane's claim is taken over). Each test stops at 1.5 %
strain at the latest (``TEST``). ``--summarize`` reads the records only and writes
``bench/contact_study.json``, ``bench/contact_study.png`` (mean, std, 95 % CI per setting,
one curve per setting, and each of the method's findings: reproduced, reversed or not
resolved) and ``bench/contact_study.md`` (every record as a table row, and the means).

    .venv/bin/python bench/contact_study.py --lane 1 --commit &
    .venv/bin/python bench/contact_study.py --lane 2 --commit &
    .venv/bin/python bench/contact_study.py --summarize
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from common import claim, git_commit, machine, write_record  # noqa: E402

from lmpdem import study  # noqa: E402

RECORDS = HERE / "contact_study"
WORK = HERE / "out" / "contact_study"
SIZE = {"specimen_diameter_m": 0.1, "specimen_height_m": 0.1}
#: a point every 2e-5 strain; the test stops at 1.5 % strain at the latest (7x the strain at
#: peak of AC-16 under the method's model, 0.21 %): a specimen whose stones jam between the
#: platens (AC-25 seed 1 climbed to 14.6 MPa at 0.61 % and on) is recorded as not reaching its
#: post-peak, not run to the 5 % default cap (hours)
TEST = {"rate_speedup": 1000, "curve_points_per_check": 25, "strain_max": 0.015}
SEEDS = (1, 2, 3, 4, 5)
METRICS = ("peak_stress_Pa", "strain_at_peak", "initial_modulus_Pa")

#: the study's sets in the order they run: (set name, specimen key, values, test settings)
SETS: list[tuple[str, str, tuple[Any, ...], dict[str, Any]]] = [
    ("gradation_method", "gradation", ("AC-16", "AC-20", "AC-25"), {"contact_model": "method"}),
    ("pgf_method", "pgf_xc", (5.0, 6.0, 7.0), {"contact_model": "method"}),
    ("sar_method", "sar_xc", (1.75, 2.4, 3.0), {"contact_model": "method"}),
    ("gradation_hertz", "gradation", ("AC-16", "AC-20", "AC-25"), {"contact_model": "hertz"}),
]
#: sensitivity, one seed: the parallel bond's stiffness (the method gives none); (set, factor)
PB_SCALES = (0.1, 1.0)
#: sensitivity, not the method: the gradation set with one mortar lattice layer at each end
#: face (the specimen's end_mortar_layers), since the AC-25 specimens whose stones are cut flush
#: with the top face jam between the platens (docs/studies.md); seed-major, seed 2 first (the
#: first jammed specimen)
ENDS_SEEDS = (2, 1, 3, 4, 5)

#: the method's findings: (set, the order of the means it reports, its sentence)
FINDINGS = [
    ("gradation_method", ("AC-16", "AC-20", "AC-25"),
     "strength rises as the maximum aggregate size falls (AC-16 > AC-20 > AC-25)"),
    ("pgf_method", (7.0, 6.0, 5.0), "strength rises with PGF from 5 to 7"),
    ("sar_method", (1.75, 2.4, 3.0), "strength falls with SAR from 1.75 to 3.0"),
    ("ends_method", ("AC-16", "AC-20", "AC-25"), "with a mortar layer at each face (not the "
     "method's fill): strength rises as the maximum aggregate size falls"),
]


def points() -> list[dict[str, Any]]:
    """Every test of the study, in run order: set, specimen settings, test settings, name."""
    out = []
    for set_name, key, values, test in SETS:
        if set_name == "gradation_hertz":  # the one-seed sensitivity first: one test
            out += pb_points()
        for seed in SEEDS:  # seed-major: a killed study has every setting at some seeds
            for v in values:
                spec = {**SIZE, key: v}
                if key != "gradation":
                    spec["gradation"] = "AC-20"
                out.append({"set": set_name, "key": key, "value": v, "seed": seed,
                            "specimen": spec, "test": {**TEST, **test},
                            "name": f"{key}-{v}_seed-{seed}"})
    for seed in ENDS_SEEDS:
        for g in ("AC-25", "AC-20", "AC-16"):
            out.append({"set": "ends_method", "key": "gradation", "value": g, "seed": seed,
                        "specimen": {**SIZE, "gradation": g, "end_mortar_layers": 1},
                        "test": {**TEST, "contact_model": "method"},
                        "name": f"gradation-{g}_seed-{seed}"})
    return out


def pb_points() -> list[dict[str, Any]]:
    """The parallel bond's stiffness sensitivity: AC-20, seed 1, one test per factor."""
    return [{"set": "pb_stiffness_method", "key": "pb_stiffness_scale", "value": f, "seed": 1,
             "specimen": {**SIZE, "gradation": "AC-20"},
             "test": {**TEST, "contact_model": "method", "pb_stiffness_scale": f},
             "name": f"pb_stiffness_scale-{f}_seed-1"} for f in PB_SCALES]


def record_path(pt: dict[str, Any]) -> Path:
    return RECORDS / pt["set"] / f"{pt['name']}.json"


def curve_points(tdir: Path, n: int = 200) -> list[list[float]]:
    """The stress-strain curve, decimated to about n points (strain, stress in MPa)."""
    from lmpdem.scenes.uniaxial import joined_curve

    c = joined_curve(tdir)
    if not len(c):
        return []
    idx = np.unique(np.linspace(0, len(c) - 1, min(n, len(c))).astype(int))
    return [[float(c[i, 1]), float(c[i, 2]) / 1e6] for i in idx]


def _vary(pt: dict[str, Any]) -> tuple[Any, Path]:
    """The study ladder of a point and the folder its study writes into."""
    if pt["key"] in pt["specimen"]:  # a specimen setting: the study varies it
        return study.Ladder(pt["key"], (pt["value"],)), WORK / pt["set"]
    # a test setting (in pt["test"]): one specimen per point, in the point's own folder
    return (study.Ladder("gradation", (pt["specimen"]["gradation"],)),
            WORK / pt["set"] / study.folder_name({pt["key"]: pt["value"]}))


def point_dir(pt: dict[str, Any]) -> Path:
    """The folder of a point's specimen and test (the study's name: floats as ``%g``)."""
    vary, out = _vary(pt)
    return out / study.folder_name({vary.key: vary.values[0], "seed": pt["seed"]})


def run_point(pt: dict[str, Any], np_ranks: int) -> dict[str, Any]:
    """Build and test one point (finished folders are reused) and return its record."""
    vary, out = _vary(pt)
    spec = {k: v for k, v in pt["specimen"].items() if k != vary.key}
    t0 = time.time()
    st = study.run_specimens([vary], [pt["seed"]], spec, "uniaxial", pt["test"], out=out,
                             np=np_ranks, progress=False, include_unfinished=True)
    p = st.points[0]
    rec: dict[str, Any] = {k: pt[k] for k in ("set", "key", "value", "seed", "specimen",
                                               "test", "name")}
    rec["status"] = p.status
    rec["wall_s_this_call"] = time.time() - t0
    if p.status != "complete":
        rec["error"] = p.error
        return rec
    tdir = out / p.name / "uniaxial"
    res = json.loads((tdir / "result.json").read_text())
    man = json.loads((tdir / "manifest.json").read_text())
    sman = json.loads((out / p.name / "specimen" / "manifest.json").read_text())
    rec["values"] = res["values"]
    rec["cost"] = {"test_wall_s": man["timings_s"].get("lammps"),
                   "specimen_lammps_s": sman["timings_s"].get("lammps"),
                   "steps": res["values"].get("steps"), "atoms": res["values"].get("n_atoms"),
                   "timestep_s": res["values"].get("timestep_s"),
                   "binding_limit": man.get("timestep", {}).get("binding")}
    rec["curve_strain_stressMPa"] = curve_points(tdir)
    rec["machine"] = machine()
    return rec


def _effective(pt: dict[str, Any]) -> str:
    """What a point's run is: specimen, seed and the test settings that differ from the
    uniaxial scene's defaults (two points with the same text are the same run)."""
    from lmpdem.scenes import get_scene

    defaults = get_scene("uniaxial").Params().to_dict()
    test = {k: v for k, v in pt["test"].items() if k not in defaults or defaults[k] != v}
    return json.dumps({"specimen": pt["specimen"], "seed": pt["seed"], "test": test},
                      sort_keys=True)


def same_recorded(pt: dict[str, Any]) -> dict[str, Any] | None:
    """Another point of the study with the same run and a record (e.g. the pb stiffness x1
    point is the gradation set's AC-20 seed 1), or None."""
    key = _effective(pt)
    for other in points():
        if (other["set"], other["name"]) != (pt["set"], pt["name"]) and \
                record_path(other).is_file() and _effective(other) == key:
            return other
    return None


def _claim(pt: dict[str, Any], lane: str) -> Path | None:
    """Claim a point for this lane: ``<point folder>.lane`` made exclusively, with the lane's
    host and pid. A point is another lane's while its claim names a live process on this host,
    or while one of its run folders is running (a lane that claims nothing, or another host);
    a dead lane's claim is taken over. Returns the claim file, or None if the point is taken."""
    from lmpdem.runfolder import RUNNING, RunFolder

    base = point_dir(pt)
    for stage in ("specimen", "uniaxial"):
        if (base / stage / "manifest.json").is_file() and \
                RunFolder.open(base / stage).live_status() == RUNNING:
            return None
    path = base.with_name(base.name + ".lane")
    return path if claim(path, lane) else None


def land(pt: dict[str, Any], rec: dict[str, Any], msg: str, do_commit: bool) -> None:
    """Write a point's record, log it, and commit it alone with ``do_commit``."""
    path = record_path(pt)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(rec, indent=1, sort_keys=True) + "\n")
    logging.info(msg)
    if do_commit:
        git_commit(ROOT, path, msg)


def run_lane(lane: str, np_ranks: int, do_commit: bool, limit: int | None,
             only: str | None = None) -> None:
    """Run the points without a record in study order, each claimed by one lane (``_claim``):
    any number of lanes share the work and the order, and a lane stopped early leaves its point
    to the next one that comes by."""
    done = 0
    todo = [pt for pt in points() if not record_path(pt).is_file()
            and (only is None or pt["set"] == only)]
    logging.info("lane %s: %d points without a record", lane, len(todo))
    for pt in todo:
        if limit is not None and done >= limit:
            return
        if record_path(pt).is_file():  # another lane or an earlier session did it
            continue
        twin = same_recorded(pt)
        if twin is not None:  # the same run is recorded under another set: reuse it
            rec = json.loads(record_path(twin).read_text())
            rec.update({k: pt[k] for k in ("set", "key", "value", "seed", "specimen", "test",
                                            "name")})
            rec["same_run_as"] = f"{twin['set']}/{twin['name']}"
            land(pt, rec, f"bench/contact_study: {pt['set']} {pt['name']}: the same run as "
                 f"{rec['same_run_as']} (settings identical), its record reused", do_commit)
            continue
        held = _claim(pt, lane)
        if held is None:
            continue
        try:
            if record_path(pt).is_file():  # it landed between the check and the claim
                continue
            logging.info("lane %s: %s %s", lane, pt["set"], pt["name"])
            done += 1
            rec = run_point(pt, np_ranks)
            if rec["status"] not in ("complete", "failed"):  # stopped (SIGINT/SIGTERM)
                logging.info("lane %s: %s %s; no record, it resumes next time", lane,
                             pt["name"], rec["status"])
                return
            v = rec.get("values", {})
            land(pt, rec, f"bench/contact_study: {pt['set']} {pt['name']}: {rec['status']}" +
                 (f", peak {v['peak_stress_Pa'] / 1e6:.3f} MPa at "
                  f"{100 * v['strain_at_peak']:.3f} %, {rec['cost']['steps']} steps, "
                  f"{rec['cost']['test_wall_s']:.0f} s" if v else ""), do_commit)
        finally:
            held.unlink(missing_ok=True)


def t95(n: int) -> float:
    from scipy import stats

    return float(stats.t.ppf(0.975, n - 1)) if n > 1 else math.nan


def summarize() -> Path:
    recs = [json.loads(p.read_text()) for p in sorted(RECORDS.glob("*/*.json"))]
    sets: dict[str, Any] = {}
    for r in recs:
        s = sets.setdefault(r["set"], {"key": r["key"], "settings": {}})
        g = s["settings"].setdefault(str(r["value"]), {"runs": [], "failed": []})
        if r["status"] == "complete":
            g["runs"].append({"seed": r["seed"], **{m: r["values"][m] for m in METRICS},
                              "post_peak_reached": r["values"]["post_peak_reached"],
                              "broken_bonds_at_peak": r["values"]["broken_bonds_at_peak"],
                              **{f"cost_{k}": v for k, v in r["cost"].items()}})
        else:
            g["failed"].append({"seed": r["seed"], "error": r.get("error", "")[:300]})
    for s in sets.values():
        for g in s["settings"].values():
            runs = [x for x in g["runs"] if x["post_peak_reached"]]
            g["left_out_no_post_peak"] = [x["seed"] for x in g["runs"]
                                          if not x["post_peak_reached"]]
            for m in METRICS:
                vals = np.array([x[m] for x in runs], float)
                n = len(vals)
                sd = float(vals.std(ddof=1)) if n > 1 else math.nan
                g[m] = {"n": n, "mean": float(vals.mean()) if n else None,
                        "std": sd if n > 1 else None,
                        "ci95": t95(n) * sd / math.sqrt(n) if n > 1 else None}
    findings = []
    for set_name, order, sentence in FINDINGS:
        s = sets.get(set_name)
        if not s:
            findings.append({"finding": sentence, "verdict": "not run yet"})
            continue
        st = [s["settings"].get(str(v), {}).get("peak_stress_Pa", {}) for v in order]
        if any(not x or x["n"] < 2 for x in st):
            findings.append({"finding": sentence, "verdict": "not resolved (fewer than 2 "
                             "finished seeds at a setting)",
                             "n": [x.get("n", 0) if x else 0 for x in st]})
            continue
        means = [x["mean"] for x in st]
        lo = [x["mean"] - x["ci95"] for x in st]
        hi = [x["mean"] + x["ci95"] for x in st]
        # the method's order holds beyond the CIs: each mean's interval above the next's
        holds = all(lo[i] > hi[i + 1] for i in range(len(st) - 1))
        reversed_ = all(hi[i] < lo[i + 1] for i in range(len(st) - 1))
        verdict = ("reproduced" if holds else "reversed" if reversed_ else "not resolved")
        findings.append({"finding": sentence, "verdict": verdict, "order": [str(v) for v in order],
                         "peak_MPa_mean": [m / 1e6 for m in means],
                         "peak_MPa_ci95": [x["ci95"] / 1e6 for x in st],
                         "n": [x["n"] for x in st]})
    fig_path = figure(recs)
    (HERE / "contact_study.md").write_text(markdown(recs, sets, findings))
    return write_record("contact_study", {"sets": sets, "findings": findings,
                                          "figure": str(fig_path.relative_to(ROOT)),
                                          "tables": "bench/contact_study.md",
                                          "records": len(recs)})


def _mean_ci(x: dict[str, Any], scale: float, nd: int) -> str:
    if not x["n"]:
        return "-"
    ci = "" if x["ci95"] is None else f" +/- {x['ci95'] * scale:.{nd}f}"
    return f"{x['mean'] * scale:.{nd}f}{ci}"


def markdown(recs: list[dict[str, Any]], sets: dict[str, Any], findings: list[dict]) -> str:
    """The records as tables, written from them alone (``bench/contact_study.md``): per set,
    one row per test, then mean +/- 95 % CI per setting over the tests with a post-peak; then
    each finding's verdict."""
    order = {pt["set"] + pt["name"]: i for i, pt in enumerate(points())}
    out = ["# Contact study records (written by `bench/contact_study.py --summarize`)", "",
           f"{len(recs)} records. Peak in MPa; a test that reached its strain cap before 80 % "
           "post-peak is marked and left out of the means. 'top / bottom' are the stones flush "
           "with the specimen's faces (docs/specimen.md; in the records made before 2026-12-16's "
           "fifth session, counted afterwards from specimen.data by the fill's rule).", ""]
    for set_name in dict.fromkeys(pt["set"] for pt in points()):
        rows = sorted((r for r in recs if r["set"] == set_name),
                      key=lambda r: order.get(r["set"] + r["name"], 0))
        if not rows:
            continue
        out += [f"## {set_name}", "",
                "| setting | seed | peak (MPa) | strain at peak | E0 (MPa) | broken bonds at "
                "peak (of) | top / bottom | steps | test wall s |",
                "|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            if r["status"] != "complete":
                out.append(f"| {r['key']} {r['value']} | {r['seed']} | failed: "
                           f"{r.get('error', '')[:80]} | | | | | | |")
                continue
            v, c = r["values"], r["cost"]
            faces = v.get("specimen_end_faces")
            fc = f"{faces['top']['clumps']} / {faces['bottom']['clumps']}" if faces else "-"
            pk = f"{v['peak_stress_Pa'] / 1e6:.3f}" + (
                "" if v["post_peak_reached"] else ", strain cap")
            out.append(f"| {r['key']} {r['value']} | {r['seed']} | {pk} | "
                       f"{100 * v['strain_at_peak']:.3f} % | {v['initial_modulus_Pa'] / 1e6:,.0f} "
                       f"| {v['broken_bonds_at_peak']:,} ({v['n_bonds']:,}) | {fc} | "
                       f"{c['steps']:,} | {c['test_wall_s']:,.0f} |")
        out += ["", "| setting | n | peak (MPa) | strain at peak (%) | E0 (MPa) | left out |",
                "|---|---|---|---|---|---|"]
        for val, g in sets[set_name]["settings"].items():
            left = ", ".join(f"seed {k}" for k in g["left_out_no_post_peak"]) or "-"
            out.append(f"| {val} | {g['peak_stress_Pa']['n']} | "
                       f"{_mean_ci(g['peak_stress_Pa'], 1e-6, 2)} | "
                       f"{_mean_ci(g['strain_at_peak'], 100, 3)} | "
                       f"{_mean_ci(g['initial_modulus_Pa'], 1e-6, 0)} | {left} |")
        out.append("")
    out += ["## The method's findings", ""]
    for f in findings:
        out.append(f"- {f['finding']}: **{f['verdict']}** (n = {f.get('n', '-')})")
    return "\n".join(out) + "\n"


def figure(recs: list[dict[str, Any]]) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    present = {r["set"] for r in recs}
    names = [n for n in dict.fromkeys(pt["set"] for pt in points()) if n in present]
    fig, axes = plt.subplots(1, len(names), figsize=(4 * len(names), 3.6), squeeze=False)
    for ax, set_name in zip(axes[0], names, strict=True):
        shown = set()
        for r in sorted(recs, key=lambda r: (str(r["value"]), r["seed"])):
            if r["set"] != set_name or r["status"] != "complete" or str(r["value"]) in shown:
                continue
            shown.add(str(r["value"]))
            c = np.array(r["curve_strain_stressMPa"])
            ax.plot(100 * c[:, 0], c[:, 1], label=f"{r['key']} {r['value']} (seed {r['seed']})")
        ax.set_title(set_name, fontsize=9)
        ax.set_xlabel("axial strain (%)")
        ax.set_ylabel("axial stress (MPa)")
        if shown:
            ax.legend(fontsize=7)
    fig.tight_layout()
    path = HERE / "contact_study.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main() -> int:
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lane", default="1", help="the lane's name in the log and its claims")
    ap.add_argument("--np", type=int, default=1, help="MPI ranks per run")
    ap.add_argument("--commit", action="store_true", help="git-commit each record as it lands")
    ap.add_argument("--limit", type=int, help="at most this many points in this call")
    ap.add_argument("--only", help="only the points of this set (e.g. ends_method)")
    ap.add_argument("--summarize", action="store_true", help="only summarise the records")
    ap.add_argument("--list", action="store_true", help="print the points and their records")
    a = ap.parse_args()
    if a.list:
        for pt in points():
            print(("recorded " if record_path(pt).is_file() else "todo     ") + pt["set"] + " " +
                  pt["name"])
        return 0
    if a.summarize:
        print(summarize())
        return 0
    if a.only and a.only not in {pt["set"] for pt in points()}:
        raise SystemExit(f"--only {a.only}: not a set of the study; the sets are "
                         f"{', '.join(sorted({pt['set'] for pt in points()}))}")
    run_lane(a.lane, a.np, a.commit, a.limit, a.only)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
