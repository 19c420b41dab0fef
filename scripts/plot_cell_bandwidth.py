#!/usr/bin/env python3
"""Benchmark 1 of the Cell DMA microbenchmarks as a chart (docs/cell.md).

Reads the results `scripts/bench-cell --json FILE` writes (the bench schema, docs/performance.md)
and plots the bandwidth of one SPE's DMA gets
from memory against the transfer size, one curve per number of commands in flight, at `at`
(solid) and `lt` (dots), with the published 25.6 GB/s point-to-point figure (Kistler et al.
2006) as a line.

    scripts/bench-cell --json out/bench-cell.json
    .venv/bin/python scripts/plot_cell_bandwidth.py out/bench-cell.json docs/img/cell-bandwidth.png
"""
import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "verification", "bench"))
import benchlib  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("json", help="results written by scripts/bench-cell --json")
    ap.add_argument("png", help="chart to write")
    args = ap.parse_args()

    rows = pd.DataFrame(benchlib.load(args.json)["rows"])
    if "size_bytes" not in rows:
        rows["size_bytes"] = None
    bw = rows[(rows["name"] == "1.bandwidth") & rows["size_bytes"].notna()].copy()
    if bw.empty:
        print(f"{args.json}: no benchmark-1 rows (run bench_cell without --only, or with --only 1)",
              file=sys.stderr)
        return 1
    bw["size_bytes"] = bw["size_bytes"].astype(int)
    bw["in_flight"] = bw["in_flight"].astype(int)
    published = bw["published"].dropna()
    pub = float(published.iloc[0]) if not published.empty else 25.6

    fig, ax = plt.subplots(figsize=(7.5, 4.6), dpi=130)
    depths = sorted(bw["in_flight"].unique())
    colours = plt.get_cmap("viridis")([i / max(1, len(depths) - 1) * 0.85 for i in range(len(depths))])
    for depth, colour in zip(depths, colours):
        for level, style in (("at", dict(linestyle="-", marker="o", markersize=4)),
                             ("lt", dict(linestyle="none", marker="x", markersize=6))):
            d = bw[(bw["in_flight"] == depth) & (bw["fidelity"] == level)].sort_values("size_bytes")
            if d.empty:
                continue
            ax.plot(d["size_bytes"], d["value"], color=colour,
                    label=f"{depth} in flight" if level == "at" else None, **style)
    ax.axhline(pub, color="crimson", linestyle="--", linewidth=1.2)
    ax.text(bw["size_bytes"].min(), pub + 0.4,
            f"published {pub:g} GB/s point to point (Kistler et al. 2006)", color="crimson", fontsize=8)
    ax.set_xscale("log", base=2)
    sizes = sorted(bw["size_bytes"].unique())
    ax.set_xticks(sizes)
    ax.set_xticklabels([f"{s // 1024} KB" if s >= 1024 else f"{s} B" for s in sizes])
    ax.set_ylim(0, pub * 1.12)
    ax.set_xlabel("DMA get size")
    ax.set_ylabel("bandwidth, GB/s")
    ax.set_title("One SPE, DMA gets from XDR memory, batches of non-blocking gets (3.2 GHz)", fontsize=10)
    ax.grid(True, which="major", alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    handles.append(plt.Line2D([], [], color="grey", linestyle="none", marker="x"))
    labels.append("lt (same colour)")
    ax.legend(handles, labels, title="at, commands in flight", fontsize=8, title_fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(args.png)
    print(f"wrote {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
