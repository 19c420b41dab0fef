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

usage: verification/bench/bench_trace.py [--build DIR] [--no-build] [--rtlm PATH] [--scene S]
                                         [--fidelity F] [--frames N] [--repeat N] [--json FILE]
                                         [--doc FILE] [--set K=V ...]
  --json FILE  write the results in the bench schema (rtlm-bench/1, docs/performance.md; default
               docs/data/bench-trace.json; '' for none): per mode (none, vcd, fst, vcd+fst) rows
               host_run_s, added_s, added_share, peak_rss_mb and the files' size_bytes; rows
               "fst/vcd" size_ratio, added_time_ratio, fst_byte_identical (1 or 0)
  --doc FILE   replace the table between the bench-trace markers in FILE
               (default docs/performance.md; '' for none)
"""
import argparse
import hashlib
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile

import benchlib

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


def table(doc):
    """The markdown table of a result document (also of a committed one: `--table-from FILE`)."""
    def val(name, metric, file=None):
        rs = [r for r in doc["rows"] if r["name"] == name and r["metric"] == metric and r.get("file") == file]
        return rs[0]["value"] if rs else None
    rows = ["| trace | file size | host_run_s (median) | added by the trace | peak RSS |",
            "|---|---:|---:|---:|---:|"]
    for mode, _ in MODES:
        sizes = [val(mode, "size_bytes", f) for f in ("trace.vcd", "trace.fst")]
        size = " + ".join(fmt_bytes(x) for x in sizes if x is not None) or "-"
        added = "-" if mode == "none" else \
            f"{val(mode, 'added_s'):+.2f} s ({100 * val(mode, 'added_share'):+.0f} %)"
        rows.append(f"| {mode} | {size} | {val(mode, 'host_run_s'):.2f} s | {added} | "
                    f"{val(mode, 'peak_rss_mb'):.0f} MB |")
    return "\n".join(rows)


def doc_block(doc):
    m, p = doc["machine"], doc["params"]
    return (f"{BEGIN}\n`{doc['command']}` on {m['cpu']} ({m['cores']} cores, load "
            f"{m['load_average_start']:.1f} at start, {m['load_average_end']:.1f} at end), {doc['date']}, "
            f"commit {doc['commit']}: {p['scene']} `--fidelity {p['fidelity']} --frames {p['frames']}`, "
            f"medians of {p['repeat']}. FST/VCD size {[r for r in doc['rows'] if r['metric'] == 'size_ratio'][0]['value']:.3f}."
            f"\n\n{table(doc)}\n{END}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    root = benchlib.ROOT
    benchlib.add_build_args(ap)
    ap.add_argument("--scene", default="tre-benchmark")
    ap.add_argument("--fidelity", default="at")
    ap.add_argument("--frames", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--set", action="append", default=[], dest="sets", metavar="K=V",
                    help="extra --set for every run (e.g. a smaller image for a smoke run)")
    ap.add_argument("--json", default=os.path.join(root, "docs", "data", "bench-trace.json"))
    ap.add_argument("--doc", default=os.path.join(root, "docs", "performance.md"))
    ap.add_argument("--command", default=None, help=argparse.SUPPRESS)  # the wrapper's command line
    a = ap.parse_args()
    if a.frames < 1 or a.repeat < 1:
        sys.exit("bench_trace: --frames and --repeat want positive integers")
    rtlm = benchlib.rtlm_of(a)

    doc = benchlib.start("trace", {"scene": a.scene, "fidelity": a.fidelity, "frames": a.frames,
                                   "repeat": a.repeat, "sets": a.sets}, command=a.command)
    m = doc["machine"]
    print(f"machine: {m['cpu']}, {m['cores']} cores, load {m['load_average_start']:.2f}; commit {doc['commit']}")
    print(f"scene {a.scene} --fidelity {a.fidelity} --frames {a.frames}, {a.repeat} repeat(s) per mode, interleaved")

    tmp = tempfile.mkdtemp(prefix="bench-trace-")
    samples = {mode: [] for mode, _ in MODES}
    try:
        for rep in range(a.repeat):
            for mode, trace in MODES:
                out = os.path.join(tmp, f"{mode}-{rep}")
                s, _ = run(rtlm, a.scene, a.fidelity, a.frames, trace, a.sets, out)
                samples[mode].append(s)
                print(f"  run {rep + 1}/{a.repeat} {mode:<8} host_run_s {s['host_run_s']:8.2f}  "
                      + "  ".join(f"{k} {fmt_bytes(s[k])}" for k in ("trace.vcd", "trace.fst") if k in s),
                      flush=True)
                shutil.rmtree(out)  # traces of a long run are large
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    base = statistics.median(s["host_run_s"] for s in samples["none"])
    added, same = {}, True
    for mode, trace in MODES:
        ss = samples[mode]
        host = statistics.median(s["host_run_s"] for s in ss)
        benchlib.row(doc, mode, "host_run_s", host, "s", fidelity=a.fidelity, trace=trace,
                     all=[s["host_run_s"] for s in ss], sim_time_s=ss[0]["sim_time_s"])
        if mode != "none":
            added[mode] = host - base
            benchlib.row(doc, mode, "added_s", host - base, "s", fidelity=a.fidelity)
            benchlib.row(doc, mode, "added_share", (host - base) / base, "share", fidelity=a.fidelity)
        benchlib.row(doc, mode, "peak_rss_mb", statistics.median(s["peak_rss_mb"] for s in ss), "MB",
                     fidelity=a.fidelity)
        for f in ("trace.vcd", "trace.fst"):
            if f in ss[0]:
                benchlib.row(doc, mode, "size_bytes", ss[0][f], "bytes", fidelity=a.fidelity, file=f)
        if "trace.fst" in ss[0]:
            same = same and len({s["fst_sha256"] for s in ss}) == 1
    vcd_size, fst_size = samples["vcd"][0]["trace.vcd"], samples["fst"][0]["trace.fst"]
    benchlib.row(doc, "fst/vcd", "size_ratio", fst_size / vcd_size, "", fidelity=a.fidelity)
    benchlib.row(doc, "fst/vcd", "added_time_ratio", added["fst"] / added["vcd"] if added["vcd"] > 0 else None,
                 "x", fidelity=a.fidelity)
    benchlib.row(doc, "fst/vcd", "fst_byte_identical", 1 if same else 0, "", fidelity=a.fidelity)
    m["load_average_end"] = os.getloadavg()[0]

    print()
    print(table(doc))
    print()
    print(f"FST/VCD size: {fst_size / vcd_size:.4f} (VCD {vcd_size / fst_size:.1f}x larger)")
    if added["vcd"] > 0:
        print(f"FST/VCD added host time: {added['fst'] / added['vcd']:.2f}")
    print(f"trace.fst byte-identical across runs: {'yes' if same else 'NO'}")
    print(f"load average: {m['load_average_start']:.2f} at start, {m['load_average_end']:.2f} at end")
    if a.json:
        benchlib.write(doc, a.json)
        print(f"wrote {a.json}")
    if a.doc:
        with open(a.doc) as fh:
            text = fh.read()
        if BEGIN not in text or END not in text:
            sys.exit(f"bench_trace: {a.doc} has no {BEGIN} ... {END} markers for the table")
        text = text[:text.index(BEGIN)] + doc_block(doc) + text[text.index(END) + len(END):]
        with open(a.doc, "w") as fh:
            fh.write(text)
        print(f"updated the table in {a.doc}")
    if not same:
        sys.exit(1)


if __name__ == "__main__":
    main()
