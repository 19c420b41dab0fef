#!/usr/bin/env python3
"""Tests of scripts/sweep.py and scripts/plot_sweep.py against the real rtlm binary (CTest
sweep_run, sweep_kill, sweep_cluster, sweep_errors, sweep_plot; docs/sweeps.md).

    python verification/scripts/test_sweep.py --rtlm build/release/rtlm --scratch DIR GROUP
GROUP is run (a tiny sweep on a 2-worker LocalCluster: rows, metrics, CSV, rerun skips,
--retry-failed), kill (a sweep killed midway keeps its finished rows and the rerun completes
the rest), cluster (`dask scheduler` and two `dask worker` processes on loopback, one worker
killed mid-sweep: every point lands exactly once, with a LocalCluster run's results), errors (sweep-file errors name file, key and problem; generators; the seeded random
sample), or plot (line chart and heat map from a database).
"""
import argparse
import contextlib
import csv
import io
import json
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SWEEP = os.path.join(ROOT, "scripts", "sweep.py")
sys.path.insert(0, os.path.join(ROOT, "scripts"))
import sweep  # noqa: E402

RTLM = None
SCRATCH = None


def write(path, text):
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    return path


def rows(db, where="1"):
    con = sqlite3.connect(db)
    con.row_factory = sqlite3.Row
    out = [dict(r) for r in con.execute(f"SELECT * FROM points WHERE {where} ORDER BY idx")]
    con.close()
    return out


def run_sweep(args, env=None):
    e = dict(os.environ)
    e.pop(sweep.HANG_ENV, None)
    e.update(env or {})
    return subprocess.run([sys.executable, SWEEP, "--rtlm", RTLM] + args, capture_output=True,
                          text=True, env=e, timeout=300)


# A point of each cheap scene at two levels, and a point that fails (the example platform's
# deadlock fault: rtlm exits 1 with a partial report).
RUN_SWEEP = """\
name: t-run
frames: 1
grid:
  fidelity: [lt, at]
list:
  - {scene: example, example.generator.transactions: 100}
  - {scene: example, example.generator.transactions: 100, example.inject_fault: deadlock}
  - {scene: cell-memory, cell.traffic.bytes: 65536}
  - {scene: mpbr-synthetic, mpbr.workload.tasks: 200}
"""


class Run(unittest.TestCase):
    def test_sweep_rows_csv_rerun(self):
        d = os.path.join(SCRATCH, "run")
        shutil.rmtree(d, ignore_errors=True)
        os.makedirs(d)
        f = write(os.path.join(d, "t.yaml"), RUN_SWEEP)
        out, csv_path = os.path.join(d, "out"), os.path.join(d, "t.csv")
        r = run_sweep([f, "--workers", "2", "--processes", "--out", out, "--export-csv",
                       csv_path])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("8 points, 0 already", r.stderr)
        self.assertIn("6 ok, 2 failed, 0 skipped", r.stderr)
        db = os.path.join(out, "results.sqlite")
        rs = rows(db)
        self.assertEqual([x["idx"] for x in rs], list(range(8)))
        self.assertEqual(len({x["key"] for x in rs}), 8)
        # the points' order: the grid (fidelity) outside, the list inside
        self.assertEqual([(x["fidelity"], x["scene"]) for x in rs],
                         [(f, s) for f in ("lt", "at") for s in
                          ("example", "example", "cell-memory", "mpbr-synthetic")])
        for x in rs:
            inputs = json.loads(x["inputs"])
            self.assertEqual(x["key"], sweep.point_key(inputs))
            self.assertEqual(x["out_dir"], os.path.join(out, "points", x["key"]))
            self.assertGreater(x["wall_s"], 0)
            self.assertTrue(x["worker"])
            if inputs.get("example.inject_fault") == "deadlock":
                self.assertEqual(x["status"], "failed")
                self.assertEqual(x["exit_code"], 1)
                self.assertIn("deadlock", x["stderr_tail"])
                self.assertIn("deadlock", x["error"])  # the partial report's error field
                continue
            self.assertEqual(x["status"], "ok", x["stderr_tail"])
            self.assertEqual(x["exit_code"], 0)
            self.assertEqual(x["report.fidelity"], x["fidelity"])
            self.assertEqual(x["report.frames"], 1)
            self.assertGreater(x["fps"], 0)
            # every number of report.json is a column, with report.json's value
            with open(os.path.join(x["out_dir"], "report.json")) as fh:
                rep = json.load(fh)
            self.assertEqual(x["fps"], rep["fps"])
            self.assertEqual(x["sim_time_s"], rep["sim_time_s"])
            self.assertEqual(x["platform"], rep["platform"])
            flat = {}
            sweep.flatten(rep, "", flat, False)
            for k, v in flat.items():
                col = f"report.{k}" if k in ("scene", "fidelity", "frames") else k
                self.assertEqual(x[col], v, col)
            if x["scene"] == "mpbr-synthetic":
                self.assertEqual(x["mpbr.workload.tasks"], 200)
                self.assertEqual(x["summary.workload.tasks_per_frame"], 200)
                self.assertGreater(x["summary.frames_per_joule"], 0)
            if x["scene"] == "cell-memory":
                self.assertEqual(x["cell.traffic.bytes"], 65536)
        # the CSV holds the same rows and columns (less the report JSON)
        with open(csv_path, newline="") as fh:
            table = list(csv.DictReader(fh))
        self.assertEqual(len(table), 8)
        self.assertNotIn("report", table[0])
        for x, c in zip(rs, table):
            self.assertEqual(c["key"], x["key"])
            self.assertEqual(c["status"], x["status"])
            if x["status"] == "ok":
                self.assertAlmostEqual(float(c["fps"]), x["fps"])
        # a rerun skips every finished point (ok and failed): nothing changes
        r = run_sweep([f, "--workers", "2", "--out", out])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("8 points, 8 already", r.stderr)
        self.assertIn("0 to run", r.stderr)
        self.assertEqual(rows(db), rs)
        # --retry-failed runs the failed points only; --fail-on-error makes them exit 1
        r = run_sweep([f, "--workers", "2", "--out", out, "--retry-failed",
                       "--fail-on-error"])
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertIn("8 points, 6 already", r.stderr)
        after = rows(db)
        for a, b in zip(rs, after):
            changed = a["finished_at"] != b["finished_at"]
            self.assertEqual(changed, a["status"] == "failed", a["idx"])
        # export only, from the database
        csv2 = os.path.join(d, "again.csv")
        r = run_sweep(["--db", db, "--export-csv", csv2])
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(csv2, newline="") as fh:
            self.assertEqual(len(list(csv.DictReader(fh))), 8)


class Kill(unittest.TestCase):
    def test_killed_sweep_keeps_finished_rows(self):
        d = os.path.join(SCRATCH, "kill")
        shutil.rmtree(d, ignore_errors=True)
        os.makedirs(d)
        f = write(os.path.join(d, "k.yaml"), """\
name: t-kill
scenes: example
frames: 1
set: {example.generator.transactions: 100}
grid:
  example.generators: {range: [1, 6]}
""")
        out = os.path.join(d, "out")
        db = os.path.join(out, "results.sqlite")
        def start_and_wait(hang_from, rows_expected, name):
            env = dict(os.environ)
            env[sweep.HANG_ENV] = str(hang_from)  # points from here on hang
            log = open(os.path.join(d, name + ".log"), "w")
            p = subprocess.Popen([sys.executable, SWEEP, "--rtlm", RTLM, f, "--workers", "2",
                                  "--out", out], stdout=log, stderr=log, env=env,
                                 start_new_session=True)
            deadline = time.monotonic() + 90
            n = 0
            while time.monotonic() < deadline:
                if os.path.exists(db):
                    try:
                        n = len(rows(db))
                    except sqlite3.OperationalError:
                        n = 0  # the table is being created
                if n >= rows_expected:
                    break
                self.assertIsNone(p.poll(), "the sweep ended before it was killed")
                time.sleep(0.2)
            self.assertEqual(n, rows_expected)
            time.sleep(1.0)  # nothing else finishes: the other points hang
            self.assertEqual(len(rows(db)), rows_expected)
            return p, log

        # SIGKILL: points 3, 4, 5 hang, so exactly 0, 1, 2 can finish
        p, log = start_and_wait(3, 3, "first")
        os.killpg(p.pid, signal.SIGKILL)  # the sweep, its Dask workers and rtlm children
        p.wait()
        log.close()
        kept = rows(db)
        self.assertEqual([x["idx"] for x in kept], [0, 1, 2])
        self.assertTrue(all(x["status"] == "ok" for x in kept))
        # SIGTERM (what a batch system sends): the rerun runs point 3, then 4 and 5 hang; the
        # sweep stops at once with exit 130 and keeps the 4 rows
        p, log = start_and_wait(4, 4, "second")
        os.kill(p.pid, signal.SIGTERM)
        try:
            self.assertEqual(p.wait(timeout=30), 130)
        finally:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            log.close()
        with open(os.path.join(d, "second.log")) as fh:
            text = fh.read()
        self.assertIn("6 points, 3 already", text)
        self.assertIn("interrupted after 1 ok, 0 failed", text)
        self.assertEqual(rows(db)[:3], kept)
        r = run_sweep([f, "--workers", "2", "--out", out])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("6 points, 4 already", r.stderr)
        self.assertIn("2 ok, 0 failed, 4 skipped", r.stderr)
        final = rows(db)
        self.assertEqual([x["idx"] for x in final], list(range(6)))
        self.assertTrue(all(x["status"] == "ok" for x in final))
        self.assertEqual(final[:3], kept)  # the finished rows were not rerun
        self.assertEqual([x["summary.generators"] for x in final], [1, 2, 3, 4, 5, 6])


# Real-cluster sweeps: `dask scheduler` and two `dask worker` processes on loopback, one killed
# mid-sweep. Each process runs in its own session (its own process group), so the test can
# kill a worker with everything it started (nanny, worker, rtlm) and clean up whatever fails.
CLUSTER_POINTS = 8
CLUSTER_SWEEP = f"""\
name: t-cluster
scenes: example
fidelity: lt
frames: 1
set: {{example.generator.transactions: 100}}
grid:
  example.generators: {{range: [1, {CLUSTER_POINTS}]}}
"""
# Each point sleeps this long before rtlm runs (a wrapper given as --rtlm), so a worker is
# almost always busy with a point when the test kills it.
CLUSTER_POINT_DELAY_S = 0.5


def process_groups():
    """{pgid: [(pid, cmdline)]} of every live process in /proc (zombies left out: a killed
    group's orphans wait for init to reap them)."""
    groups = {}
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmd = f.read().split(b"\0")
        except OSError:
            continue  # it ended meanwhile
        if fields[0] in ("Z", "X"):
            continue
        groups.setdefault(int(fields[2]), []).append(
            (int(pid), [c.decode(errors="replace") for c in cmd if c]))
    return groups


class Cluster(unittest.TestCase):
    def setUp(self):
        self.procs = []  # Popen objects, each the leader of its own process group
        self.addCleanup(self.stop_all)

    def start(self, name, cmd, **kw):
        log = open(os.path.join(self.dir, name + ".log"), "w")
        self.addCleanup(log.close)
        # its own session, and SIGKILL should this test die first (a CTest timeout)
        p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                             preexec_fn=sweep._die_with_parent, cwd=self.dir, **kw)
        self.procs.append(p)
        return p

    def stop_all(self):
        # SIGKILL every group the test started (a worker's nanny and worker, rtlm children)
        for p in self.procs:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        for p in self.procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
        ours = {p.pid for p in self.procs}
        deadline = time.monotonic() + 10
        while True:  # SIGKILL is delivered at once, but a process takes a moment to exit
            left = {g: ps for g, ps in process_groups().items() if g in ours}
            if not left or time.monotonic() > deadline:
                break
            time.sleep(0.1)
        self.assertEqual(left, {}, "processes left behind")

    def log_text(self, name):
        with open(os.path.join(self.dir, name + ".log"), errors="replace") as f:
            return f.read()

    def test_worker_killed_mid_sweep(self):
        t_start = time.monotonic()
        self.dir = d = os.path.join(SCRATCH, "cluster")
        shutil.rmtree(d, ignore_errors=True)
        os.makedirs(d)
        f = write(os.path.join(d, "c.yaml"), CLUSTER_SWEEP)
        starts = os.path.join(d, "starts.log")
        slow = write(os.path.join(d, "slow-rtlm"),
                     f"#!/bin/sh\n# rtlm, with a pause before each point (`run`)\n"
                     f"if [ \"$1\" = run ]; then echo \"$4\" >> '{starts}'; "
                     f"sleep {CLUSTER_POINT_DELAY_S}; fi\nexec '{RTLM}' \"$@\"\n")
        os.chmod(slow, 0o755)
        # the scheduler picks a free port and writes it to the scheduler file; the idle and
        # death timeouts end the processes by themselves should the cleanup ever miss one
        sched_file = os.path.join(d, "scheduler.json")
        dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
        self.start("scheduler", dask + ["--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                        "--scheduler-file", sched_file, "--idle-timeout", "120"])
        workers = {}
        for name in ("worker-a", "worker-b"):
            workers[name] = self.start(name, [
                sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file", sched_file,
                "--host", "127.0.0.1", "--nthreads", "1", "--name", name, "--no-dashboard",
                "--death-timeout", "60", "--local-directory", os.path.join(d, name)])
        deadline = time.monotonic() + 60
        while not os.path.exists(sched_file):
            self.assertLess(time.monotonic(), deadline, "no scheduler file:\n" +
                            self.log_text("scheduler"))
            time.sleep(0.1)
        time.sleep(0.2)  # the file is written whole, but give it a moment
        with open(sched_file) as fh:
            address = json.load(fh)["address"]
        self.assertTrue(address.startswith("tcp://127.0.0.1:"), address)
        # both workers registered (the sweep would start with one otherwise)
        while not all("Registered to" in self.log_text(n) for n in workers):
            self.assertLess(time.monotonic(), deadline, "the workers did not register:\n" +
                            "\n".join(self.log_text(n) for n in workers))
            for n, p in workers.items():
                self.assertIsNone(p.poll(), n + " ended:\n" + self.log_text(n))
            time.sleep(0.1)
        t_cluster = time.monotonic() - t_start

        out = os.path.join(d, "out")
        db = os.path.join(out, "results.sqlite")
        env = dict(os.environ)
        env.pop(sweep.HANG_ENV, None)
        sw = self.start("sweep", [sys.executable, SWEEP, f, "--rtlm", slow, "--scheduler", address,
                                  "--out", out], env=env)
        # once rows land, kill the worker that is running a point, with all its processes
        victim, running, before = None, None, []
        deadline = time.monotonic() + 60
        while victim is None:
            self.assertLess(time.monotonic(), deadline, "no rows landed:\n" + self.log_text("sweep"))
            self.assertIsNone(sw.poll(), "the sweep ended before a worker was killed:\n" +
                              self.log_text("sweep"))
            try:
                before = rows(db) if os.path.exists(db) else []
            except sqlite3.OperationalError:
                before = []  # the table is being created
            if len(before) >= 2:
                groups = process_groups()
                for name in ("worker-b", "worker-a"):
                    # the wrapper (sh slow-rtlm run SCENE --out DIR ...) or the rtlm it became
                    point = [c[c.index("--out") + 1] for _, c in groups.get(workers[name].pid, [])
                             if "run" in c[:3] and "--out" in c[:5] and (slow in c or RTLM in c)]
                    if point:
                        victim, running = name, point[0]  # the point's folder
                        os.killpg(workers[name].pid, signal.SIGKILL)
                        break
            time.sleep(0.05)
        workers[victim].wait(timeout=10)
        before = rows(db)  # what had landed when the worker died
        self.assertLess(len(before), CLUSTER_POINTS, "the kill came after the sweep's end")
        try:
            rc = sw.wait(timeout=60)
        except subprocess.TimeoutExpired:
            self.fail("the sweep did not finish after a worker died:\n" + self.log_text("sweep"))
        text = self.log_text("sweep")
        self.assertEqual(rc, 0, text)
        self.assertIn(f"{CLUSTER_POINTS} ok, 0 failed, 0 skipped", text)
        self.assertNotIn("point lost", text)
        t_sweep = time.monotonic() - t_start - t_cluster
        # every point exactly once: one row per key, the keys those of the sweep's points
        after = rows(db)
        con = sqlite3.connect(db)
        counts = dict(con.execute("SELECT key, COUNT(*) FROM points GROUP BY key"))
        con.close()
        _, points, _ = sweep.build_points(f, sweep.load_file(f))
        keys = [sweep.point_key(sweep.point_inputs(p)) for p in points]
        self.assertEqual(counts, {k: 1 for k in keys})
        self.assertEqual([x["key"] for x in after], keys)
        self.assertEqual([x["idx"] for x in after], list(range(CLUSTER_POINTS)))
        self.assertTrue(all(x["status"] == "ok" for x in after), [x["stderr_tail"] for x in after])
        # the rows that had landed before the kill were not written again
        by_key = {x["key"]: x for x in after}
        for x in before:
            self.assertEqual(by_key[x["key"]], x)
        # the point the dead worker was running ran again on the other worker, and has one row
        with open(starts) as fh:
            started = fh.read().split()
        self.assertEqual(started.count(running), 2, (running, started))
        # and nothing else ran twice: a finished point whose result the client still held on
        # the dead worker would be recomputed (sweep.py releases each result once stored)
        self.assertEqual(len(started), CLUSTER_POINTS + 1, started)
        killed_key = os.path.basename(running)
        self.assertIn(killed_key, by_key)
        self.assertEqual(by_key[killed_key]["out_dir"], running)
        # the dead worker's processes are gone; the other worker is still up
        self.assertNotIn(workers[victim].pid, process_groups())
        survivor = "worker-a" if victim == "worker-b" else "worker-b"
        self.assertIsNone(workers[survivor].poll())

        # the same results as a LocalCluster run of the same sweep with the plain rtlm
        out2 = os.path.join(d, "local")
        r = run_sweep([f, "--workers", "2", "--out", out2])
        self.assertEqual(r.returncode, 0, r.stderr)
        local = {x["key"]: x for x in rows(os.path.join(out2, "results.sqlite"))}
        self.assertEqual(set(local), set(by_key))
        host_dependent = set(sweep.META_COLUMNS) - {"key", "sweep", "idx", "status", "exit_code",
                                                    "inputs"}
        for k, x in by_key.items():
            same = {c: v for c, v in x.items() if c not in host_dependent and
                    not c.startswith(("host_", "report.host_"))}
            theirs = {c: local[k].get(c) for c in same}
            self.assertEqual(same, theirs, k)
            self.assertEqual(x["summary.generators"], local[k]["summary.generators"])
        print(f"cluster: up in {t_cluster:.1f} s, sweep with the kill {t_sweep:.1f} s, killed "
              f"{victim} running {killed_key} after {len(before)} rows; all "
              f"{time.monotonic() - t_start:.1f} s", file=sys.stderr)


class Errors(unittest.TestCase):
    def check(self, name, text, *needles):
        path = write(os.path.join(SCRATCH, name), text)
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            rc = sweep.main([path, "--rtlm", RTLM, "--dry-run"])
        self.assertEqual(rc, 2, err.getvalue())
        msg = err.getvalue()
        self.assertIn(path, msg)
        for n in needles:
            self.assertIn(n, msg)
        return msg

    def points(self, name, text):
        path = write(os.path.join(SCRATCH, name), text)
        out = io.StringIO()
        with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(out):
            rc = sweep.main([path, "--rtlm", RTLM, "--dry-run"])
        self.assertEqual(rc, 0)
        return [json.loads(line.split(" ", 2)[2]) for line in out.getvalue().splitlines()]

    def setUp(self):
        os.makedirs(SCRATCH, exist_ok=True)

    def test_file_errors(self):
        self.check("e1.yaml", "scenes: [example]\ngrdi: {}\n", "unknown key 'grdi'",
                   "did you mean 'grid'")
        self.check("e2.yaml", "scenes: [tre-default]\ngrid: {cell.spe: [1, 2]}\n",
                   "grid.cell.spe", "unknown parameter 'cell.spe'", "did you mean 'cell.spes'")
        self.check("e3.yaml", "scenes: [tre-default]\ngrid: {cell.spes: [2, 9]}\n",
                   "grid.cell.spes[1]", "9 is outside [1, 8]")
        self.check("e4.yaml", "scenes: example\nset: {example.inject_fault: sometimes}\n",
                   "set.example.inject_fault", "'sometimes' is not one of none|address|deadlock")
        self.check("e5.yaml", "scenes: [example, tre-defualt]\n", "scenes[1]",
                   "unknown scene 'tre-defualt'", "did you mean 'tre-default'")
        self.check("e6.yaml", "scenes: example\ngrid: {fidelity: [lt, fast]}\n",
                   "grid.fidelity[1]", "'fast' is not one of functional")
        self.check("e7.yaml", "scenes: example\ngrid: {example.generators: {range: [1]}}\n",
                   "grid.example.generators.range", "[start, stop]")
        self.check("e8.yaml", "scenes: example\nrandom: {samples: 3, params: "
                   "{example.generators: {int: [1, 4]}}}\n", "random.seed", "integer")
        self.check("e9.yaml", "scenes: example\nset: {example.generators: 2}\n"
                   "grid: {example.generators: [1, 2]}\n", "grid.example.generators",
                   "also given in set")
        self.check("e10.yaml", "scenes: example\ngrid: {example.generators: [1, 2\n",
                   "invalid YAML")
        self.check("e11.json", '{"scenes": ["example"],\n "grid": {"example.generators": [1,]}}',
                   "e11.json:2:", "invalid JSON")
        self.check("e12.yaml", "grid: {example.generators: [1, 2]}\n", "scenes: missing")
        self.check("e13.yaml", "scenes: example\nframes: 0\n", "frames = 0",
                   "positive integer")
        self.check("e14.yaml", "scenes: example\nrandom: {samples: 2, seed: 1, params: "
                   "{example.generators: {normal: [1, 4]}}}\n",
                   "random.params.example.generators", "unknown distribution 'normal'")
        self.check("e15.yaml", "- just\n- a list\n", "must be a mapping")
        self.check("e16.yaml", "scenes: example\nset: {example.memory.dmi: maybe}\n",
                   "'maybe' is not one of true|false")
        self.check("e17.yaml", "scenes: example\ngrid: {example.generators: []}\n",
                   "grid.example.generators", "empty list")
        # a parameter of another platform
        self.check("e18.yaml", "scenes: [example]\nset: {cell.spes: 2}\n",
                   "unknown parameter 'cell.spes' for scene 'example'")
        # sizes checked before anything is expanded: one huge axis, a huge product, huge samples
        self.check("e19.yaml", "scenes: example\ngrid: {example.generators: {range: [1, 1000000000]}}\n",
                   "grid.example.generators.range", "1000000000 values", "at most 100000")
        self.check("e20.yaml", "scenes: example\ngrid: {example.generators: {range: [1, 1000]},\n"
                   "  example.memory.size: {range: [1, 1000]}}\n", "1 x 1000 x 1000 = 1000000 points")
        self.check("e21.yaml", "scenes: example\ngrid: {example.generators: {linspace: [1, 4, 1000000000]}}\n",
                   "linspace: count 1000000000")
        self.check("e22.yaml", "scenes: example\nrandom: {samples: 1000000000, seed: 1, params: "
                   "{example.generators: {int: [1, 4]}}}\n", "random.samples: 1000000000")
        # a FIFO is refused at once (opening it would block)
        fifo = os.path.join(SCRATCH, "fifo.yaml")
        if not os.path.exists(fifo):
            os.mkfifo(fifo)
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            rc = sweep.main([fifo, "--rtlm", RTLM])
        self.assertEqual(rc, 2)
        self.assertIn("fifo.yaml: not a regular file", err.getvalue())
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            rc = sweep.main([os.path.join(SCRATCH, "missing.yaml"), "--rtlm", RTLM])
        self.assertEqual(rc, 2)
        self.assertIn("missing.yaml: cannot read", err.getvalue())
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            rc = sweep.main([os.path.join(SCRATCH, "e13.yaml"), "--rtlm",
                             os.path.join(SCRATCH, "no-rtlm")])
        self.assertEqual(rc, 2)
        self.assertIn("cannot run", err.getvalue())

    def test_rtlm_sweep_subcommand(self):
        # `rtlm sweep ARGS` runs this scripts/sweep.py with that rtlm as --rtlm
        ok = write(os.path.join(SCRATCH, "s1.yaml"), "scenes: example\ngrid: "
                   "{example.generators: [1, 2, 3]}\n")
        env = dict(os.environ, RTLM_PYTHON=sys.executable)
        r = subprocess.run([RTLM, "sweep", ok, "--dry-run"], capture_output=True, text=True,
                           env=env, timeout=120)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(len(r.stdout.splitlines()), 3)
        self.assertIn("3 points (dry run)", r.stderr)
        bad = write(os.path.join(SCRATCH, "s2.yaml"), "scenes: example\ngrid: "
                    "{example.generators: [0]}\n")
        r = subprocess.run([RTLM, "sweep", "--dry-run", bad], capture_output=True, text=True,
                           env=env, timeout=120)
        self.assertEqual(r.returncode, 2)
        self.assertIn("grid.example.generators[0]: example.generators = 0 is outside [1, 64]",
                      r.stderr)
        r = subprocess.run([RTLM, "sweep", "--help"], capture_output=True, text=True, env=env,
                           timeout=120)
        self.assertEqual(r.returncode, 0)
        self.assertIn("--scheduler", r.stdout)
        r = subprocess.run([RTLM, "sweep", ok], capture_output=True, text=True, timeout=120,
                           env=dict(os.environ, RTLM_PYTHON=os.path.join(SCRATCH, "no-python")))
        self.assertEqual(r.returncode, 2)
        self.assertIn("no Python at", r.stderr)

    def test_generators_and_random(self):
        pts = self.points("g1.yaml", """\
scenes: [example]
grid:
  example.generators: {range: [2, 8, 3]}
  example.generator.write_fraction: {linspace: [0, 1, 3]}
  example.generator.transactions: {geomspace: [10, 1000, 3]}
""")
        self.assertEqual(len(pts), 27)
        self.assertEqual(sorted({p["example.generators"] for p in pts}), ["2", "5", "8"])
        self.assertEqual(sorted({p["example.generator.write_fraction"] for p in pts}),
                         ["0", "0.5", "1"])
        self.assertEqual(sorted({float(p["example.generator.transactions"]) for p in pts}),
                         [10.0, 100.0, 1000.0])
        rnd = """\
scenes: [example, example-single]
random:
  samples: 5
  seed: SEED
  params:
    example.generators: {int: [1, 64]}
    example.generator.write_fraction: {uniform: [0.1, 0.9]}
    example.memory.latency: {choice: [10 ns, 20 ns]}
    example.generator.think_cycles: {logint: [1, 1000]}
    example.router.latency: {choice: [1 ns, 2 ns]}
    example.generator.bytes: {loguniform: [16, 256]}
"""
        a = self.points("r1.yaml", rnd.replace("SEED", "3"))
        b = self.points("r2.yaml", rnd.replace("SEED", "3"))
        c = self.points("r3.yaml", rnd.replace("SEED", "4"))
        self.assertEqual(len(a), 10)
        self.assertEqual(a, b)  # seeded: the same sample every time
        self.assertNotEqual(a, c)
        for p in a:
            self.assertTrue(1 <= int(p["example.generators"]) <= 64)
            self.assertTrue(0.1 <= float(p["example.generator.write_fraction"]) <= 0.9)
            self.assertIn(p["example.memory.latency"], ("10 ns", "20 ns"))
            self.assertTrue(1 <= int(p["example.generator.think_cycles"]) <= 1000)
            self.assertTrue(16 <= float(p["example.generator.bytes"]) <= 256)
        # out-of-range random bounds are caught too
        self.check("r4.yaml", rnd.replace("SEED", "1").replace("[1, 64]", "[1, 65]"),
                   "random.params.example.generators", "outside [1, 64]")
        # keys: the same inputs give the same key, whatever the order or section
        k1 = sweep.point_key(sweep.point_inputs({"scene": ("example", ""),
                                                 "example.generators": (2, "")}))
        k2 = sweep.point_key(sweep.point_inputs({"example.generators": ("2", ""),
                                                 "scene": ("example", "")}))
        self.assertEqual(k1, k2)


class Plot(unittest.TestCase):
    def test_line_and_heatmap(self):
        import plot_sweep  # here: matplotlib and pandas load slowly, the other groups skip it
        d = os.path.join(SCRATCH, "plot")
        shutil.rmtree(d, ignore_errors=True)
        os.makedirs(d)
        db = os.path.join(d, "p.sqlite")
        store = sweep.Store(db)
        i = 0
        for g in (1, 2, 4):
            for t in (100, 200):
                store.add({"key": f"k{i}", "sweep": "p", "idx": i, "status": "ok",
                           "example.generators": str(g), "example.generator.transactions": t,
                           "fps": 1000.0 / (g * t), "fidelity": "lt"})
                i += 1
        store.add({"key": "bad", "sweep": "p", "idx": i, "status": "failed",
                   "example.generators": "8", "example.generator.transactions": 100})
        for args in (["line", "--x", "example.generators", "--y", "fps", "--group",
                      "example.generator.transactions", "--logy"],
                     ["heatmap", "--x", "example.generators", "--y",
                      "example.generator.transactions", "--z", "fps"],
                     ["line", "--x", "example.generators*2", "--y", "fps*1000",
                      "--where", "\"example.generator.transactions\" = 100"]):
            png = os.path.join(d, f"{args[0]}{len(args)}.png")
            data = png + ".csv"
            err = io.StringIO()
            with contextlib.redirect_stderr(err):
                rc = plot_sweep.main([db] + args + ["--out", png, "--data", data])
            self.assertEqual(rc, 0, err.getvalue())
            with open(png, "rb") as fh:
                self.assertEqual(fh.read(8), b"\x89PNG\r\n\x1a\n")
            with open(data, newline="") as fh:
                table = list(csv.reader(fh))
            if args[0] == "heatmap":
                self.assertEqual(len(table), 1 + 2)  # two transactions rows, header
                self.assertEqual(len(table[0]), 1 + 3)  # three generator columns
                self.assertAlmostEqual(float(table[1][1]), 10.0)  # g = 1, t = 100
            elif len(args) == 8:
                self.assertEqual(len(table), 1 + 6)  # the failed point is left out
            else:
                self.assertEqual([r[0] for r in table[1:]], ["2", "4", "8"])
                self.assertAlmostEqual(float(table[1][1]), 10000.0)
        # the same chart from the database's CSV export: the same numbers
        csv_db = os.path.join(d, "p.csv")
        store.export_csv(csv_db)
        outs = []
        for src in (db, csv_db):
            data = os.path.join(d, os.path.basename(src) + ".data.csv")
            with contextlib.redirect_stderr(io.StringIO()):
                rc = plot_sweep.main([src, "line", "--x", "example.generators", "--y", "fps",
                                      "--group", "example.generator.transactions",
                                      "--relative-to", "1", "--out", data + ".png",
                                      "--data", data])
            self.assertEqual(rc, 0)
            with open(data) as fh:
                outs.append(fh.read())
        self.assertEqual(outs[0], outs[1])
        rel = list(csv.DictReader(io.StringIO(outs[0])))
        self.assertEqual([float(r["fps"]) for r in rel], [1.0, 0.5, 0.25, 1.0, 0.5, 0.25])
        for bad, needle in ((["line", "--x", "example.generatrs", "--y", "fps"],
                             "no column 'example.generatrs' (did you mean 'example.generators'"),
                            (["line", "--x", "example.generators", "--y", "fsp"],
                             "no column 'fsp' (did you mean 'fps'"),
                            (["heatmap", "--x", "example.generators", "--y", "fps"],
                             "give --z"),
                            (["line", "--x", "example.generators", "--y", "fps", "--where",
                              "fps < 0"], "no points")):
            err = io.StringIO()
            with contextlib.redirect_stderr(err):
                rc = plot_sweep.main([db] + bad + ["--out", os.path.join(d, "x.png")])
            self.assertEqual(rc, 2)
            self.assertIn(needle, err.getvalue())


def main():
    global RTLM, SCRATCH
    ap = argparse.ArgumentParser()
    ap.add_argument("--rtlm", required=True)
    ap.add_argument("--scratch", required=True)
    ap.add_argument("group", choices=["run", "kill", "cluster", "errors", "plot"])
    a, rest = ap.parse_known_args()
    RTLM, SCRATCH = os.path.abspath(a.rtlm), os.path.abspath(a.scratch)
    cls = {"run": Run, "kill": Kill, "cluster": Cluster, "errors": Errors, "plot": Plot}[a.group]
    suite = unittest.defaultTestLoader.loadTestsFromTestCase(cls)
    res = unittest.TextTestRunner(verbosity=2).run(suite)
    sys.exit(0 if res.wasSuccessful() else 1)


if __name__ == "__main__":
    main()
