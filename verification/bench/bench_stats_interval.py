#!/usr/bin/env python3
"""Host cost of --stats-interval (docs/stats-intervals.md, docs/performance.md).

Runs the same scene without sampling and with --stats-interval at several intervals, --repeat
times each, and reports the median host run time (report.json host_run_s: the frame loop, the
scene build apart), the rows written, the CSV size and the cost per row:
    (host_run_s with sampling - host_run_s without) / rows.

usage: verification/bench/bench_stats_interval.py [--build DIR] [--rtlm PATH] [--scene S]
           [--fidelity F] [--frames N] [--intervals '100 us,10 us,1 us'] [--repeat N] [--json FILE]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

import benchlib


def run(rtlm, a, interval, out):
    cmd = [rtlm, "run", a.scene, "--fidelity", a.fidelity, "--frames", str(a.frames), "--out", out, "--quiet"]
    if interval:
        cmd += ["--stats-interval", interval]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"bench_stats_interval: {' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}")
    with open(os.path.join(out, "report.json")) as f:
        rep = json.load(f)
    csv = os.path.join(out, "stats_intervals.csv")
    return rep, (os.path.getsize(csv) if interval else 0)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    benchlib.add_build_args(ap)
    ap.add_argument("--scene", default="tre-default")
    ap.add_argument("--fidelity", default="at")
    ap.add_argument("--frames", type=int, default=1)
    ap.add_argument("--intervals", default="100 us,10 us,1 us")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json")
    a = ap.parse_args()
    rtlm = benchlib.rtlm_of(a)
    if not os.access(rtlm, os.X_OK):
        print(f"bench_stats_interval: no rtlm at {rtlm} (build it, or --build DIR)", file=sys.stderr)
        return 2
    intervals = [s.strip() for s in a.intervals.split(",") if s.strip()]
    doc = benchlib.start("stats-interval", {"scene": a.scene, "fidelity": a.fidelity, "frames": a.frames,
                                            "repeat": a.repeat, "intervals": intervals})
    tmp = tempfile.mkdtemp(prefix="bench-stats-interval-")
    results = {}
    # Interleaved repeats: a load change hits every configuration alike.
    for rep_i in range(a.repeat):
        for iv in [""] + intervals:
            r, size = run(rtlm, a, iv, os.path.join(tmp, f"{rep_i}-{iv.replace(' ', '') or 'none'}"))
            results.setdefault(iv, []).append((r["host_run_s"], r.get("stats_interval", {}).get("rows", 0),
                                               r.get("stats_interval", {}).get("columns", 0), size))
    base = statistics.median(x[0] for x in results[""])
    benchlib.row(doc, "none", "host_run_s", base, "s", fidelity=a.fidelity)
    print(f"{a.scene} at {a.fidelity}, {a.frames} frame(s), median of {a.repeat}:")
    print(f"  {'interval':>10} {'host_run_s':>10} {'ratio':>6} {'rows':>8} {'columns':>7} {'CSV MB':>7} {'us/row':>7}")
    print(f"  {'none':>10} {base:10.3f} {1.0:6.3f}")
    for iv in intervals:
        h = statistics.median(x[0] for x in results[iv])
        rows, cols, size = results[iv][0][1], results[iv][0][2], results[iv][0][3]
        per_row = (h - base) / rows * 1e6 if rows else None
        benchlib.row(doc, iv, "host_run_s", h, "s", fidelity=a.fidelity, rows=rows, columns=cols, csv_bytes=size)
        benchlib.row(doc, iv, "host_ratio", h / base if base > 0 else None, "x", fidelity=a.fidelity)
        benchlib.row(doc, iv, "host_us_per_row", per_row, "us", fidelity=a.fidelity, columns=cols)
        print(f"  {iv:>10} {h:10.3f} {h / base:6.3f} {rows:8d} {cols:7d} {size / 1e6:7.2f} "
              f"{per_row if per_row is not None else float('nan'):7.1f}")
    if a.json:
        benchlib.write(doc, a.json)
        print(f"wrote {a.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
