#!/usr/bin/env python3
"""Waveform trace cost: FST against VCD (docs/performance.md, "Trace formats").

Runs `rtlm run SCENE --fidelity F --frames N` with no trace, `--trace vcd`, `--trace fst` and
`--trace vcd,fst`, modes interleaved, --repeat times each, and reports per mode the median
host time of the frame loop (report.json's host_run_s), the time the trace adds to it (against
the untraced median), the trace file sizes, the peak resident memory, and the FST/VCD size
ratio. It also checks that identical runs give byte-identical trace.fst files.

The default level is `at`: there the TRE's waveforms carry the EIB rings' and MFC queues'
per-transfer activity (about 80 MB of VCD per tre-benchmark frame); at `lt` they change a
hundred times less often (1.5 MB per frame) and the trace's cost drowns in run-to-run noise.

usage: verification/bench/bench_trace.py [--rtlm PATH] [--scene S] [--fidelity F] [--frames N]
                                         [--repeat N] [--json FILE] [--doc FILE] [--set K=V ...]
  --json FILE  write the results (default docs/data/bench-trace.json; '' for none)
  --doc FILE   replace the table between the bench-trace markers in FILE
               (default docs/performance.md; '' for none)
"""
import argparse
import hashlib
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile

MODES = [("none", None), ("vcd", "vcd"), ("fst", "fst"), ("vcd+fst", "vcd,fst")]
BEGIN, END = "<!-- bench-trace:begin -->", "<!-- bench-trace:end -->"


def run(rtlm, scene, fidelity, frames, trace, sets, out):
    cmd = ["/usr/bin/time", "-f", "%M", rtlm, "run", scene, "--fidelity", fidelity, "--frames", str(frames),
           "--out", out, "--quiet"]
    if trace:
        cmd += ["--trace", trace]
    for s in sets:
        cmd += ["--set", s]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"bench_trace: {' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}")
    with open(os.path.join(out, "report.json")) as f:
        rep = json.load(f)
    sample = {"host_run_s": rep["host_run_s"], "sim_time_s": rep["sim_time_s"],
              "peak_rss_mb": int(p.stderr.strip().splitlines()[-1]) / 1024}
    for name in ("trace.vcd", "trace.fst"):
        path = os.path.join(out, name)
        if os.path.exists(path):
            sample[name] = os.path.getsize(path)
            if name == "trace.fst":
                with open(path, "rb") as f:
                    sample["fst_sha256"] = hashlib.sha256(f.read()).hexdigest()
    return sample, cmd


def fmt_bytes(n):
    for unit, k in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= k:
            return f"{n / k:.3g} {unit}"
    return f"{n} B"


def table(res):
    rows = ["| trace | file size | host_run_s (median) | added by the trace | peak RSS |",
            "|---|---:|---:|---:|---:|"]
    for mode, _ in MODES:
        r = res["modes"][mode]
        size = " + ".join(fmt_bytes(r[k]) for k in ("trace.vcd", "trace.fst") if k in r) or "-"
        added = "-" if mode == "none" else f"{r['added_s']:+.2f} s ({100 * r['added_fraction']:+.0f} %)"
        rows.append(f"| {mode} | {size} | {r['host_run_s']:.2f} s | {added} | {r['peak_rss_mb']:.0f} MB |")
    return "\n".join(rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    here = os.path.dirname(os.path.abspath(__file__))
    root = os.path.normpath(os.path.join(here, "..", ".."))
    ap.add_argument("--rtlm", default=os.path.join(root, "build", "release", "rtlm"))
    ap.add_argument("--scene", default="tre-benchmark")
    ap.add_argument("--fidelity", default="at")
    ap.add_argument("--frames", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--set", action="append", default=[], dest="sets", metavar="K=V",
                    help="extra --set for every run (e.g. a smaller image for a smoke run)")
    ap.add_argument("--json", default=os.path.join(root, "docs", "data", "bench-trace.json"))
    ap.add_argument("--doc", default=os.path.join(root, "docs", "performance.md"))
    ap.add_argument("--command", default="", help=argparse.SUPPRESS)  # the wrapper's command line
    a = ap.parse_args()
    if a.frames < 1 or a.repeat < 1:
        sys.exit("bench_trace: --frames and --repeat want positive integers")

    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
    commit = subprocess.run(["git", "-C", root, "rev-parse", "--short=12", "HEAD"], capture_output=True,
                            text=True).stdout.strip() or "?"
    dirty = subprocess.run(["git", "-C", root, "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True).stdout.strip() != ""
    res = {"scene": a.scene, "fidelity": a.fidelity, "frames": a.frames, "repeat": a.repeat, "sets": a.sets,
           "machine": cpu, "cores": os.cpu_count(), "host": platform.node(),
           "load_average_start": os.getloadavg()[0], "commit": commit + ("+dirty" if dirty else ""),
           "command": a.command or " ".join(sys.argv), "modes": {}}
    print(f"machine: {cpu}, {os.cpu_count()} cores, load {res['load_average_start']:.2f}; commit {res['commit']}")
    print(f"scene {a.scene} --fidelity {a.fidelity} --frames {a.frames}, {a.repeat} repeat(s) per mode, interleaved")

    tmp = tempfile.mkdtemp(prefix="bench-trace-")
    samples = {m: [] for m, _ in MODES}
    try:
        for rep in range(a.repeat):
            for mode, trace in MODES:
                out = os.path.join(tmp, f"{mode}-{rep}")
                s, cmd = run(a.rtlm, a.scene, a.fidelity, a.frames, trace, a.sets, out)
                samples[mode].append(s)
                print(f"  run {rep + 1}/{a.repeat} {mode:<8} host_run_s {s['host_run_s']:8.2f}  "
                      + "  ".join(f"{k} {fmt_bytes(s[k])}" for k in ("trace.vcd", "trace.fst") if k in s),
                      flush=True)
                shutil.rmtree(out)  # traces of a long run are large
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    base = statistics.median(s["host_run_s"] for s in samples["none"])
    for mode, trace in MODES:
        ss = samples[mode]
        r = {"trace": trace, "host_run_s": statistics.median(s["host_run_s"] for s in ss),
             "host_run_s_all": [s["host_run_s"] for s in ss],
             "peak_rss_mb": statistics.median(s["peak_rss_mb"] for s in ss),
             "sim_time_s": ss[0]["sim_time_s"]}
        for k in ("trace.vcd", "trace.fst"):
            if k in ss[0]:
                r[k] = ss[0][k]
        if mode != "none":
            r["added_s"] = r["host_run_s"] - base
            r["added_fraction"] = r["added_s"] / base
        if "trace.fst" in ss[0]:
            r["fst_byte_identical_across_runs"] = len({s["fst_sha256"] for s in ss}) == 1
        res["modes"][mode] = r
    v, f = res["modes"]["vcd"], res["modes"]["fst"]
    res["fst_over_vcd_size"] = f["trace.fst"] / v["trace.vcd"]
    res["fst_over_vcd_added_time"] = f["added_s"] / v["added_s"] if v["added_s"] > 0 else None
    res["load_average_end"] = os.getloadavg()[0]
    fst_same = all(r.get("fst_byte_identical_across_runs", True) for r in res["modes"].values())

    print()
    print(table(res))
    print()
    print(f"FST/VCD size: {res['fst_over_vcd_size']:.4f} (VCD {v['trace.vcd'] / f['trace.fst']:.1f}x larger)")
    if res["fst_over_vcd_added_time"] is not None:
        print(f"FST/VCD added host time: {res['fst_over_vcd_added_time']:.2f}")
    print(f"trace.fst byte-identical across runs: {'yes' if fst_same else 'NO'}")
    print(f"load average: {res['load_average_start']:.2f} at start, {res['load_average_end']:.2f} at end")

    if a.json:
        with open(a.json, "w") as fh:
            json.dump(res, fh, indent=1)
            fh.write("\n")
        print(f"wrote {a.json}")
    if a.doc:
        with open(a.doc) as fh:
            doc = fh.read()
        if BEGIN not in doc or END not in doc:
            sys.exit(f"bench_trace: {a.doc} has no {BEGIN} ... {END} markers for the table")
        block = (f"{BEGIN}\n`{res['command']}` on {cpu} ({os.cpu_count()} cores, load "
                 f"{res['load_average_start']:.1f} at start, {res['load_average_end']:.1f} at end), commit "
                 f"{res['commit']}: {a.scene} `--fidelity {a.fidelity} --frames {a.frames}`, sim time {v['sim_time_s'] * 1e3:.1f} ms, "
                 f"medians of {a.repeat}. FST/VCD size {res['fst_over_vcd_size']:.3f}.\n\n{table(res)}\n{END}")
        doc = doc[:doc.index(BEGIN)] + block + doc[doc.index(END) + len(END):]
        with open(a.doc, "w") as fh:
            fh.write(doc)
        print(f"updated the table in {a.doc}")
    if not fst_same:
        sys.exit(1)


if __name__ == "__main__":
    main()
