#!/usr/bin/env python3
"""Mobile-PBR ablations (issue 6; the table in docs/mpbr.md).

For each object, runs `rtlm run` on its ray-traced scene under five configurations:
  baseline        barrier rounds, conflicting writes, no BBOX partitioning (every ray tests
                  every triangle)
  +GRTS           the global ray-task scheduler alone
  +GMAC           the global memory-access controller alone
  +partitioning   BBOX partitioning alone
  all             the three together (the chip)
and prints, beside the paper's (JSSC 2025, ../shared/targets/published.json `mpbr`):
  GRTS speedup          baseline / +GRTS frame cycles             (paper 42.8x, "total compute time")
  GMAC speedup          baseline / +GMAC memory-access cycles     (paper 16x, "memory access time")
  partitioning speedup  baseline / +partitioning intersection cycles, BBIE + TIE stages (paper 13x)
  overall               baseline / all frame cycles               (paper 684x = 42.8 x 16)
and the same three speedups measured by leaving each mechanism out of `all` (all-X / all), which
is where GRTS meets uneven task lengths (with partitioning) and GMAC the writes of short tasks.
  fps (all)             at the RT clock, against Table II where it lists the object.

usage: verification/bench/mpbr_ablations.py [--build DIR] [--rtlm PATH] [--assets DIR] [--objects a,b,...]
         [--view-share S] [--fidelity at|lt] [--json FILE] [--markdown FILE]
  --json  the bench schema (docs/performance.md): per object a row per configuration and metric
          (`config`), a row per speedup (name the object; `median` for the medians)
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import benchlib

CONFIGS = {
    "baseline": {"mpbr.sched.grts": "false", "mpbr.sched.gmac": "false", "mpbr.rt.partitioning": "false"},
    "+GRTS": {"mpbr.sched.grts": "true", "mpbr.sched.gmac": "false", "mpbr.rt.partitioning": "false"},
    "+GMAC": {"mpbr.sched.grts": "false", "mpbr.sched.gmac": "true", "mpbr.rt.partitioning": "false"},
    "+partitioning": {"mpbr.sched.grts": "false", "mpbr.sched.gmac": "false", "mpbr.rt.partitioning": "true"},
    "all": {"mpbr.sched.grts": "true", "mpbr.sched.gmac": "true", "mpbr.rt.partitioning": "true"},
    # Leave-one-out: the chip without one mechanism (what each adds on top of the others).
    "all-GRTS": {"mpbr.sched.grts": "false", "mpbr.sched.gmac": "true", "mpbr.rt.partitioning": "true"},
    "all-GMAC": {"mpbr.sched.grts": "true", "mpbr.sched.gmac": "false", "mpbr.rt.partitioning": "true"},
    "all-partitioning": {"mpbr.sched.grts": "true", "mpbr.sched.gmac": "true", "mpbr.rt.partitioning": "false"},
}
TABLE_II = ["beetle", "teapot", "fandisk", "stanford-bunny", "horse", "woody"]
# The units of metrics() (rows of the --json file), and the speedups in each row's order.
UNITS = {"frame_cycles": "cycles", "mem_cycles": "cycles", "isect_cycles": "cycles", "fps": "fps", "util": "share",
         "conflicts": "conflicts", "tasks": "tasks", "energy_j": "J", "fpj": "frames/J"}
SPEEDUPS = ("grts", "gmac", "partitioning", "overall", "grts_loo", "gmac_loo", "partitioning_loo")
ALL_MESHES = ["beetle", "cheburashka", "cow", "fandisk", "homer", "horse", "rocker-arm", "spot",
              "stanford-bunny", "teapot", "woody"]


def published():
    here = os.path.dirname(os.path.abspath(__file__))
    with open(os.path.join(here, "..", "..", "..", "shared", "targets", "published.json")) as f:
        m = json.load(f)["mpbr"]
    fps = {k.replace("_", "-"): v["fps"] for k, v in m["table_ii_fps"].items() if isinstance(v, dict)}
    s = m["scheduler_speedups"]
    return fps, {"grts": s["grts_total_compute_time"], "gmac": s["gmac_memory_access_time"],
                 "partitioning": m["partitioning"]["avg_intersection_speedup"], "overall": s["overall_vs_baseline"]}


def run(rtlm, scene, sets, assets, fidelity, out):
    cmd = [rtlm, "run", scene, "--out", out, "--fidelity", fidelity, "--quiet"]
    if assets:
        cmd += ["--assets", assets]
    for k, v in sets.items():
        cmd += ["--set", f"{k}={v}"]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"mpbr_ablations: {' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}")
    with open(os.path.join(out, "report.json")) as f:
        return json.load(f)


def metrics(rep):
    s = rep["summary"]
    st = s["workload"]["kernel"]["stage_cycles"]
    return {"frame_cycles": s["frame_cycles"], "mem_cycles": s["memory"]["access_cycles"],
            "isect_cycles": st["bbox"] + st["triangle"], "fps": s["fps"], "util": s["pe_utilisation"],
            "conflicts": s["bank_conflicts"]["total"], "tasks": s["workload"]["tasks_per_frame"],
            "energy_j": s["energy_per_frame_j"], "fpj": s["frames_per_joule"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    here = os.path.dirname(os.path.abspath(__file__))
    benchlib.add_build_args(ap)
    ap.add_argument("--assets", default=os.path.normpath(os.path.join(here, "..", "..", "scenes", "data", "models")))
    ap.add_argument("--objects", default=",".join(ALL_MESHES),
                    help="comma-separated mesh names (scene mpbr-NAME), or 'builtin' objects torus-knot/spheres")
    ap.add_argument("--view-share", type=float, default=None, help="override mpbr.object.view_share")
    ap.add_argument("--fidelity", default="at", choices=["at", "lt", "cycle"])
    ap.add_argument("--json")
    ap.add_argument("--markdown")
    a = ap.parse_args()
    a.rtlm = benchlib.rtlm_of(a)
    if not os.path.isdir(a.assets):
        sys.exit(f"mpbr_ablations: --assets {a.assets} is not a folder")
    pub_fps, pub = published()
    doc = benchlib.start("mpbr-ablations", {"fidelity": a.fidelity, "view_share": a.view_share})
    tmp = tempfile.mkdtemp(prefix="mpbr-abl-")
    rows = []
    t0 = time.time()
    objects = [o for o in a.objects.split(",") if o]
    for i, obj in enumerate(objects):
        scene = {"torus-knot": "mpbr-default", "spheres": "mpbr-spheres"}.get(obj, f"mpbr-{obj}")
        res = {}
        for name, sets in CONFIGS.items():
            sets = dict(sets)
            if a.view_share:
                sets["mpbr.object.view_share"] = str(a.view_share)
            res[name] = metrics(run(a.rtlm, scene, sets, a.assets, a.fidelity, os.path.join(tmp, f"{obj}-{name}")))
        b = res["baseline"]
        row = {"object": obj, "configs": res,
               "grts": b["frame_cycles"] / res["+GRTS"]["frame_cycles"],
               "gmac": b["mem_cycles"] / res["+GMAC"]["mem_cycles"] if res["+GMAC"]["mem_cycles"] else None,
               "partitioning": b["isect_cycles"] / res["+partitioning"]["isect_cycles"],
               "overall": b["frame_cycles"] / res["all"]["frame_cycles"],
               "grts_loo": res["all-GRTS"]["frame_cycles"] / res["all"]["frame_cycles"],
               "gmac_loo": (res["all-GMAC"]["mem_cycles"] / res["all"]["mem_cycles"]) if res["all"]["mem_cycles"] else None,
               "partitioning_loo": res["all-partitioning"]["isect_cycles"] / res["all"]["isect_cycles"],
               "fps": res["all"]["fps"], "fps_published": pub_fps.get(obj)}
        rows.append(row)
        print(f"[{i + 1}/{len(objects)}] {obj}: {time.time() - t0:.0f} s", file=sys.stderr)

    def fmt(x, unit="x"):
        return "-" if x is None else f"{x:.1f}{unit}"

    lines = ["| object | tasks | GRTS | GMAC | partitioning | overall | GRTS in all | GMAC in all | "
             "partitioning in all | fps (all) | Table II fps | util (all) |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['object']} | {r['configs']['all']['tasks']} | {fmt(r['grts'])} | {fmt(r['gmac'])} | "
                     f"{fmt(r['partitioning'])} | {fmt(r['overall'])} | {fmt(r['grts_loo'])} | {fmt(r['gmac_loo'])} | "
                     f"{fmt(r['partitioning_loo'])} | {r['fps']:.2f} | "
                     f"{r['fps_published'] if r['fps_published'] else '-'} | {r['configs']['all']['util']:.3f} |")
    keys = ("grts", "gmac", "partitioning", "overall", "grts_loo", "gmac_loo", "partitioning_loo")
    med = {k: statistics.median([r[k] for r in rows if r[k] is not None]) for k in keys}
    lines.append("| **median** | | " + " | ".join(f"**{fmt(med[k])}**" for k in keys) + " | | | |")
    lines.append(f"| paper | | {pub['grts']}x | {pub['gmac']}x | {pub['partitioning']}x | {pub['overall']}x | | | | | | |")
    table = "\n".join(lines)
    print(table)
    if a.json:
        for r in rows:
            for cfg, ms in r["configs"].items():
                for k, unit in UNITS.items():
                    extra = {"published": r["fps_published"]} if (cfg, k) == ("all", "fps") else {}
                    benchlib.row(doc, r["object"], k, ms[k], unit, config=cfg, **extra)
            for k in SPEEDUPS:
                benchlib.row(doc, r["object"], k, r[k], "x", published=pub.get(k))
        for k in SPEEDUPS:
            benchlib.row(doc, "median", k, med[k], "x", published=pub.get(k))
        benchlib.write(doc, a.json)
    if a.markdown:
        with open(a.markdown, "w") as f:
            f.write(table + "\n")


if __name__ == "__main__":
    main()
