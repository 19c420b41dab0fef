#!/usr/bin/env python3
"""Charts from a sweep database (scripts/sweep.py; docs/sweeps.md).

    plot_sweep.py DB line --x cell.spes --y summary.pipeline.throughput_fps \\
        --group cell.chips --out docs/img/tre-spes.png
    plot_sweep.py DB heatmap --x mpbr.array.cols --y mpbr.array.rows --z fps --out heat.png

--x, --y and --z take a column name of the `points` table (a parameter such as `cell.spes`,
a report metric such as `summary.fps`) or an SQL expression over columns
(`cell.chips*cell.spes`, `1/summary.energy_per_frame_j`); column names need no quotes.
--group draws one line per value (or value combination) of the named columns; --relative-to X
divides each line by its value at x = X. Only points
with status 'ok' are drawn; --where adds an SQL condition. Points that share x (and group)
are aggregated with --agg (default mean). --data writes the plotted numbers as CSV.
Exit codes: 0 ok, 2 usage error (unknown column, empty selection).
"""
import argparse
import difflib
import math
import os
import re
import sqlite3
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

TOKEN = re.compile(r"(\"[^\"]*\"|'[^']*')|(?<![\w.])([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z0-9_]+)*)")


class PlotError(Exception):
    pass


def sql_of(expr, columns, what):
    """expr with every column name in it double-quoted (names hold dots)."""
    if expr in columns:
        return f'"{expr}"'

    def sub(m):
        if m.group(1):
            return m.group(1)
        name = m.group(2)
        if name in columns:
            return f'"{name}"'
        if "." in name:
            hint = difflib.get_close_matches(name, columns, 1)
            raise PlotError(f"{what}: no column '{name}'" +
                            (f" (did you mean '{hint[0]}'?)" if hint else "") +
                            " (sweep.py --export-csv lists the columns)")
        return name
    return TOKEN.sub(sub, expr)


def connect(db):
    """The database, or a CSV that sweep.py --export-csv wrote, loaded as table `points`."""
    if not db.endswith(".csv"):
        return sqlite3.connect(db)
    con = sqlite3.connect(":memory:")
    try:
        pd.read_csv(db, float_precision="round_trip").to_sql("points", con, index=False)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, ValueError) as e:
        raise PlotError(f"{db}: not a sweep CSV: {e}")
    return con


def query(db, args, exprs):
    """A DataFrame with one column per (label, expression), plus the group columns."""
    con = connect(db)
    columns = [r[1] for r in con.execute("PRAGMA table_info(points)")]
    if not columns:
        raise PlotError(f"{db}: no points table (is this a sweep database?)")
    sel = []
    for i, (what, e) in enumerate(exprs):
        sel.append(f"{sql_of(e, columns, what)} AS c{i}")
    groups = args.group or []
    for i, g in enumerate(groups):
        if g not in columns:
            hint = difflib.get_close_matches(g, columns, 1)
            raise PlotError(f"--group: no column '{g}'" +
                            (f" (did you mean '{hint[0]}'?)" if hint else ""))
        sel.append(f'"{g}" AS g{i}')
    where = [] if args.all else ["status = 'ok'"]
    params = []
    if args.sweep:
        where.append("sweep = ?")
        params.append(args.sweep)
    if args.where:
        where.append(f"({sql_of(args.where, columns, '--where')})")
    sql = f"SELECT {', '.join(sel)} FROM points" + (f" WHERE {' AND '.join(where)}"
                                                    if where else "")
    try:
        df = pd.read_sql_query(sql, con, params=params)
    except (sqlite3.OperationalError, pd.errors.DatabaseError) as e:
        msg = str(e)
        m = re.search(r"no such column: (\S+)", msg)
        if m:
            hint = difflib.get_close_matches(m.group(1), columns, 1)
            msg = f"no column '{m.group(1)}'" + (f" (did you mean '{hint[0]}'?)" if hint else "")
        raise PlotError(f"{db}: {msg}")
    finally:
        con.close()
    for c in df.columns:
        num = pd.to_numeric(df[c], errors="coerce")
        if num.notna().sum() == df[c].notna().sum():
            df[c] = num
    names = [f"c{i}" for i in range(len(exprs))]
    df = df.dropna(subset=names)
    if df.empty:
        raise PlotError(f"{db}: no points with all of {', '.join(e for _, e in exprs)} "
                        f"(status ok{', ' + args.where if args.where else ''})")
    return df, [f"g{i}" for i in range(len(groups))]


def agg(frame, keys, cols, how):
    return frame.groupby(keys, dropna=False)[cols].agg(how).reset_index()


def fmt(v):
    if isinstance(v, float) and v.is_integer():
        return str(int(v))
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def line(args):
    exprs = [("--x", args.x)] + [("--y", y) for y in args.y]
    df, gcols = query(args.db, args, exprs)
    ycols = [f"c{i}" for i in range(1, len(exprs))]
    data = agg(df, gcols + ["c0"], ycols, args.agg).sort_values(gcols + ["c0"])
    if args.relative_to is not None:
        # each line divided by its own value at x = relative_to
        parts = []
        for _, part in (data.groupby(gcols, dropna=False) if gcols else [((), data)]):
            ref = part[np.isclose(part["c0"].astype(float), args.relative_to)]
            if ref.empty:
                raise PlotError(f"--relative-to {args.relative_to}: a line has no point there")
            part = part.copy()
            for yc in ycols:
                part[yc] = part[yc] / float(ref[yc].iloc[0])
            parts.append(part)
        data = pd.concat(parts)
    fig, ax = plt.subplots(figsize=(args.width, args.height))
    groups = data.groupby(gcols, dropna=False) if gcols else [((), data)]
    for gval, part in groups:
        gval = gval if isinstance(gval, tuple) else (gval,)
        glabel = ", ".join(f"{g}={fmt(v)}" for g, v in zip(args.group or [], gval))
        for yc, yname in zip(ycols, args.y):
            label = ", ".join(s for s in (yname if len(args.y) > 1 else "", glabel) if s)
            ax.plot(part["c0"], part[yc], marker="o", label=label or None,
                    linestyle="none" if args.points else "-")
    ax.set_xlabel(args.xlabel or args.x)
    ax.set_ylabel(args.ylabel or (args.y[0] if len(args.y) == 1 else ""))
    if args.logx:
        ax.set_xscale("log")
    if args.logy:
        ax.set_yscale("log")
    if args.ymin is not None:
        ax.set_ylim(bottom=args.ymin)
    if len(args.y) > 1 or gcols:
        ax.legend(fontsize="small")
    ax.grid(True, alpha=0.3)
    ax.set_title(args.title or "")
    save(fig, args.out)
    if args.data:
        out = data.rename(columns=dict([("c0", args.x)] + list(zip(ycols, args.y)) +
                                       list(zip(gcols, args.group or []))))
        out = out[[args.x] + (args.group or []) + args.y]
        out.to_csv(args.data, index=False)


def heatmap(args):
    if not args.z:
        raise PlotError("heatmap: give --z (the colour)")
    if len(args.y) != 1:
        raise PlotError("heatmap: give one --y")
    df, _ = query(args.db, args, [("--x", args.x), ("--y", args.y[0]), ("--z", args.z)])
    piv = df.pivot_table(index="c1", columns="c0", values="c2", aggfunc=args.agg)
    piv = piv.sort_index().sort_index(axis=1)
    fig, ax = plt.subplots(figsize=(args.width, args.height))
    z = piv.to_numpy(dtype=float)
    shown = np.log10(z) if args.logz else z
    im = ax.imshow(np.ma.masked_invalid(shown), origin="lower", aspect="auto",
                   cmap=args.cmap)
    ax.set_xticks(range(len(piv.columns)), [fmt(v) for v in piv.columns])
    ax.set_yticks(range(len(piv.index)), [fmt(v) for v in piv.index])
    ax.set_xlabel(args.xlabel or args.x)
    ax.set_ylabel(args.ylabel or args.y[0])
    cb = fig.colorbar(im, ax=ax)
    cb.set_label((f"log10 {args.zlabel or args.z}") if args.logz else (args.zlabel or args.z))
    if not args.no_annotate and z.size <= 400:
        finite = shown[np.isfinite(shown)]
        mid = (finite.min() + finite.max()) / 2 if finite.size else 0
        for i in range(z.shape[0]):
            for j in range(z.shape[1]):
                if math.isfinite(z[i, j]):
                    ax.text(j, i, f"{z[i, j]:.3g}", ha="center", va="center", fontsize=7,
                            color="white" if shown[i, j] < mid else "black")
    ax.set_title(args.title or "")
    save(fig, args.out)
    if args.data:
        piv.index.name = f"{args.y[0]} \\ {args.x}"
        piv.to_csv(args.data)


def save(fig, out):
    d = os.path.dirname(out)
    if d:
        os.makedirs(d, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    print(f"plot_sweep: wrote {out}", file=sys.stderr)


def main(argv=None):
    ap = argparse.ArgumentParser(description="Line charts and heat maps from a sweep database.")
    ap.add_argument("db", help="the sweep's results.sqlite, or a CSV that sweep.py --export-csv "
                               "wrote")
    ap.add_argument("kind", choices=["line", "heatmap"])
    ap.add_argument("--x", required=True, help="column or expression on the x axis")
    ap.add_argument("--y", required=True, action="append",
                    help="column or expression on the y axis (line: repeatable)")
    ap.add_argument("--z", help="heatmap: the colour")
    ap.add_argument("--group", action="append", help="line: one line per value of this column "
                                                     "(repeatable)")
    ap.add_argument("--where", help="an SQL condition on the points (column names unquoted)")
    ap.add_argument("--sweep", help="only the points of this sweep name")
    ap.add_argument("--all", action="store_true", help="also failed points")
    ap.add_argument("--agg", default="mean", choices=["mean", "median", "min", "max"],
                    help="how points with the same x (and group, or cell) combine")
    ap.add_argument("--logx", action="store_true")
    ap.add_argument("--logy", action="store_true")
    ap.add_argument("--logz", action="store_true", help="heatmap: log10 colour scale")
    ap.add_argument("--ymin", type=float, help="line: lower y limit (e.g. 0)")
    ap.add_argument("--points", action="store_true",
                    help="line: markers only, no lines (a scatter, e.g. for random samples)")
    ap.add_argument("--relative-to", type=float, metavar="X",
                    help="line: divide each line by its own value at x = X")
    ap.add_argument("--cmap", default="viridis")
    ap.add_argument("--no-annotate", action="store_true", help="heatmap: no values in cells")
    ap.add_argument("--title")
    ap.add_argument("--xlabel")
    ap.add_argument("--ylabel")
    ap.add_argument("--zlabel")
    ap.add_argument("--width", type=float, default=6.4, help="inches")
    ap.add_argument("--height", type=float, default=4.2, help="inches")
    ap.add_argument("--out", required=True, help="PNG (or any format matplotlib writes)")
    ap.add_argument("--data", help="also write the plotted numbers as CSV")
    args = ap.parse_args(argv)
    try:
        if not os.path.exists(args.db):
            raise PlotError(f"{args.db}: no such database")
        if args.kind == "line":
            if args.z:
                raise PlotError("line: --z is for heatmap")
            line(args)
        else:
            if args.group:
                raise PlotError("heatmap: --group is for line")
            heatmap(args)
    except PlotError as e:
        print(f"plot_sweep: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
