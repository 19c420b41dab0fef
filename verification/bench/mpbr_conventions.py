#!/usr/bin/env python3
"""Mobile-PBR scene conventions common to every Table II run, fitted by full runs (issue 15,
part 4): docs/mpbr-conventions.md.

The paper publishes no placement, lights or screen share for Table II ("FPS varies with the
object's placement and shape (placement not published)"). This scans a grid of such common
values, every point one full `rtlm run mpbr-<mesh>` per Table II mesh with a published rate (at
`at`, the calibrated cost table), and fits ONE set of values for all meshes: the grid point
minimising the sum over meshes of log(model fps / published fps)^2 (a relative error, symmetric
in too fast and too slow). Leave-one-mesh-out: for each mesh, the point fitted on the other five
and that mesh's error there. Full runs, not a surrogate: placement moves the frame time far from
linearly (a linear surrogate in rtlm calibrate was off by 92 % on the bunny).

    scripts/mpbr-conventions                          # the default grid (view_share x max_lights)
    scripts/mpbr-conventions --shares 0.2,0.4 --lights 1,4 --markdown out/c.md --json out/c.json

--json writes the bench schema (docs/performance.md): a row per grid point and mesh (metric fps,
with view_share and max_lights), the fitted point (name `fitted`) and each mesh's leave-one-out
error (metric leave_one_out_error, at the point fitted without it).

Exit codes: 0 ok, 1 a run failed, 2 bad arguments (missing rtlm or assets).
"""
import argparse
import itertools
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor

import benchlib

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
TABLE_II = ["woody", "beetle", "teapot", "fandisk", "stanford-bunny", "horse"]


def published():
    with open(os.path.join(ROOT, "..", "shared", "targets", "published.json")) as f:
        m = json.load(f)["mpbr"]
    out = {}
    for k, v in m["table_ii_fps"].items():
        if isinstance(v, dict) and "fps" in v:
            out[k.replace("_", "-")] = (v["fps"], v.get("triangles"))
    return out


def run(rtlm, assets, mesh, sets, tmp):
    out = os.path.join(tmp, mesh + "-" + "-".join(f"{v}" for v in sets.values()))
    cmd = [rtlm, "run", f"mpbr-{mesh}", "--assets", assets, "--out", out, "--quiet"]
    for k, v in sets.items():
        cmd += ["--set", f"{k}={v}"]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        print(f"mpbr-conventions: {' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}", file=sys.stderr)
        sys.exit(1)
    with open(os.path.join(out, "report.json")) as f:
        return json.load(f)["summary"]["fps"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    benchlib.add_build_args(ap)
    ap.add_argument("--assets", default=os.path.join(ROOT, "scenes", "data", "models"))
    ap.add_argument("--shares", default="0.1,0.15,0.2,0.25,0.3,0.4",
                    help="mpbr.object.view_share values (comma-separated, each in [0.05, 1])")
    ap.add_argument("--lights", default="1,2,3,4", help="mpbr.rt.max_lights values (integers in [1, 64])")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--markdown", default=os.path.join(ROOT, "docs", "mpbr-conventions.md"))
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    a.rtlm = benchlib.rtlm_of(a)
    if not os.access(a.rtlm, os.X_OK):
        print(f"mpbr-conventions: no rtlm at {a.rtlm} (build it: cmake --build --preset release --target rtlm)",
              file=sys.stderr)
        return 2
    for m in TABLE_II:
        if not os.path.exists(os.path.join(a.assets, m + ".obj")):
            print(f"mpbr-conventions: --assets {a.assets}: no {m}.obj", file=sys.stderr)
            return 2
    try:
        shares = [float(x) for x in a.shares.split(",")]
        lights = [int(x) for x in a.lights.split(",")]
    except ValueError as e:
        print(f"mpbr-conventions: --shares/--lights: {e}", file=sys.stderr)
        return 2
    if any(not 0.05 <= s <= 1 for s in shares) or any(not 1 <= n <= 64 for n in lights):
        print("mpbr-conventions: --shares must be in [0.05, 1], --lights in [1, 64]", file=sys.stderr)
        return 2
    pub = published()
    doc = benchlib.start("mpbr-conventions", {"shares": shares, "lights": lights})
    grid = list(itertools.product(shares, lights))
    fps = {}
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(max_workers=max(1, a.jobs)) as ex:
        jobs = {(g, m): ex.submit(run, a.rtlm, a.assets, m,
                                  {"mpbr.object.view_share": g[0], "mpbr.rt.max_lights": g[1]}, tmp)
                for g in grid for m in TABLE_II}
        for i, (k, f) in enumerate(jobs.items()):
            fps[k] = f.result()
            print(f"[{i + 1}/{len(jobs)}] share {k[0][0]} lights {k[0][1]} {k[1]}: {fps[k]:.2f} fps",
                  file=sys.stderr)

    def cost(g, meshes):
        return sum(math.log(fps[(g, m)] / pub[m][0]) ** 2 for m in meshes)

    best = min(grid, key=lambda g: (cost(g, TABLE_II), g))
    loo = {}
    for m in TABLE_II:
        rest = [x for x in TABLE_II if x != m]
        g = min(grid, key=lambda q: (cost(q, rest), q))
        loo[m] = (g, fps[(g, m)] / pub[m][0] - 1)
    inf = {m: fps[(best, m)] / pub[m][0] - 1 for m in TABLE_II}

    # Spearman between triangles and fps at the fitted point.
    def ranks(v):
        order = sorted(range(len(v)), key=lambda i: v[i])
        r = [0.0] * len(v)
        for k, i in enumerate(order):
            r[i] = k
        return r

    tri = [pub[m][1] or 0 for m in TABLE_II]
    def spearman(x, y):
        rx, ry = ranks(x), ranks(y)
        n = len(x)
        return 1 - 6 * sum((p - q) ** 2 for p, q in zip(rx, ry)) / (n * (n * n - 1))
    sp_model = spearman(tri, [fps[(best, m)] for m in TABLE_II])
    sp_pub = spearman(tri, [pub[m][0] for m in TABLE_II])

    commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short=12", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    load = os.getloadavg()[0]
    L = []
    w = L.append
    w("# Mobile-PBR: scene conventions common to every Table II run\n")
    w(f"*Generated by `scripts/mpbr-conventions` (verification/bench/mpbr_conventions.py); do not edit. "
      f"Commit {commit}; {platform.node()} ({os.cpu_count()} cores, load {load:.1f}); "
      f"{len(grid) * len(TABLE_II)} full runs at `at` with the calibrated cost table.*\n")
    w("The paper publishes no placement, screen share or light set for Table II (its note: \"FPS varies with "
      "the object's placement and shape (placement not published)\"). Two such conventions are scanned here, "
      "each **one value for all six meshes**: the object's screen share `mpbr.object.view_share` (its "
      "bounding box's share of the view) and the lights used `mpbr.rt.max_lights` (the brightest of the 3-D "
      "lighting map; each adds a shadow ray per object hit and a background-shadow task per shadow-region "
      "pixel). Fit: the grid point minimising the sum of log(model / published)^2 over the meshes. "
      "Leave-one-out: each mesh predicted at the point fitted on the other five. Full runs, not a surrogate.\n")
    w(f"**Fitted: view_share = {best[0]:g}, max_lights = {best[1]}** (declared defaults 0.4 and 4).\n")
    w("| mesh | triangles | published fps | model fps at the fit | error in the fit | left out: fitted point | left out: error |")
    w("|---|---:|---:|---:|---:|---|---:|")
    for m in TABLE_II:
        g, e = loo[m]
        w(f"| {m} | {pub[m][1] or '-'} | {pub[m][0]:g} | {fps[(best, m)]:.2f} | {100 * inf[m]:+.0f} % | "
          f"share {g[0]:g}, lights {g[1]} | **{100 * e:+.0f} %** |")
    le = [abs(e) for _, e in loo.values()]
    w("")
    w(f"Leave-one-out |error|: median {100 * statistics.median(le):.0f} %, worst {100 * max(le):.0f} % "
      f"(goal: every mesh within 15 %: {'met' if max(le) <= 0.15 else 'not met'}). Ordering: Spearman between "
      f"triangles and fps {sp_model:+.2f} in the model at the fit, {sp_pub:+.2f} in Table II.\n")
    w("Model fps over the grid (rows: view_share, max_lights; columns: meshes):\n")
    w("| share | lights | " + " | ".join(TABLE_II) + " | sum log^2 |")
    w("|---:|---:|" + "---:|" * (len(TABLE_II) + 1))
    for g in grid:
        w(f"| {g[0]:g} | {g[1]} | " + " | ".join(f"{fps[(g, m)]:.2f}" for m in TABLE_II) +
          f" | {cost(g, TABLE_II):.2f} |")
    w("| published | | " + " | ".join(f"{pub[m][0]:g}" for m in TABLE_II) + " | |")
    w("")
    w("What it says: a smaller object and fewer lights shrink every mesh's work alike, so one common value "
      "can move the level but not the spread. Table II's rates span 6x between woody and the bunny; the "
      "model's span follows the object's screen coverage and the shape's shadow region instead "
      "(docs/mpbr-budget.md), so the meshes the fit cannot reach stay far off whichever five it is fitted on. "
      "Closing that needs the per-mesh cost to grow with the triangle count as the chip's does, which no "
      "common convention gives.\n")
    with open(a.markdown, "w") as f:
        f.write("\n".join(L))
    if a.json:
        for g in grid:
            for m in TABLE_II:
                benchlib.row(doc, m, "fps", fps[(g, m)], "fps", view_share=g[0], max_lights=g[1],
                             published=pub[m][0])
        benchlib.row(doc, "fitted", "view_share", best[0], "share")
        benchlib.row(doc, "fitted", "max_lights", best[1], "lights")
        for m, (g, e) in loo.items():
            benchlib.row(doc, m, "leave_one_out_error", e, "ratio", view_share=g[0], max_lights=g[1])
        benchlib.write(doc, a.json)
    print(f"wrote {a.markdown}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
