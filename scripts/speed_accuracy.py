#!/usr/bin/env python3
"""Speed versus accuracy of RenderTLM's fidelity levels, and the measured bounds of `auto`.

Runs built-in scenes (and a few probe variants the auto classes need) at every configuration
of component levels each platform offers, and `lt` with temporal-decoupling quanta from
100 ns to 100 us; takes each run's frame-time error relative to the most detailed
configuration and its host time per frame; then runs `--fidelity auto --tolerance E` at a
few tolerances and checks that auto meets each tolerance and how close it lands to the
cheapest configuration that does.

Writes
  docs/data/speed-accuracy.json, docs/data/speed-accuracy.csv   the table (every run)
  docs/img/speed-accuracy.png                                   the chart
  models/platforms/fidelity_bounds.json                         the bounds auto loads
  docs/speed-accuracy.md (the generated table between its BEGIN/END markers)

The bounds are measurements: after a change of cost tables (calibration) or models, rerun
  .venv/bin/python scripts/speed_accuracy.py
then rebuild (the bounds file is embedded in rtlm) and commit the diff. --quick runs a subset.
"""
from __future__ import annotations

import argparse
import csv
import datetime as dt
import json
import os
import platform as pyplatform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# Published figures (copied from ../shared/targets/published.json, with their sources).
#  TRE: B. Minor, G. Fossum, V. To, "Terrain Rendering Engine (TRE): Cell Broadband Engine
#  Optimized Real-time Ray-caster", IBM white paper, May 2005: relative image rate, G5 2.0 GHz
#  (VMX, one thread) = 1; Cell 2.4 GHz uniprocessor 36; Cell 3.2 GHz uniprocessor 50 (a
#  reading of the paper's table).
TRE_RELATIVE_RATE = {2_400_000_000: 36.0, 3_200_000_000: 50.0}
#  Mobile-PBR: S. Guo et al., "Mobile-PBR ...", IEEE JSSC 60(1):125-135, 2025, Table II (IR-RT
#  frame rate per object; placement not published, excludes off-chip reloading).
MPBR_TABLE_II_FPS = {"beetle": 66, "teapot": 23, "fandisk": 22, "stanford-bunny": 13, "horse": 22, "woody": 79}

SLOW_RUN_S = 4.0  # runs slower than this (wall) are not repeated
QUANTA = ["100 ns", "1 us", "10 us", "100 us"]
DEFAULT_QUANTUM = "1 us"
QUANTUM_PARAM = {"example": "example.generator.quantum", "cell": "cell.spe.quantum", "tre": "cell.spe.quantum"}


def configs(platform: str) -> list[dict]:
    """Configurations of component levels a platform offers; the first is the reference."""
    if platform == "example":
        lv = lambda l: {"traffic": l}  # noqa: E731
        return [dict(name="at", levels=lv("at"), fidelity="at", sets=[]),
                dict(name="lt", levels=lv("lt"), fidelity="lt", sets=[]),
                dict(name="functional", levels=lv("functional"), fidelity="functional", sets=[])]
    if platform in ("cell", "tre"):
        lv = lambda c, i: {"cores": c, "interconnect": i}  # noqa: E731
        return [dict(name="at", levels=lv("at", "at"), fidelity="at", sets=[]),
                dict(name="at+ic-lt", levels=lv("at", "lt"), fidelity="at", sets=["cell.interconnect.fidelity=lt"]),
                dict(name="lt", levels=lv("lt", "lt"), fidelity="lt", sets=[]),
                dict(name="functional", levels=lv("functional", "functional"), fidelity="functional", sets=[])]
    if platform == "mpbr":
        lv = lambda l: {"schedule": l}  # noqa: E731
        return [dict(name=l, levels=lv(l), fidelity=l, sets=[]) for l in ("cycle", "at", "lt", "functional")]
    raise SystemExit(f"speed_accuracy: no configurations for platform '{platform}'")


def scene_class(platform: str, p: dict) -> str:
    """The auto class of a run, from its report's parameters (mirrors the platforms' code)."""
    if platform == "example":
        return "example/single" if p["example.generators"] == 1 else "example/shared"
    if platform == "cell":
        pat = p["cell.traffic.pattern"]
        active = p["cell.spes"] * (1 if pat == "far-memory" else p["cell.chips"])
        return f"cell/{pat}/{'single' if active == 1 else 'multi'}"
    if platform == "tre":
        ray = max(1, p["cell.spes"] * p["cell.chips"] - 1)
        return f"tre/{p['cell.chips']}chip/{'one-ray-spe' if ray == 1 else 'multi'}"
    if platform == "mpbr":
        g, m = p["mpbr.sched.grts"], p["mpbr.sched.gmac"]
        sched = "grts+gmac" if g and m else "baseline" if not g and not m else "grts" if g else "gmac"
        if p["mpbr.workload.source"] == "rt":
            return f"mpbr/rt/{sched}"
        return f"mpbr/synthetic-{p['mpbr.workload.shape']}/{sched}"
    raise ValueError(platform)


def frame_time(rep: dict) -> float:
    s = rep.get("summary", {})
    if rep["platform"] == "tre":
        return float(s["pipeline"]["frame_interval_s"])  # the pipeline's throughput interval
    if rep["platform"] == "mpbr":
        return float(s.get("frame_time_s", 0.0))
    return float(rep["sim_time_per_frame_s"])


def published(rep: dict, scene: str) -> tuple[str, float, float] | None:
    """(what, published value, model value) where the paper gives a figure for this scene."""
    s = rep.get("summary", {})
    if rep["platform"] == "tre":
        hz = int(s.get("clock_hz", 0))
        if hz in TRE_RELATIVE_RATE and s.get("relative_rate_vs_g5") is not None:
            return ("TRE relative image rate vs G5", TRE_RELATIVE_RATE[hz], float(s["relative_rate_vs_g5"]))
    if rep["platform"] == "mpbr" and scene.startswith("mpbr-") and scene[5:] in MPBR_TABLE_II_FPS:
        if s.get("fps"):
            return ("Mobile-PBR Table II fps", float(MPBR_TABLE_II_FPS[scene[5:]]), float(s["fps"]))
    return None


def list_scenes(rtlm: Path) -> list[tuple[str, str]]:
    out = subprocess.run([str(rtlm), "list"], check=True, capture_output=True, text=True).stdout
    scenes, on = [], False
    for line in out.splitlines():
        if line.startswith("Scenes:"):
            on = True
            continue
        if on and line.startswith("  "):
            name, plat = line.split()[0], line.split()[1].strip("()")
            scenes.append((name, plat))
        elif on and line.strip() and not line.startswith("  "):
            on = False
    return scenes


# Representative subsets (the full set of meshes costs ~1 min each at every level).
QUICK_SCENES = ["example", "example-single", "example-contended", "cell-memory", "cell-ring", "tre-default",
                "mpbr-synthetic", "mpbr-baseline"]
# Of the eleven Table II meshes, three with published frame rates spanning the triangle counts.
FULL_MESHES = {"beetle", "teapot", "horse"}
SYNTHETIC_MPBR = ("mpbr-synthetic", "mpbr-baseline", "mpbr-bimodal")
# Probe variants: classes no built-in scene covers (one SPE; one ray SPE; two chips).
PROBES = [
    dict(scene="cell-memory", label="cell-memory/1spe", sets=["cell.spes=1"]),
    dict(scene="cell-smp", label="cell-smp/1spe", sets=["cell.spes=1"]),
    dict(scene="tre-default", label="tre-default/2spe", sets=["cell.spes=2"]),
    dict(scene="tre-default", label="tre-default/2chip", sets=["cell.chips=2"], frames=2),
]
QUICK_PROBES = ["cell-memory/1spe"]
# Left out of the default set: tre-benchmark takes ~130 s per run at lt on this machine (7455x8005
# map, 1280x720); run it with --scenes tre-benchmark.
EXCLUDED = {"tre-benchmark"}


class Runner:
    def __init__(self, rtlm: Path, work: Path, assets: list[str], verbose: bool):
        self.rtlm, self.work, self.assets, self.verbose = rtlm, work, assets, verbose
        self.n = 0
        self.last_wall = 0.0

    def command(self, scene, fidelity, frames, sets, tolerance=None):
        cmd = [str(self.rtlm), "run", scene, "--fidelity", fidelity, "--frames", str(frames), "-q"]
        if tolerance is not None:
            cmd += ["--tolerance", repr(tolerance)]
        for s in sets:
            cmd += ["--set", s]
        for a in self.assets:
            cmd += ["--assets", a]
        return cmd

    def run(self, scene, fidelity, frames, sets, tolerance=None, env=None):
        self.n += 1
        out = self.work / f"run{self.n:04d}"
        cmd = self.command(scene, fidelity, frames, sets, tolerance) + ["--out", str(out)]
        t0 = time.monotonic()
        r = subprocess.run(cmd, capture_output=True, text=True, env=env)
        if r.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed ({r.returncode}): {r.stderr.strip()}")
        rep = json.loads((out / "report.json").read_text())
        if self.verbose:
            print(f"  {scene} {fidelity} {' '.join(sets)} tol={tolerance}: {time.monotonic() - t0:.1f} s",
                  file=sys.stderr)
        shutil.rmtree(out, ignore_errors=True)
        self.last_wall = time.monotonic() - t0
        return rep, cmd


def display_cmd(cmd: list[str]) -> str:
    c = ["rtlm"] + [x for x in cmd[1:]]
    return " ".join(f"'{x}'" if " " in x else x for x in c)


def measure(runner: Runner, case: dict, cfg: dict, frames: int, repeat: int, quantum: str | None) -> dict:
    sets = list(case["sets"]) + list(cfg["sets"])
    if quantum is not None:
        sets.append(f"{QUANTUM_PARAM[case['platform']]}={quantum}")
    hosts, builds, ft, rep, cmd = [], [], None, None, None
    for k in range(repeat):
        if k > 0 and runner.last_wall > SLOW_RUN_S:
            break  # a slow run is its own median: its host time is large against the noise
        rep, cmd = runner.run(case["scene"], cfg["fidelity"], frames, sets)
        t = frame_time(rep)
        if ft is not None and t != ft:
            raise RuntimeError(f"{case['label']} {cfg['name']}: frame time {t} != {ft} on a repeat (not deterministic)")
        ft = t
        hosts.append(float(rep["host_run_s_per_frame"]))
        builds.append(float(rep["host_build_s"]))
    row = dict(scene=case["label"], platform=case["platform"], scene_class=scene_class(case["platform"], rep["params"]),
               config=cfg["name"] + (f" q={quantum}" if quantum and quantum != DEFAULT_QUANTUM else ""),
               levels=cfg["levels"], quantum=quantum, frames=frames, frame_time_s=ft,
               host_s_per_frame=min(hosts), host_build_s=min(builds),
               command=display_cmd(cmd), bound_entry=quantum in (None, DEFAULT_QUANTUM))
    pub = published(rep, case["scene"])
    if pub:
        row.update(published_what=pub[0], published=pub[1], model_figure=pub[2],
                   published_error=abs(pub[2] - pub[1]) / pub[1])
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rtlm", default=str(ROOT / "build/release/rtlm"), help="the rtlm binary")
    ap.add_argument("--assets", action="append", default=None,
                    help="folder with the Table II meshes (default scenes/data/models, the repository's)")
    ap.add_argument("--quick", action="store_true", help="a subset of scenes, one repeat, two tolerances")
    ap.add_argument("--scenes", help="comma-separated scenes or probe labels instead of the default set")
    ap.add_argument("--repeat", type=int, help="runs per point; the host time is their minimum (load only adds time; "
                                               "default 3, quick 1)")
    ap.add_argument("--frames", type=int, help="frames per run (default: the scene's, at most 3; tre at least 2)")
    ap.add_argument("--quanta", help="comma-separated lt quanta (default 100 ns,1 us,10 us,100 us)")
    ap.add_argument("--tolerances", help="comma-separated auto tolerances (default 0.001,0.01,0.05,0.2)")
    ap.add_argument("--out-dir", help="writes data/, img/ and the .md table here (default docs/; with --quick "
                                      "build/speed-accuracy-quick/)")
    ap.add_argument("--bounds-out", help="the bounds file to write (default models/platforms/fidelity_bounds.json, "
                                         "auto's input: rebuild rtlm after; with --quick OUT_DIR/fidelity_bounds.json, "
                                         "so a subset never replaces the full measurement)")
    ap.add_argument("--no-chart", action="store_true", help="skip the PNG (tests)")
    ap.add_argument("-v", "--verbose", action="store_true")
    a = ap.parse_args()

    if a.out_dir is None:
        a.out_dir = str(ROOT / ("build/speed-accuracy-quick" if a.quick else "docs"))
    if a.bounds_out is None:
        a.bounds_out = str(Path(a.out_dir) / "fidelity_bounds.json") if a.quick else str(
            ROOT / "models/platforms/fidelity_bounds.json")
    rtlm = Path(a.rtlm).resolve()
    if not rtlm.exists():
        print(f"speed_accuracy: {rtlm} not found (build it: cmake --build build/release --target rtlm)", file=sys.stderr)
        return 2
    assets = a.assets if a.assets is not None else [str(ROOT / "scenes/data/models")]
    repeat = a.repeat or (1 if a.quick else 3)
    quanta = [q.strip() for q in a.quanta.split(",")] if a.quanta else QUANTA
    tolerances = [float(t) for t in a.tolerances.split(",")] if a.tolerances else (
        [0.005, 0.05] if a.quick else [0.001, 0.01, 0.05, 0.2])
    for t in tolerances:
        if not 0 <= t <= 1:
            print(f"speed_accuracy: tolerance {t} outside [0, 1]", file=sys.stderr)
            return 2

    builtin = list_scenes(rtlm)
    plat_of = dict(builtin)
    cases = []
    for name, plat in builtin:
        if name in EXCLUDED:
            continue
        mesh = name.startswith("mpbr-") and name not in ("mpbr-default", "mpbr-spheres") + SYNTHETIC_MPBR
        if mesh and (name[5:] not in FULL_MESHES or not assets):
            continue  # a representative subset; the mesh scenes need --assets
        cases.append(dict(scene=name, label=name, platform=plat, sets=[]))
    for p in PROBES:
        cases.append(dict(p, platform=plat_of[p["scene"]]))
    if a.scenes:
        want = [s.strip() for s in a.scenes.split(",")]
        known = {c["label"]: c for c in cases}
        for w in want:
            if w not in known and w in plat_of:
                known[w] = dict(scene=w, label=w, platform=plat_of[w], sets=[])
        missing = [w for w in want if w not in known]
        if missing:
            print(f"speed_accuracy: unknown scenes {missing}; known: {sorted(known)}", file=sys.stderr)
            return 2
        cases = [known[w] for w in want]
    elif a.quick:
        cases = [c for c in cases if c["label"] in QUICK_SCENES + QUICK_PROBES]
    default_frames = {}
    for line in subprocess.run([str(rtlm), "list"], capture_output=True, text=True).stdout.splitlines():
        if line.startswith("  ") and "frame(s) by default" in line:
            default_frames[line.split()[0]] = int(line.rsplit(",", 1)[1].split()[0])

    work = Path(tempfile.mkdtemp(prefix="speed-accuracy-"))
    runner = Runner(rtlm, work, assets, a.verbose)
    started = time.time()
    rows = []
    try:
        for case in cases:
            plat = case["platform"]
            frames = a.frames or case.get("frames") or min(3, default_frames.get(case["scene"], 1))
            if plat == "tre":
                frames = max(2, frames)  # the pipeline interval needs two deliveries
            if plat == "mpbr" and case["scene"] not in SYNTHETIC_MPBR:
                frames = 1  # a ray-traced scene is static: every frame runs the same tasks
            print(f"[speed_accuracy] {case['label']} ({plat}, {frames} frames)", file=sys.stderr)
            crow = []
            for cfg in configs(plat):
                if plat in QUANTUM_PARAM and cfg["name"] == "lt":
                    for q in quanta:
                        crow.append(measure(runner, case, cfg, frames, repeat, q))
                    if DEFAULT_QUANTUM not in quanta:
                        crow.append(measure(runner, case, cfg, frames, repeat, DEFAULT_QUANTUM))
                else:
                    crow.append(measure(runner, case, cfg, frames, repeat, None))
            ref = crow[0]
            for r in crow:
                r["reference"] = ref["config"]
                r["error"] = abs(r["frame_time_s"] - ref["frame_time_s"]) / ref["frame_time_s"] if ref[
                    "frame_time_s"] > 0 else 0.0
                r["host_ratio"] = r["host_s_per_frame"] / ref["host_s_per_frame"] if ref["host_s_per_frame"] > 0 else 1.0
            rows += crow

        # ---- The bounds: per class and configuration, the worst error and the median cost.
        classes: dict[str, dict] = {}
        for r in rows:
            if not r["bound_entry"]:
                continue
            c = classes.setdefault(r["scene_class"], dict(platform=r["platform"], reference=None, configs={}))
            if r["config"] == r["reference"]:
                c["reference"] = r["levels"]
            key = json.dumps(r["levels"], sort_keys=True)
            c["configs"].setdefault(key, []).append(r)
        bounds = {
            "about": "Measured frame-time error bounds of each configuration of component levels, per scene "
                     "class, read by `rtlm run --fidelity auto --tolerance E` (models/platforms/auto_fidelity.hpp). "
                     "error = worst |t - t_ref| / t_ref over the scenes of the class (t: frame time; t_ref: the "
                     "reference, most detailed configuration); host_ratio = median host time per frame / the "
                     "reference's. Generated; do not edit by hand.",
            "regenerate": ".venv/bin/python scripts/speed_accuracy.py (then rebuild rtlm: the file is embedded); "
                          "calibration changes the cost tables, so rerun after it",
            "generated": {"date": dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
                          "command": "scripts/speed_accuracy.py " + " ".join(sys.argv[1:]),
                          "commit": git_commit(), "machine": machine(), "repeat": repeat,
                          "quantum": f"lt entries at the default quantum ({DEFAULT_QUANTUM})"},
            "classes": {},
        }
        for name in sorted(classes):
            c = classes[name]
            entries = []
            for key, rs in c["configs"].items():
                worst = max(rs, key=lambda r: r["error"])
                entries.append({"levels": rs[0]["levels"], "error": worst["error"],
                                "host_ratio": statistics.median(r["host_ratio"] for r in rs),
                                "scenes": sorted({r["scene"] for r in rs}), "command": worst["command"]})
            entries.sort(key=lambda e: -e["host_ratio"])
            bounds["classes"][name] = {"platform": c["platform"], "reference": c["reference"], "configs": entries}
        bounds_path = Path(a.bounds_out)
        bounds_path.parent.mkdir(parents=True, exist_ok=True)
        bounds_path.write_text(json.dumps(bounds, indent=2) + "\n")

        # ---- auto at a few tolerances, with the new bounds (RTLM_FIDELITY_BOUNDS: no rebuild).
        env = dict(os.environ, RTLM_FIDELITY_BOUNDS=str(bounds_path.resolve()))
        autos, failures = [], []
        for case in cases:
            crows = [r for r in rows if r["scene"] == case["label"]]
            ref = crows[0]
            for tol in tolerances:
                hosts, rep, cmd = [], None, None
                for k in range(repeat):
                    if k > 0 and runner.last_wall > SLOW_RUN_S:
                        break
                    rep, cmd = runner.run(case["scene"], "auto", ref["frames"], case["sets"], tolerance=tol, env=env)
                    hosts.append(float(rep["host_run_s_per_frame"]))
                fa = rep["fidelity_auto"]
                if fa["scene_class"] != ref["scene_class"]:
                    raise RuntimeError(f"{case['label']}: rtlm says class {fa['scene_class']}, the script "
                                       f"{ref['scene_class']} (scene_class() is out of step with the platform)")
                t = frame_time(rep)
                err = abs(t - ref["frame_time_s"]) / ref["frame_time_s"] if ref["frame_time_s"] > 0 else 0.0
                levels = {k: v["level"] for k, v in fa["components"].items()}
                # The cheapest configuration of this scene that meets the tolerance (an oracle).
                ok = [r for r in crows if r["bound_entry"] and r["error"] <= tol]
                best = min(ok, key=lambda r: r["host_s_per_frame"])
                host = min(hosts)
                a_row = dict(scene=case["label"], platform=case["platform"], scene_class=ref["scene_class"],
                             tolerance=tol, levels=levels, bound=fa["bound"], error=err, frame_time_s=t,
                             host_s_per_frame=host, host_ratio=host / ref["host_s_per_frame"],
                             cheapest_within=best["config"], cheapest_host_s=best["host_s_per_frame"],
                             vs_cheapest=host / best["host_s_per_frame"] if best["host_s_per_frame"] > 0 else 1.0,
                             meets=err <= tol, command=display_cmd(cmd))
                autos.append(a_row)
                if not a_row["meets"]:
                    failures.append(a_row)
    finally:
        shutil.rmtree(work, ignore_errors=True)

    out = Path(a.out_dir)
    (out / "data").mkdir(parents=True, exist_ok=True)
    meta = {"generated": bounds["generated"], "seconds": round(time.time() - started, 1),
            "published": {"tre_relative_rate_vs_g5": {str(k): v for k, v in TRE_RELATIVE_RATE.items()},
                          "mpbr_table_ii_fps": MPBR_TABLE_II_FPS,
                          "sources": {"tre": "Minor, Fossum, To, TRE white paper, IBM 2005 (relative image rate table)",
                                      "mpbr": "Guo et al., Mobile-PBR, IEEE JSSC 60(1) 2025, Table II"}}}
    (out / "data/speed-accuracy.json").write_text(json.dumps({"meta": meta, "runs": rows, "auto": autos}, indent=1) + "\n")
    fields = ["scene", "platform", "scene_class", "config", "levels", "quantum", "frames", "frame_time_s", "error",
              "host_s_per_frame", "host_ratio", "host_build_s", "published_what", "published", "model_figure",
              "published_error", "command"]
    with open(out / "data/speed-accuracy.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow(dict(r, levels=";".join(f"{k}={v}" for k, v in r["levels"].items())))
    with open(out / "data/speed-accuracy-auto.csv", "w", newline="") as f:
        af = ["scene", "scene_class", "tolerance", "levels", "bound", "error", "meets", "host_s_per_frame",
              "host_ratio", "cheapest_within", "vs_cheapest", "command"]
        w = csv.DictWriter(f, fieldnames=af, extrasaction="ignore")
        w.writeheader()
        for r in autos:
            w.writerow(dict(r, levels=";".join(f"{k}={v}" for k, v in r["levels"].items())))
    update_markdown(out / "speed-accuracy.md", rows, autos, meta)
    if not a.no_chart:
        chart(rows, autos, out / "img/speed-accuracy.png")
    print(f"[speed_accuracy] {len(rows)} runs, {len(autos)} auto runs in {meta['seconds']} s; wrote "
          f"{out / 'data/speed-accuracy.json'}, {bounds_path}", file=sys.stderr)
    for r in failures:
        print(f"speed_accuracy: auto missed its tolerance: {r['scene']} tol {r['tolerance']}: error {r['error']:.3g} "
              f"({r['command']})", file=sys.stderr)
    return 1 if failures else 0


def git_commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def machine() -> str:
    cpu = "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"{pyplatform.node()}: {cpu}, {os.cpu_count()} cores, load {load:.1f} at start, Python {pyplatform.python_version()}"


def fmt_e(x: float) -> str:
    return "0 (exact)" if x == 0 else f"{x:.2e}"


def update_markdown(path: Path, rows, autos, meta) -> None:
    """Replaces the text between the BEGIN/END markers of docs/speed-accuracy.md (creates a stub)."""
    lines = [f"Generated {meta['generated']['date']} by `{meta['generated']['command']}` at commit "
             f"{meta['generated']['commit']} on {meta['generated']['machine']} ({meta['seconds']} s).", "",
             "| scene | class | configuration | frame time (s) | error vs reference | host s/frame | x reference "
             "| vs published |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        pub = f"{r['model_figure']:.3g} vs {r['published']:g} ({r['published_error']:.0%})" if "published" in r else ""
        lines.append(f"| {r['scene']} | {r['scene_class']} | {r['config']} | {r['frame_time_s']:.6g} | "
                     f"{fmt_e(r['error'])} | {r['host_s_per_frame']:.3g} | {r['host_ratio']:.3g} | {pub} |")
    lines += ["", "Auto (`--fidelity auto --tolerance E`):", "",
              "| scene | E | chosen | bound | measured error | meets | host s/frame | cheapest within E | "
              "auto / cheapest |", "|---|---|---|---|---|---|---|---|---|"]
    for r in autos:
        ch = ", ".join(f"{k}={v}" for k, v in r["levels"].items())
        lines.append(f"| {r['scene']} | {r['tolerance']:g} | {ch} | {fmt_e(r['bound'])} | {fmt_e(r['error'])} | "
                     f"{'yes' if r['meets'] else '**no**'} | {r['host_s_per_frame']:.3g} | {r['cheapest_within']} | "
                     f"{r['vs_cheapest']:.2f} |")
    begin, end = "<!-- BEGIN speed_accuracy.py TABLE -->", "<!-- END speed_accuracy.py TABLE -->"
    text = path.read_text() if path.exists() else f"# Speed versus accuracy\n\n{begin}\n{end}\n"
    if begin not in text or end not in text:
        text += f"\n{begin}\n{end}\n"
    pre, rest = text.split(begin, 1)
    _, post = rest.split(end, 1)
    path.write_text(pre + begin + "\n" + "\n".join(lines) + "\n" + end + post)


def chart(rows, autos, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    plats = [p for p in ("example", "cell", "tre", "mpbr") if any(r["platform"] == p for r in rows)]
    fig, axes = plt.subplots(2, 3, figsize=(17, 10.5))
    axes = axes.ravel()
    floor = 1e-7  # exact results drawn at this error (left of the break)
    markers = {"cycle": "D", "at": "o", "at+ic-lt": "s", "lt": "^", "functional": "x"}
    cmap = plt.get_cmap("tab10")

    def x_of(e):
        return max(e, floor)

    for i, plat in enumerate(plats[:4]):
        ax = axes[i]
        scenes = sorted({r["scene"] for r in rows if r["platform"] == plat})
        for k, sc in enumerate(scenes):
            col = cmap(k % 10)
            rs = [r for r in rows if r["scene"] == sc]
            for r in rs:
                base = r["config"].split(" q=")[0]
                ax.scatter(x_of(r["error"]), r["host_s_per_frame"], marker=markers.get(base, "o"), color=col,
                           s=40 if r["bound_entry"] else 18, alpha=0.9 if r["bound_entry"] else 0.6,
                           label=sc if r is rs[0] else None)
            lt = sorted([r for r in rs if r["config"].startswith("lt")], key=lambda r: r["quantum"] or "")
            if len(lt) > 1:
                ax.plot([x_of(r["error"]) for r in lt], [r["host_s_per_frame"] for r in lt], color=col, lw=0.6,
                        ls=":")
            for r in [a for a in autos if a["scene"] == sc]:
                ax.scatter(x_of(r["error"]), r["host_s_per_frame"], marker="*", s=140, facecolor="none",
                           edgecolor=col, lw=1.2)
        for t in sorted({a["tolerance"] for a in autos if a["platform"] == plat}):
            ax.axvline(max(t, floor), color="grey", lw=0.5, ls="--")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(f"{plat}: host time per frame vs frame-time error")
        ax.set_xlabel(f"relative frame-time error vs the most detailed level ({floor:g} = exact)")
        ax.set_ylabel("host s per frame (simulation)")
        ax.legend(fontsize=7, loc="best")
        ax.grid(True, which="both", lw=0.2)
    # Against the published figures.
    ax = axes[4]
    pubs = [r for r in rows if "published" in r and r["bound_entry"]]
    for k, sc in enumerate(sorted({r["scene"] for r in pubs})):
        for r in [p for p in pubs if p["scene"] == sc]:
            ax.scatter(r["published_error"], r["host_s_per_frame"], marker=markers.get(r["config"], "o"),
                       color=cmap(k % 10), label=f"{sc}" if r["config"] == r["reference"] else None)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_title("against the published figure (TRE rate vs G5; Table II fps)")
    ax.set_xlabel("|model - published| / published")
    ax.set_ylabel("host s per frame")
    if pubs:
        ax.legend(fontsize=7)
    ax.grid(True, which="both", lw=0.2)
    # Auto: error vs tolerance, cost vs the cheapest configuration within it.
    ax = axes[5]
    if autos:
        tol = [a["tolerance"] for a in autos]
        ax.scatter([max(t, floor) for t in tol], [x_of(a["error"]) for a in autos], c="tab:blue", s=20,
                   label="auto: measured error")
        lo, hi = floor, 1.0
        ax.plot([lo, hi], [lo, hi], color="k", lw=0.7, label="error = tolerance")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("tolerance E")
        ax.set_ylabel("measured error of auto's choice", color="tab:blue")
        ax2 = ax.twinx()
        ax2.scatter([max(t, floor) * 1.15 for t in tol], [a["vs_cheapest"] for a in autos], marker="_", s=80,
                    c="tab:red", label="host time / cheapest within E")
        ax2.set_ylabel("auto host time / cheapest configuration within E", color="tab:red")
        ax2.axhline(1.0, color="tab:red", lw=0.5, ls=":")
        ax2.set_yscale("log")
        ax.legend(fontsize=7, loc="upper left")
        ax2.legend(fontsize=7, loc="lower right")
        ax.set_title("auto meets its tolerance, near the cheapest level that does")
        ax.grid(True, which="both", lw=0.2)
    for j in range(len(plats), 4):
        axes[j].set_visible(False)
    fig.suptitle("RenderTLM speed versus accuracy (markers: D cycle, o at, s at cores + lt interconnect, ^ lt "
                 "(small: other quanta, dotted), x functional; * auto)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
