#!/usr/bin/env python3
"""scripts/sweep.py --in-process (points through the rtlm package, docs/sweeps.md) against the
default mode (rtlm subprocesses): the same rows, and the same sweep-file errors.

    test_sweep_in_process.py --rtlm build/release/rtlm --scratch DIR
"""
import argparse
import json
import os
import shutil
import sqlite3
import subprocess
import sys

SRC = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SWEEP = os.path.join(SRC, "scripts", "sweep.py")
# Host-dependent columns, and the ones naming the mode's command or folder.
VARYING = ("wall_s", "worker", "started_at", "finished_at", "out_dir", "command", "stderr_tail",
           "report", "host_time_s", "host_s_per_frame", "host_build_s", "host_run_s",
           "host_run_s_per_frame", "host_peak_rss_bytes")


def sweep(args):
    return subprocess.run([sys.executable, SWEEP] + args, capture_output=True, text=True,
                          timeout=240)


def rows(db):
    con = sqlite3.connect(db)
    con.row_factory = sqlite3.Row
    out = {r["key"]: {k: r[k] for k in r.keys() if k not in VARYING}
           for r in con.execute("SELECT * FROM points")}
    con.close()
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rtlm", required=True)
    ap.add_argument("--scratch", required=True)
    a = ap.parse_args()
    shutil.rmtree(a.scratch, ignore_errors=True)
    os.makedirs(a.scratch)
    failures = []
    spec = {"name": "inproc", "scenes": ["example", "mpbr-synthetic"], "fidelity": "lt",
            "frames": 1, "grid": {"label": ["a", "b"]},
            "list": [{"example.generators": 1, "mpbr.array.cols": 8},
                     {"example.generators": 3, "mpbr.array.cols": 4}]}
    # one file per platform: a parameter of the other platform would be rejected
    results = {}
    for mode, extra in (("subprocess", []), ("in-process", ["--in-process"])):
        out = os.path.join(a.scratch, mode)
        for scene in spec["scenes"]:
            plat_spec = dict(spec, scenes=[scene], name=f"inproc-{scene}",
                             list=[{k: v for k, v in e.items() if k.split(".")[0] in scene}
                                   for e in spec["list"]])
            path = os.path.join(a.scratch, f"{scene}.json")
            with open(path, "w", encoding="utf-8") as f:
                json.dump(plat_spec, f)
            r = sweep([path, "--rtlm", a.rtlm, "--workers", "2", "--out", out] + extra)
            if r.returncode != 0:
                failures.append(f"{mode} {scene}: exit {r.returncode}: {r.stderr[-2000:]}")
        results[mode] = rows(os.path.join(out, "results.sqlite"))
    sub, inp = results["subprocess"], results["in-process"]
    if len(sub) != 8 or set(sub) != set(inp):
        failures.append(f"points: {len(sub)} subprocess, {len(inp)} in-process, keys equal "
                        f"{set(sub) == set(inp)}")
    for k in sub:
        if k in inp and sub[k] != inp[k]:
            diff = [c for c in set(sub[k]) | set(inp[k]) if sub[k].get(c) != inp[k].get(c)]
            failures.append(f"point {k}: columns differ: {sorted(diff)}")
    if any(r["status"] != "ok" for r in inp.values()):
        failures.append("in-process: failed points")
    # sweep-file errors: the same message with the package as with `rtlm list`
    bad = os.path.join(a.scratch, "bad.json")
    with open(bad, "w", encoding="utf-8") as f:
        json.dump({"scenes": "example", "grid": {"example.generatorz": [1, 2]}}, f)
    r1 = sweep([bad, "--rtlm", a.rtlm, "--dry-run"])
    r2 = sweep([bad, "--in-process", "--dry-run"])
    if not (r1.returncode == r2.returncode == 2 and r1.stderr == r2.stderr and
            "did you mean 'example.generators'" in r2.stderr):
        failures.append(f"validation: {r1.returncode} {r1.stderr!r} vs {r2.returncode} {r2.stderr!r}")
    with open(bad, "w", encoding="utf-8") as f:
        json.dump({"scenes": "example", "grid": {"example.generators": [1, 1000]}}, f)
    r1 = sweep([bad, "--rtlm", a.rtlm, "--dry-run"])
    r2 = sweep([bad, "--in-process", "--dry-run"])
    if not (r1.returncode == r2.returncode == 2 and r1.stderr == r2.stderr and "outside" in r2.stderr):
        failures.append(f"range: {r1.stderr!r} vs {r2.stderr!r}")
    for f in failures:
        print("FAIL:", f, file=sys.stderr)
    print(f"sweep --in-process: {len(inp)} points, {len(failures)} failure(s)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
