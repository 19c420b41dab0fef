#!/usr/bin/env python3
"""The Mobile-PBR scheduling microbenchmarks as charts (docs/mpbr.md).

Reads the results `scripts/bench-mpbr --json FILE` writes (the bench schema, docs/performance.md:
rows {name, metric, value, published, unit, host_s}) and draws, into OUTDIR:
  mpbr-speedups.png    GRTS (makespan) and GMAC (memory access time) speedups per workload,
                       beside the paper's 42.8x and 16x
  mpbr-rttc-speed.png  event-skipping vs cycle-stepped RTTC: host-time and visited-cycle
                       ratios per workload, with the 20x goal
  mpbr-fifo-depth.png  throughput and full-FIFO drops vs FIFO depth
  mpbr-array-size.png  throughput vs PE count, baseline and GRTS+GMAC

    scripts/bench-mpbr --json out/bench-mpbr.json
    .venv/bin/python scripts/plot_mpbr.py out/bench-mpbr.json docs/img
"""
import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "verification", "bench"))
import benchlib  # noqa: E402


def rows_of(rows, prefix):
    """{name suffix: {metric: value}} for the rows whose name starts with prefix."""
    out = {}
    for r in rows:
        b = r["name"]
        if b.startswith(prefix):
            out.setdefault(b[len(prefix):], {})[r["metric"]] = r["value"]
    return out


def speedups(rows, path):
    s = rows_of(rows, "speedup/")
    names = list(s)
    grts = [s[n].get("grts_total_compute_time", 0) for n in names]
    gmac = [s[n].get("gmac_memory_access_time", float("nan")) for n in names]
    fig, ax = plt.subplots(figsize=(9, 6))
    y = range(len(names))
    ax.barh([i - 0.2 for i in y], grts, height=0.4, label="GRTS: makespan baseline / GRTS")
    ax.barh([i + 0.2 for i in y], gmac, height=0.4, label="GMAC: memory access time baseline / GMAC")
    ax.axvline(42.8, color="C0", ls="--", lw=1, label="paper: GRTS 42.8x")
    ax.axvline(16, color="C1", ls="--", lw=1, label="paper: GMAC 16x")
    ax.axvline(1, color="k", lw=0.8)
    ax.set_xscale("log")
    ax.set_yticks(list(y))
    ax.set_yticklabels(names, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("speedup over the baseline (log)")
    ax.set_title("Mobile-PBR schedulers on synthetic ray-task workloads (8x6 array)")
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def rttc_speed(rows, path):
    s = rows_of(rows, "rttc/speed/")
    names = list(s)
    host = [s[n]["host_ratio_cycle_over_at"] for n in names]
    visited = [s[n]["visited_ratio"] for n in names]
    fig, ax = plt.subplots(figsize=(9, 4.5))
    y = range(len(names))
    ax.barh([i - 0.2 for i in y], host, height=0.4, label="host time, cycle / at (mean over >= 0.1 s of runs)")
    ax.barh([i + 0.2 for i in y], visited, height=0.4, label="cycles evaluated, cycle / at (exact)")
    ax.axvline(20, color="r", ls="--", lw=1, label="goal: 20x")
    ax.set_xscale("log")
    ax.set_yticks(list(y))
    ax.set_yticklabels(names, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("event-skipping RTTC speed-up over cycle-stepped (log)")
    ax.set_title("RTTC levels: identical results, host-time ratio (GRTS + GMAC)")
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def fifo_depth(rows, path):
    s = rows_of(rows, "sweep/fifo_depth/")
    depth = sorted(int(k) for k in s)
    tput = [s[str(d)]["tasks_per_kcycle"] for d in depth]
    drops = [s[str(d)]["fifo_full_drops"] for d in depth]
    fig, ax = plt.subplots(figsize=(6.5, 4))
    ax.plot(depth, tput, "o-", label="throughput")
    ax.set_xscale("log", base=2)
    ax.set_xticks(depth)
    ax.set_xticklabels([str(d) for d in depth])
    ax.set_xlabel("RTTC FIFO depth (entries; the chip has 48)")
    ax.set_ylabel("ray tasks per 1000 cycles")
    ax.set_ylim(0, max(tput) * 1.15)  # from zero: the dependence on depth is small
    ax.set_zorder(2)
    ax.patch.set_visible(False)
    ax2 = ax.twinx()
    ax2.bar(depth, drops, width=[d * 0.3 for d in depth], color="C1", alpha=0.4, label="full-FIFO drops")
    ax2.set_ylabel("inspections dropped (FIFO full)")
    ax.set_title("FIFO depth: 8x6, uniform 50-250 cycles, 40 writes/kcycle, 2 banks")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=8, loc="center right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def array_size(rows, path):
    s = rows_of(rows, "sweep/array/")
    def pes(k):
        r, c = k.split("x")
        return int(r) * int(c)
    keys = sorted(s, key=pes)
    n = [pes(k) for k in keys]
    base = [s[k]["baseline_tasks_per_kcycle"] for k in keys]
    fast = [s[k]["grts_gmac_tasks_per_kcycle"] for k in keys]
    fig, ax = plt.subplots(figsize=(6.5, 4))
    ax.plot(n, fast, "o-", label="GRTS + GMAC")
    ax.plot(n, base, "s-", label="baseline (barrier, conflicting writes)")
    for k, x, y in zip(keys, n, fast):
        ax.annotate(k, (x, y), textcoords="offset points", xytext=(4, -10), fontsize=8)
    ax.set_xlabel("PEs")
    ax.set_ylabel("ray tasks per 1000 cycles")
    ax.set_title("Array size: heavy-tailed tasks (Pareto 1.5, 100-20k cycles)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("json", help="results written by scripts/bench-mpbr --json")
    ap.add_argument("outdir", help="directory for the PNG files (docs/img)")
    args = ap.parse_args()
    rows = benchlib.load(args.json)["rows"]
    if not any(r["name"].startswith("sweep/") for r in rows):
        print(f"{args.json}: no sweep rows (run bench_mpbr without --quick?)", file=sys.stderr)
        return 1
    os.makedirs(args.outdir, exist_ok=True)
    speedups(rows, os.path.join(args.outdir, "mpbr-speedups.png"))
    rttc_speed(rows, os.path.join(args.outdir, "mpbr-rttc-speed.png"))
    fifo_depth(rows, os.path.join(args.outdir, "mpbr-fifo-depth.png"))
    array_size(rows, os.path.join(args.outdir, "mpbr-array-size.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
