#!/usr/bin/env python3
"""Statistics over time: draws columns of an `rtlm run --stats-interval T` file.

usage: scripts/plot_stats.py RUN [--panel SPEC]... [--out PNG] [--title TEXT] [--list GLOB]

RUN is a run directory (holding stats_intervals.csv) or the CSV itself. Each --panel is one
chart, stacked top to bottom, sharing the time axis:

    --panel 'GLOBS[;per=HZ][;diff][;sum][;label=TEXT][;ylim=LO:HI]'

  GLOBS     comma-separated shell globs over column names (cell.chip0.spe?.spu.cycles); one
            line per matching column (--list GLOB prints the names a glob matches)
  per=HZ    divide each value by (interval length x HZ): with HZ = a clock, a counter of
            cycles becomes a busy fraction; with HZ = 1e9, a byte counter becomes GB/s
  diff      difference the column first (for gauges that hold running totals)
  sum       draw the sum of the matching columns instead of one line each
  label     the y-axis label (default: the globs)
  ylim      fixed y range

Counters are deltas per interval and gauges values at each interval's end (docs/stats-intervals.md),
so per= is meant for counters. The last row (the partial interval up to the end of the run)
is dropped when it has zero length. Exit codes: 0 ok, 2 bad arguments or file.
"""
import argparse
import fnmatch
import os
import sys


def fail(msg):
    print(f"plot_stats: {msg}", file=sys.stderr)
    sys.exit(2)


def parse_panel(spec):
    parts = [p.strip() for p in spec.split(";") if p.strip()]
    if not parts:
        fail(f"--panel '{spec}': empty (give at least one glob)")
    panel = {"globs": [g.strip() for g in parts[0].split(",") if g.strip()], "per": None, "diff": False,
             "sum": False, "label": parts[0], "ylim": None}
    for p in parts[1:]:
        key, _, val = p.partition("=")
        if key == "per":
            try:
                panel["per"] = float(val)
            except ValueError:
                fail(f"--panel '{spec}': per={val} is not a number (e.g. per=3.2e9)")
            if not panel["per"] > 0:
                fail(f"--panel '{spec}': per must be > 0")
        elif key in ("diff", "sum") and not val:
            panel[key] = True
        elif key == "label":
            panel["label"] = val
        elif key == "ylim":
            lo, _, hi = val.partition(":")
            try:
                panel["ylim"] = (float(lo), float(hi))
            except ValueError:
                fail(f"--panel '{spec}': ylim={val} must be LO:HI")
        else:
            fail(f"--panel '{spec}': unknown option '{p}' (valid: per=HZ, diff, sum, label=TEXT, ylim=LO:HI)")
    return panel


def load(path):
    import pandas as pd
    csv = os.path.join(path, "stats_intervals.csv") if os.path.isdir(path) else path
    if not os.path.isfile(csv):
        fail(f"{csv}: no such file (run rtlm with --stats-interval T)")
    try:
        df = pd.read_csv(csv)
    except Exception as e:  # noqa: BLE001 - any parse failure is a bad file
        fail(f"{csv}: not a stats_intervals.csv file: {e}")
    for c in ("interval", "t_start_s", "t_end_s"):
        if c not in df.columns:
            fail(f"{csv}: column '{c}' missing: not a stats_intervals.csv file")
    return csv, df


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", help="run directory or stats_intervals.csv")
    ap.add_argument("--panel", action="append", default=[], help="one chart (see above); repeatable")
    ap.add_argument("--out", help="PNG to write (default RUN/stats_intervals.png)")
    ap.add_argument("--title", help="figure title")
    ap.add_argument("--list", metavar="GLOB", help="print the column names matching GLOB and exit")
    a = ap.parse_args(argv)

    csv, df = load(a.run)
    if a.list is not None:
        for c in df.columns:
            if fnmatch.fnmatchcase(c, a.list):
                print(c)
        return 0
    if not a.panel:
        fail("give at least one --panel (scripts/plot_stats.py --help), or --list GLOB to see the columns")
    panels = [parse_panel(p) for p in a.panel]
    dt = df["t_end_s"] - df["t_start_s"]
    keep = dt > 0
    t_ms = (df["t_start_s"] + df["t_end_s"]) / 2 * 1e3

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 2.6 * len(panels)), sharex=True, squeeze=False)
    for ax, p in zip(axes[:, 0], panels):
        cols = [c for c in df.columns if any(fnmatch.fnmatchcase(c, g) for g in p["globs"])]
        if not cols:
            fail(f"--panel '{','.join(p['globs'])}': matches no column of {csv} (try --list '*')")
        series = {}
        for c in cols:
            y = df[c].astype(float)
            if p["diff"]:
                y = y.diff().fillna(y)
            if p["per"]:
                y = y / (dt * p["per"])
            series[c] = y
        if p["sum"]:
            series = {"+".join(p["globs"]): sum(series.values())}
        for name, y in series.items():
            ax.step(t_ms[keep], y[keep], where="mid", label=name, linewidth=1)
        ax.set_ylabel(p["label"])
        if p["ylim"]:
            ax.set_ylim(*p["ylim"])
        ax.grid(True, alpha=0.3)
        if 1 < len(series) <= 16:
            ax.legend(fontsize=6, ncol=4, loc="best")
    axes[-1, 0].set_xlabel("simulated time (ms)")
    interval_us = float(dt[keep].iloc[0]) * 1e6 if keep.any() else 0
    fig.suptitle(a.title or f"{csv}  ({interval_us:g} us intervals)", fontsize=9)
    fig.tight_layout()
    out = a.out or os.path.join(os.path.dirname(os.path.abspath(csv)), "stats_intervals.png")
    fig.savefig(out, dpi=110)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
