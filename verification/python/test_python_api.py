#!/usr/bin/env python3
"""Tests of the rtlm Python package (docs/python.md) against the rtlm command of the same build.

    test_python_api.py --rtlm build/release/rtlm --scratch DIR GROUP

GROUP is one CTest test (verification/python/CMakeLists.txt):
  scenes-example, scenes-cell, scenes-tre, scenes-mpbr, scenes-mpbr-meshes
           every built-in scene of the group at its cheapest level (functional, 1 frame)
           through rtlm.run and through `rtlm run`: the same report fields, statistics,
           parameters and frames (pixel for pixel)
  api      scenes() covers the groups above, params() against `rtlm list --params`,
           read_png against PIL, the report's fields
  errors   a table of (CLI arguments, rtlm.run arguments): the same exception class, exit
           code and message as the CLI's stderr
  threads  two runs in two threads: identical to sequential runs, and they overlap (the GIL
           is released: each run's stop probe is called while the other run is running)
  stop     a stop Event ends a run with Interrupted and a partial report; SIGINT (Ctrl-C)
           ends it with KeyboardInterrupt; neither leaves its temporary folder behind
  installed  the editable install of scripts/setup imports (its own module, the source
           tree's package) and lists the same scenes
The package under test is the one `import rtlm` finds; CTest sets RTLM_MODULE to this build's
_rtlm and PYTHONPATH to the source package.
"""
import argparse
import glob
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

import rtlm

FAILURES = []
# report.json fields that depend on the host (times) or on where the run wrote.
HOST_FIELDS = ("host_time_s", "host_s_per_frame", "host_build_s", "host_run_s",
               "host_run_s_per_frame")


def check(cond, what):
    if not cond:
        FAILURES.append(what)
        print(f"FAIL: {what}", file=sys.stderr)
    return cond


def cli(args, rtlm_bin):
    r = subprocess.run([rtlm_bin] + args, capture_output=True, text=True, timeout=600)
    return r.returncode, r.stdout, r.stderr


def strip_host(report):
    """The report without what depends on the host: the top-level host times and, anywhere
    below, keys starting with host (the Mobile-PBR summary's workload.host_s)."""
    def strip(v):
        if isinstance(v, dict):
            return {k: strip(x) for k, x in v.items() if not k.startswith("host")}
        return v
    return strip({k: v for k, v in report.items() if k not in HOST_FIELDS})


def stat_values(tree):
    return {n: {k: v for k, v in s.items()} for n, s in rtlm._report.stats_rows(tree)}


def group_of(name, platform, settings):
    mesh = settings.get("mpbr", {}).get("object", {}).get("mesh", "")
    if platform == "mpbr":
        return "scenes-mpbr-meshes" if mesh.endswith(".obj") else "scenes-mpbr"
    return f"scenes-{platform}"


# ---------------------------------------------------------------- scenes

def test_scenes(group, rtlm_bin, scratch):
    info = rtlm.scene_info()
    names = [n for n, row in info.iterrows() if group_of(n, row.platform, row.settings) == group]
    check(names, f"{group}: no scenes")
    for name in names:
        t0 = time.monotonic()
        cdir = os.path.join(scratch, "cli", name)
        shutil.rmtree(cdir, ignore_errors=True)
        rc, _, err = cli(["run", name, "--fidelity", "functional", "--frames", "1", "--quiet",
                          "--out", cdir], rtlm_bin)
        t_cli = time.monotonic() - t0
        if not check(rc == 0, f"{name}: rtlm run exit {rc}: {err.strip()}"):
            continue
        with open(os.path.join(cdir, "report.json"), encoding="utf-8") as f:
            want = json.load(f)
        t1 = time.monotonic()
        r = rtlm.run(name, fidelity="functional", frames=1)
        t_py = time.monotonic() - t1
        got = r.report
        check(strip_host(got) == strip_host(want),
              f"{name}: report differs from the CLI's: " +
              ", ".join(k for k in set(got) | set(want)
                        if k not in HOST_FIELDS and got.get(k) != want.get(k)))
        check(strip_host(r.summary) == strip_host(want["summary"]), f"{name}: summary differs")
        check(r.fidelity == "functional" and r.frames_done == 1 and r.fps == want["fps"],
              f"{name}: fidelity/frames/fps {r.fidelity} {r.frames_done} {r.fps}")
        # stats: one row per statistic of stats.json, the same values
        with open(os.path.join(cdir, "stats.json"), encoding="utf-8") as f:
            want_stats = stat_values(json.load(f))
        df = r.stats
        check(list(df.index) == list(want_stats), f"{name}: stats rows differ from stats.json")
        for n, s in want_stats.items():
            v = s.get("value")
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                if not check(df.at[n, "value"] == v, f"{name}: stat {n} {df.at[n, 'value']} != {v}"):
                    break
        check(df["kind"].notna().all() and set(df["kind"]) <= {"counter", "scalar", "formula",
                                                                "average", "histogram"},
              f"{name}: stat kinds {set(df['kind'])}")
        # frames: the CLI's PNGs, pixel for pixel
        pngs = sorted(p for p in want["outputs"] if p.endswith(".png"))
        frames = [p for p in pngs if p.startswith("frame_")] or \
                 [p for p in pngs if p == "image.png"]
        check(r.frames.dtype == np.uint8 and r.frames.ndim == 4 and r.frames.shape[-1] == 3,
              f"{name}: frames dtype/shape {r.frames.dtype} {r.frames.shape}")
        check(len(r.frames) == len(frames), f"{name}: {len(r.frames)} frames, CLI wrote {frames}")
        for i, p in enumerate(frames):
            img = rtlm.read_png(os.path.join(cdir, p))
            check(r.frames[i].shape == img.shape and np.array_equal(r.frames[i], img),
                  f"{name}: frame {p} differs from the CLI's")
        check(set(r.images) == {p[:-4] for p in pngs}, f"{name}: images {sorted(r.images)}")
        check((r.image is None) == (not frames), f"{name}: image {r.image is None}")
        check(r.out_dir is None, f"{name}: a temporary run has out_dir {r.out_dir}")
        print(f"{name}: ok (CLI {t_cli:.2f} s, Python {t_py:.2f} s, {len(df)} stats, "
              f"frames {r.frames.shape})")


# ---------------------------------------------------------------- api

def test_api(rtlm_bin, scratch):
    rc, out, _ = cli(["list"], rtlm_bin)
    listed = []
    on = False
    for line in out.splitlines():
        if line.startswith("Scenes:"):
            on = True
        elif on and line.startswith("  "):
            listed.append(line.split()[0])
        elif on and line.strip():
            on = False
    check(rtlm.scenes() == listed, f"scenes() {rtlm.scenes()} != rtlm list {listed}")
    info = rtlm.scene_info()
    groups = {group_of(n, row.platform, row.settings) for n, row in info.iterrows()}
    check(groups == {"scenes-example", "scenes-cell", "scenes-tre", "scenes-mpbr",
                     "scenes-mpbr-meshes"}, f"scene groups {groups}: add a CTest test")
    check(list(rtlm.platforms().index) == ["example", "cell", "tre", "mpbr"],
          f"platforms {list(rtlm.platforms().index)}")
    # params() against the CLI's table (names, values as text, units)
    for scene in ("example", "tre-default", "mpbr-default"):
        p = rtlm.params(scene)
        rc, out, _ = cli(["list", "--params", "--scene", scene], rtlm_bin)
        names = []
        for line in out.splitlines():
            if line.startswith("NAME ") or not line.strip() or line.startswith(("Parameters", "*")):
                continue
            names.append(line.split()[0])
        check(list(p.index) == names, f"params({scene}): names differ from rtlm list --params")
        check(set(p.columns) >= {"value", "default", "unit", "range", "description"},
              f"params({scene}) columns {list(p.columns)}")
    p = rtlm.params("tre-default")
    check(p.at["cell.spes", "range"].startswith("[1, 8]") and p.at["cell.spes", "value"] == 8,
          f"params: cell.spes {p.loc['cell.spes'].to_dict()}")
    check(p.at["tre.shade.haze_steps", "set_by_scene"] and p.at["tre.shade.haze_steps", "value"] == 512,
          "params: the scene's own value (tre.shade.haze_steps 512)")
    # read_png against an independent reader (PIL, matplotlib's dependency)
    from PIL import Image
    d = os.path.join(scratch, "api")
    r = rtlm.run("tre-default", fidelity="functional", frames=2, out=d,
                 set={"tre.render.width": 64, "tre.render.height": 36})
    check(r.out_dir == os.path.abspath(d) and os.path.isfile(os.path.join(d, "report.json")),
          "out=: files kept")
    check(r.frames.shape == (2, 36, 64, 3), f"frames shape {r.frames.shape}")
    for i in range(2):
        pil = np.asarray(Image.open(os.path.join(d, f"frame_{i:04d}.png")).convert("RGB"))
        check(np.array_equal(pil, r.frames[i]), f"read_png != PIL for frame {i}")
    check(r.params["tre.render.width"] == 64, "report params hold the set value")
    check("rtlm: 2 frames of 'tre-default'" in r.log, f"log: {r.log!r}")
    v = r.verify()
    check(isinstance(v, dict) and v.get("pass") is True and v.get("rays", 0) > 0,
          f"verify(): {v}")
    # lt: time, fps
    r = rtlm.run("example", fidelity="lt", frames=1)
    check(r.fps and r.fps > 0 and r.sim_time_s > 0, f"example at lt: fps {r.fps}")
    print("api: ok")


# ---------------------------------------------------------------- errors

ERRORS = [
    # (CLI arguments after `rtlm`, rtlm.run / rtlm.params call, exception class)
    (["run", "nosuch"], lambda: rtlm.run("nosuch"), rtlm.ConfigError),
    (["run", "example", "--set", "example.nosuch=3"],
     lambda: rtlm.run("example", set={"example.nosuch": 3}), rtlm.ConfigError),
    (["run", "example", "--set", "example.generators=1000"],
     lambda: rtlm.run("example", set={"example.generators": 1000}), rtlm.ConfigError),
    (["run", "tre-default", "--set", "cell.spes=1000"],
     lambda: rtlm.run("tre-default", set=["cell.spes=1000"]), rtlm.ConfigError),
    (["run", "example", "--fidelity", "cycle"],
     lambda: rtlm.run("example", fidelity="cycle"), rtlm.ConfigError),
    (["run", "example", "--fidelity", "lt", "--tolerance", "0.1"],
     lambda: rtlm.run("example", fidelity="lt", tolerance=0.1), rtlm.ConfigError),
    (["run", "example", "--set", "example.memory.latency=fast"],
     lambda: rtlm.run("example", set={"example.memory.latency": "fast"}), rtlm.ConfigError),
    (["verify", "example"], lambda: rtlm.run("example", fidelity="functional", frames=1, verify=True),
     rtlm.ConfigError),
    (["run", "example", "--set", "example.inject_fault=address"],
     lambda: rtlm.run("example", set={"example.inject_fault": "address"}), rtlm.RunError),
    (["run", "example", "--set", "example.inject_fault=deadlock"],
     lambda: rtlm.run("example", set={"example.inject_fault": "deadlock"}), rtlm.RunError),
    (["list", "--params", "--scene", "nosuch"], lambda: rtlm.params("nosuch"), rtlm.ConfigError),
]


def test_errors(rtlm_bin, scratch):
    for i, (args, call, cls) in enumerate(ERRORS):
        cargs = list(args)
        if cargs[0] in ("run", "verify"):
            cargs += ["--quiet"] if cargs[0] == "run" else []
            cargs += ["--out", os.path.join(scratch, f"err{i}")]
        rc, _, err = cli(cargs, rtlm_bin)
        try:
            call()
            check(False, f"{args}: no exception (CLI exit {rc})")
            continue
        except rtlm.Error as e:
            exc = e
        want = rtlm._report.last_message(err)
        check(type(exc) is cls, f"{args}: {type(exc).__name__}, want {cls.__name__}")
        check(exc.exit_code == rc == cls.exit_code, f"{args}: exit {exc.exit_code}, CLI {rc}")
        check(str(exc) == want, f"{args}: message\n  {str(exc)!r}\n  CLI: {want!r}")
        if cls is rtlm.RunError:
            check(exc.report is not None and "error" in exc.report.report,
                  f"{args}: a run error carries the partial report")
        print(f"errors {args[1:]}: {type(exc).__name__} ok")
    # the messages of the CLI's option checks, made in Python
    for call in (lambda: rtlm.run("example", fidelity="fast"), lambda: rtlm.run("example", frames=0),
                 lambda: rtlm.run("example", out="")):
        try:
            call()
            check(False, "option check: no exception")
        except rtlm.ConfigError as e:
            check(e.exit_code == 2 and str(e).startswith("rtlm: --"), f"option check: {e}")
    print("errors: ok")


# ---------------------------------------------------------------- threads

THREAD_RUN = dict(scene="tre-default", fidelity="lt", frames=2,
                  set={"tre.render.width": 160, "tre.render.height": 90})


def comparable(r):
    return (r.summary, stat_values(r.stats_tree), r.frames.tobytes(), r.sim_time_s)


def test_threads(rtlm_bin, scratch):
    t0 = time.monotonic()
    seq = [rtlm.run(**THREAD_RUN) for _ in range(2)]
    t_seq = time.monotonic() - t0
    check(comparable(seq[0]) == comparable(seq[1]), "two sequential runs differ")
    probes = {0: [], 1: []}
    results, errors = {}, []

    def worker(i):
        def probe():
            probes[i].append(time.monotonic())
            return False
        try:
            results[i] = rtlm.run(**THREAD_RUN, stop=probe)
        except BaseException as e:  # reported below
            errors.append(e)

    ticks = 0
    t0 = time.monotonic()
    threads = [threading.Thread(target=worker, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    while any(t.is_alive() for t in threads):  # the main thread runs Python meanwhile
        ticks += 1
        time.sleep(0.005)
    for t in threads:
        t.join()
    t_par = time.monotonic() - t0
    check(not errors, f"thread errors: {errors}")
    if errors:
        return
    for i in range(2):
        check(comparable(results[i]) == comparable(seq[0]), f"threaded run {i} differs from sequential")
    # Overlap: run 1 was polled (inside run_scene) while run 0 was inside run_scene too.
    a, b = probes[0], probes[1]
    check(len(a) >= 3 and len(b) >= 3, f"too few probes ({len(a)}, {len(b)}): the run is too short")
    inside = sum(1 for t in b if a and a[0] < t < a[-1]) + sum(1 for t in a if b and b[0] < t < b[-1])
    check(inside >= 2, f"the runs did not overlap: probes {len(a)}, {len(b)}, interleaved {inside}")
    check(ticks >= 10, f"the main thread ran only {ticks} times during the runs (GIL held?)")
    print(f"threads: ok (sequential {t_seq:.2f} s, two threads {t_par:.2f} s, "
          f"probes {len(a)}/{len(b)}, interleaved {inside}, main-thread ticks {ticks})")


# ---------------------------------------------------------------- stop

LONG_RUN = dict(scene="tre-default", fidelity="lt", frames=24)


def temp_dirs():
    return set(glob.glob(os.path.join(tempfile.gettempdir(), "rtlm-run-*")))


def test_stop(rtlm_bin, scratch):
    # A temporary folder of this test's own: other tests running in parallel (CTest -j) make
    # and remove rtlm-run-* folders in the shared /tmp meanwhile.
    private = os.path.join(scratch, "stop-tmp")
    shutil.rmtree(private, ignore_errors=True)
    os.makedirs(private)
    saved_tempdir, tempfile.tempdir = tempfile.tempdir, private
    try:
        _test_stop()
    finally:
        tempfile.tempdir = saved_tempdir


def _test_stop():
    before = temp_dirs()
    ev = threading.Event()
    threading.Timer(0.5, ev.set).start()
    t0 = time.monotonic()
    try:
        rtlm.run(**LONG_RUN, stop=ev)
        check(False, "stop: the run was not stopped")
    except rtlm.Interrupted as e:
        dt = time.monotonic() - t0
        check(isinstance(e, rtlm.RunError) and e.exit_code == 1, "stop: Interrupted is a RunError")
        check(e.report is not None and e.report.interrupted and e.report.frames_done < 24,
              f"stop: partial report {e.report!r}")
        check(str(e).startswith("rtlm: interrupted during simulation at "), f"stop: message {e}")
        print(f"stop: Interrupted after {dt:.2f} s, {e.report.frames_done} of 24 frames")
    # A stop while the platform is still being built (tre-benchmark generates its 7455 x 8005
    # map for seconds): the builders' checkpoints see it; a 0-frame report says "build".
    ev = threading.Event()
    threading.Timer(0.3, ev.set).start()
    t0 = time.monotonic()
    try:
        rtlm.run("tre-benchmark", fidelity="functional", frames=1, stop=ev)
        check(False, "stop in build: the run was not stopped")
    except rtlm.Interrupted as e:
        dt = time.monotonic() - t0
        check(e.report is not None and e.report.report.get("interrupted_phase") == "build"
              and e.report.frames_done == 0, f"stop in build: report {e.report!r}")
        check(str(e).startswith("rtlm: interrupted while building scene 'tre-benchmark'"),
              f"stop in build: message {e}")
        print(f"stop: Interrupted in the build after {dt:.2f} s")
    # Ctrl-C: a real SIGINT to this process while the main thread is in rtlm.run
    threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
    t0 = time.monotonic()
    try:
        rtlm.run(**LONG_RUN)
        check(False, "SIGINT: the run was not stopped")
    except KeyboardInterrupt:
        dt = time.monotonic() - t0
        check(dt < 10, f"SIGINT: took {dt:.2f} s to stop")
        print(f"stop: KeyboardInterrupt after {dt:.2f} s")
    check(temp_dirs() - before == set(), f"temporary folders left: {temp_dirs() - before}")
    # after both, a run in the same process is unaffected
    r = rtlm.run("example", fidelity="lt", frames=1)
    check(not r.interrupted, "a run after the stops was interrupted")
    print("stop: ok")


# ---------------------------------------------------------------- installed

def test_installed(rtlm_bin, scratch):
    """The package scripts/setup installed (pip install -e .) imports with its own module."""
    env = {k: v for k, v in os.environ.items() if k not in ("RTLM_MODULE", "PYTHONPATH")}
    r = subprocess.run([sys.executable, "-c", "import json, rtlm; "
                        "print(json.dumps([rtlm._rtlm.__file__, rtlm.__file__, rtlm.scenes()]))"],
                       capture_output=True, text=True, env=env, cwd=scratch, timeout=120)
    if not check(r.returncode == 0, f"installed: import rtlm failed (run scripts/setup): {r.stderr}"):
        return
    module, init, names = json.loads(r.stdout)
    src = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "models",
                                       "platforms", "python", "rtlm", "__init__.py"))
    check(os.path.samefile(init, src), f"installed: rtlm is {init}, not the source tree's {src}")
    check(names == rtlm.scenes(), "installed: its scenes differ from this build's")
    print(f"installed: ok ({module})")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rtlm", required=True)
    ap.add_argument("--scratch", required=True)
    ap.add_argument("group")
    a = ap.parse_args()
    shutil.rmtree(a.scratch, ignore_errors=True)
    os.makedirs(a.scratch)
    t0 = time.monotonic()
    if a.group.startswith("scenes-"):
        test_scenes(a.group, a.rtlm, a.scratch)
    else:
        {"api": test_api, "errors": test_errors, "threads": test_threads,
         "stop": test_stop, "installed": test_installed}[a.group](a.rtlm, a.scratch)
    print(f"{a.group}: {time.monotonic() - t0:.1f} s, {len(FAILURES)} failure(s)")
    return 1 if FAILURES else 0


if __name__ == "__main__":
    sys.exit(main())
