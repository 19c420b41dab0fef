#!/usr/bin/env python3
"""TRE speed and scaling benchmark (issue 4; results in docs/performance.md and docs/tre.md).

Runs `rtlm run tre-benchmark` (1280x720, 7455x8005 map, 2048 map steps) and reports:
  * host seconds per simulated frame at functional, lt and at (the frame loop only: the map
    build is timed apart), the lt/functional ratio (goal <= 1.5) and at/functional (goal <= 5);
  * peak resident memory of the run against the raw map size;
  * simulated fps and relative_rate_vs_g5 on the 2.4 GHz and 3.2 GHz single chip and the
    2.4 GHz 2-way SMP (published: 36 and 50 for the uniprocessors; the SMP figure is withheld).
Each configuration runs --repeat times; medians are quoted.

usage: verification/bench/bench_tre.py [--build DIR] [--rtlm PATH] [--frames N] [--repeat N] [--quick] [--json FILE]
  --quick  tre-default at a small size instead of tre-benchmark (a smoke run)
  --json   the bench schema (docs/performance.md): name host_speed, memory or relative_rate
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

import benchlib


def run(rtlm, scene, fidelity, frames, sets, out):
    cmd = ["/usr/bin/time", "-f", "%M", rtlm, "run", scene, "--frames", str(frames), "--fidelity", fidelity,
           "--out", out, "--quiet"]
    for s in sets:
        cmd += ["--set", s]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"bench_tre: {' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}")
    rss_kb = int(p.stderr.strip().splitlines()[-1])
    with open(os.path.join(out, "report.json")) as f:
        rep = json.load(f)
    return rep, rss_kb


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    here = os.path.dirname(os.path.abspath(__file__))
    benchlib.add_build_args(ap)
    ap.add_argument("--frames", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json")
    a = ap.parse_args()
    a.rtlm = benchlib.rtlm_of(a)
    scene = "tre-benchmark"
    base = []
    if a.quick:
        scene = "tre-default"
        base = ["tre.render.width=160", "tre.render.height=90", "tre.map.width=384", "tre.map.height=384",
                "tre.path.speed=5"]
    doc = benchlib.start("tre", {"scene": scene, "frames": a.frames, "repeat": a.repeat, "quick": a.quick})
    rows = doc["rows"]
    tmp = tempfile.mkdtemp(prefix="bench-tre-")
    # The process's resident size before any scene: the shared libraries (OpenImageIO pulls in
    # OpenCV, GL, DICOM, ...: ~130 MB on Debian 12). Memory is quoted with and without it.
    p = subprocess.run(["/usr/bin/time", "-f", "%M", a.rtlm, "--version"], capture_output=True, text=True)
    base_kb = int(p.stderr.strip().splitlines()[-1])

    def median_of(fidelity, sets, key):
        vals, reps = [], []
        for r in range(a.repeat):
            rep, rss = run(a.rtlm, scene, fidelity, a.frames, base + sets, os.path.join(tmp, f"{fidelity}-{r}"))
            vals.append(key(rep, rss))
            reps.append((rep, rss))
        return statistics.median(vals), reps[0]

    # Host speed per level (the G5 baseline off: it is host work outside the Cell model).
    speed = {}
    for fid in ["functional", "lt", "at"]:
        host, (rep, rss) = median_of(fid, ["tre.g5.enable=false"], lambda rep, rss: rep["host_run_s_per_frame"])
        speed[fid] = host
        map_bytes = rep["summary"]["map"]["bytes"]
        rows.append({"name": "host_speed", "metric": f"host_s_per_frame_{fid}", "value": host, "unit": "s",
                     "published": None, "build_s": rep["host_build_s"]})
        rows.append({"name": "memory", "metric": f"rss_above_baseline_over_map_{fid}",
                     "value": (rss - base_kb) * 1024 / map_bytes, "unit": "x raw map", "published": None,
                     "peak_rss_mb": rss / 1024, "baseline_rss_mb": base_kb / 1024, "map_mb": map_bytes / 2**20})
    rows.append({"name": "host_speed", "metric": "lt_over_functional", "value": speed["lt"] / speed["functional"],
                 "unit": "ratio", "published": None, "goal": 1.5})
    rows.append({"name": "host_speed", "metric": "at_over_functional", "value": speed["at"] / speed["functional"],
                 "unit": "ratio", "published": None, "goal": 5.0})

    # Simulated rates on the paper's configurations.
    configs = [("cell_2.4GHz_UP", ["cell.clock=2400000000"], 36),
               ("cell_3.2GHz_UP", ["cell.clock=3200000000"], 50),
               ("cell_2.4GHz_SMP", ["cell.clock=2400000000", "cell.chips=2"], None)]
    for name, sets, published in configs:
        rep, _ = run(a.rtlm, scene, "lt", max(a.frames, 3), base + sets, os.path.join(tmp, name))
        s = rep["summary"]
        rows.append({"name": "relative_rate", "metric": name, "value": s["relative_rate_vs_g5"],
                     "unit": "x G5", "published": published,
                     "fps": s["pipeline"]["throughput_fps"], "latency_s": s["pipeline"]["latency_s_median"],
                     "g5_fps": s["g5"]["fps"], "ray_spes": s["ray_spes"], "cpi": s["ray_kernel"]["cpi"],
                     "spe_utilisation_mean": statistics.mean(x["utilisation"] for x in s["spe"]),
                     "xdr_utilisation": s["xdr"]["utilisation"], "eib_ring_utilisation": s["eib"]["ring_utilisation_mean"]})

    print(f"machine: {doc['machine']['cpu']}, {os.cpu_count()} cores; scene {scene}, {a.frames} frames, {a.repeat} repeat(s), medians")
    for r in rows:
        extra = {k: v for k, v in r.items() if k not in ("name", "metric", "value", "unit", "published")}
        pub = "" if r["published"] is None else f"  (published {r['published']})"
        print(f"  {r['name']:<14} {r['metric']:<30} {r['value']:10.4g} {r['unit']}{pub}  {json.dumps(extra)}")
    if a.json:
        benchlib.write(doc, a.json)


if __name__ == "__main__":
    main()
