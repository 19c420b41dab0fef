#!/usr/bin/env python3
"""Mobile-PBR ray-tracing host speed (issue 6; docs/performance.md, "Mobile-PBR").

Runs `rtlm run` on mpbr-default and mpbr-stanford-bunny at functional, lt, at and cycle and
reports host seconds per frame (the whole run: maps, placement, partitioning, the frame), the
part spent in the frame itself (host_run_s: the RT program executing on the array, i.e. the PE
kernel's arithmetic and the schedule it runs in), the simulated frame cycles and fps
at each level with its error against cycle (the most detailed level), and lt/functional (goal
<= 1.5). Each configuration runs --repeat times; medians are quoted, levels interleaved.

usage: verification/bench/bench_mpbr_rt.py [--build DIR] [--rtlm PATH] [--assets DIR] [--repeat N] [--quick]
         [--json FILE]
  --quick  the object at 10 % of the view (a smoke run)
  --json   the bench schema (docs/performance.md): a row per scene, level and metric
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

import benchlib

LEVELS = ["functional", "lt", "at", "cycle"]
# The per-level results and their units (rows of the --json file).
UNITS = {"host_s_per_frame": "s", "host_run_s_per_frame": "s", "host_build_s": "s", "frame_cycles": "cycles",
         "fps": "fps", "frame_error_vs_cycle": "ratio", "tasks": "tasks", "vs_functional": "x"}
LT_GOAL = 1.5  # lt host time within 1.5x functional (issue 6)


def run(rtlm, scene, level, sets, assets, out):
    cmd = [rtlm, "run", scene, "--fidelity", level, "--out", out, "--quiet", "--assets", assets]
    for s in sets:
        cmd += ["--set", s]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"bench_mpbr_rt: {' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}")
    with open(os.path.join(out, "report.json")) as f:
        return json.load(f)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    here = os.path.dirname(os.path.abspath(__file__))
    benchlib.add_build_args(ap)
    ap.add_argument("--assets", default=os.path.normpath(os.path.join(here, "..", "..", "scenes", "data", "models")))
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json")
    a = ap.parse_args()
    a.rtlm = benchlib.rtlm_of(a)
    sets = ["mpbr.object.view_share=0.1"] if a.quick else []
    tmp = tempfile.mkdtemp(prefix="bench-mpbr-rt-")
    doc = benchlib.start("mpbr-rt", {"repeat": a.repeat, "quick": a.quick})
    m = doc["machine"]
    print(f"machine: {m['cpu']}, {m['cores']} cores, load {m['load_average_start']:.2f}; commit {doc['commit']}")
    for scene in ["mpbr-default", "mpbr-stanford-bunny"]:
        samples = {lv: [] for lv in LEVELS}
        for rep in range(a.repeat):
            for lv in LEVELS:
                r = run(a.rtlm, scene, lv, sets, a.assets, os.path.join(tmp, f"{scene}-{lv}-{rep}"))
                samples[lv].append(r)
        res = {}
        ref = statistics.median(r["summary"]["frame_cycles"] for r in samples["cycle"])
        for lv in LEVELS:
            rs = samples[lv]
            cyc = statistics.median(r["summary"]["frame_cycles"] for r in rs)
            res[lv] = {"host_s_per_frame": statistics.median(r["host_s_per_frame"] for r in rs),
                       "host_run_s_per_frame": statistics.median(r["host_run_s_per_frame"] for r in rs),
                       "host_build_s": statistics.median(r["host_build_s"] for r in rs),
                       "frame_cycles": cyc, "fps": statistics.median(r["summary"]["fps"] for r in rs),
                       "frame_error_vs_cycle": (cyc - ref) / ref,
                       "tasks": rs[0]["summary"]["workload"]["tasks_per_frame"]}
        f = res["functional"]["host_s_per_frame"]
        for lv in LEVELS:
            res[lv]["vs_functional"] = res[lv]["host_s_per_frame"] / f
        for lv in LEVELS:
            for k, unit in UNITS.items():
                extra = {"goal": LT_GOAL} if (lv, k) == ("lt", "vs_functional") else {}
                benchlib.row(doc, scene, k, res[lv][k], unit, fidelity=lv, **extra)
        print(f"{scene} ({res['at']['tasks']} tasks per frame)")
        print(f"  {'level':<11} {'host s/frame':>12} {'vs functional':>14} {'frame s':>13} "
              f"{'frame cycles':>13} {'fps':>8} {'error vs cycle':>15}")
        for lv in LEVELS:
            x = res[lv]
            print(f"  {lv:<11} {x['host_s_per_frame']:12.3f} {x['vs_functional']:13.2f}x {x['host_run_s_per_frame']:13.3f} "
                  f"{x['frame_cycles']:13.0f} {x['fps']:8.2f} {100 * x['frame_error_vs_cycle']:14.2f}%")
        ok = res["lt"]["vs_functional"] <= LT_GOAL
        print(f"  goal lt <= {LT_GOAL}x functional: {'met' if ok else 'MISSED'} ({res['lt']['vs_functional']:.2f}x)")
    if a.json:
        benchlib.write(doc, a.json)


if __name__ == "__main__":
    main()
