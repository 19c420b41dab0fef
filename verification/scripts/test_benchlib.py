#!/usr/bin/env python3
"""Tests of verification/bench/benchlib.py, the bench results' one JSON schema (CTest
bench_schema; docs/performance.md, "Bench results: one JSON schema"): the committed results in
docs/ are valid, a document survives a write and a load (infinities too), `stamp`
completes a bench binary's file and wraps an old binary's bare list, and validation names
what is wrong.

    python verification/scripts/test_benchlib.py --scratch DIR
"""
import argparse
import json
import math
import os
import subprocess
import sys
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "verification", "bench"))
import benchlib  # noqa: E402

SCRATCH = None
# The bench results committed in docs/, with the bench that wrote each.
COMMITTED = {"data/bench-mpbr-rt.json": "mpbr-rt", "data/mpbr-ablations.json": "mpbr-ablations",
             "data/mpbr-conventions.json": "mpbr-conventions", "data/mpbr-widths.json": "mpbr-widths",
             "bench-tre.json": "tre", "data/bench-trace.json": "trace"}


class Schema(unittest.TestCase):
    def setUp(self):
        os.makedirs(SCRATCH, exist_ok=True)

    def test_committed_results(self):
        for f, bench in COMMITTED.items():
            doc = benchlib.load(os.path.join(ROOT, "docs", f))
            self.assertEqual(doc["bench"], bench, f)
            self.assertTrue(doc["rows"], f)
        # a few values as the runs recorded them (the conversion kept them)
        rt = benchlib.load(os.path.join(ROOT, "docs", "data", "bench-mpbr-rt.json"))
        lt = benchlib.select(rt, name="mpbr-default", fidelity="lt", metric="vs_functional")
        self.assertEqual([r["value"] for r in lt], [1.0720617202679459])
        self.assertEqual(lt[0]["goal"], 1.5)
        self.assertEqual(rt["commit"], "90f5e6fbaff6+dirty")
        w = benchlib.load(os.path.join(ROOT, "docs", "data", "mpbr-widths.json"))
        psnr = {r["width"]: r["value"] for r in benchlib.select(w, metric="psnr_db")}
        self.assertEqual(psnr[64], math.inf)
        self.assertAlmostEqual(psnr[24], 26.466940466689408)
        abl = benchlib.load(os.path.join(ROOT, "docs", "data", "mpbr-ablations.json"))
        med = {r["metric"]: r for r in benchlib.select(abl, name="median")}
        self.assertEqual(med["grts"]["published"], 42.8)

    def test_write_load_roundtrip(self):
        doc = benchlib.start("test", {"quick": True}, command="test")
        benchlib.row(doc, "a", "psnr_db", math.inf, "dB", width=64)
        benchlib.row(doc, "a", "fps", 2.5, "fps", fidelity="lt", published=None)
        benchlib.row(doc, "b", "ratio", None, "x", goal=5.0)
        path = benchlib.write(doc, os.path.join(SCRATCH, "t.json"))
        with open(path) as f:
            text = f.read()
        self.assertNotIn("Infinity", text)  # plain JSON
        json.loads(text)
        self.assertEqual(len([l for l in text.splitlines() if l.startswith('  {"name"')]), 3)
        back = benchlib.load(path)
        self.assertEqual(back["rows"][0]["value"], math.inf)
        self.assertEqual(back["rows"][1], {"name": "a", "metric": "fps", "value": 2.5, "unit": "fps",
                                           "fidelity": "lt", "published": None})
        self.assertIsNotNone(back["machine"]["load_average_end"])
        self.assertEqual(benchlib.select(back, name="b")[0]["goal"], 5.0)

    def test_stamp(self):
        # what bench_cell --json writes now, and what a binary from before the schema wrote
        new = {"schema": benchlib.SCHEMA, "bench": "cell", "command": None, "date": None, "commit": None,
               "machine": {}, "params": {"quick": True},
               "rows": [{"name": "1.bandwidth", "metric": "m", "value": 1.5, "unit": "GB/s"}]}
        old = [{"benchmark": "1.bandwidth", "metric": "m", "model": 1.5, "unit": "GB/s", "fidelity": "at"}]
        for i, data in enumerate((new, old)):
            path = os.path.join(SCRATCH, f"stamp{i}.json")
            with open(path, "w") as f:
                json.dump(data, f)
            r = subprocess.run([sys.executable, os.path.join(ROOT, "verification", "bench", "benchlib.py"),
                                "stamp", path, "--bench", "cell", "--command", "scripts/bench-cell --quick",
                                "--load-start", "0.5"], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
            doc = benchlib.load(path)
            self.assertEqual(doc["bench"], "cell")
            self.assertEqual(doc["command"], "scripts/bench-cell --quick")
            self.assertEqual(doc["machine"]["load_average_start"], 0.5)
            self.assertEqual(doc["machine"]["cores"], os.cpu_count())
            self.assertTrue(doc["date"])
            self.assertEqual(doc["rows"][0]["name"], "1.bandwidth")
            self.assertEqual(doc["rows"][0]["value"], 1.5)

    def test_invalid(self):
        good = {"schema": benchlib.SCHEMA, "bench": "x", "command": None, "date": None, "commit": None,
                "machine": {}, "params": {}, "rows": [{"name": "a", "metric": "m", "value": 1, "unit": "s"}]}
        benchlib.validate(good)
        for change, needle in (({"schema": "other/1"}, "schema is 'other/1'"),
                               ({"extra": 1}, "unknown keys ['extra']"),
                               ({"machine": {"gpu": "x"}}, "machine must be"),
                               ({"rows": [{"name": "a", "metric": "m", "unit": "s"}]}, "has no 'value'"),
                               ({"rows": [{"name": "a", "metric": "m", "value": "1", "unit": "s"}]},
                                "must be a number or null"),
                               ({"rows": [{"name": 3, "metric": "m", "value": 1, "unit": "s"}]},
                                "rows[0].name must be text")):
            with self.assertRaises(ValueError) as e:
                benchlib.validate({**good, **change}, "f.json")
            self.assertIn(needle, str(e.exception))
            self.assertIn("f.json", str(e.exception))
        with self.assertRaises(ValueError):
            benchlib.validate([good["rows"][0]])  # a bare list is not a result file
        r = subprocess.run([sys.executable, os.path.join(ROOT, "verification", "bench", "benchlib.py"), "check",
                            os.path.join(ROOT, "docs", "data", "speed-accuracy.json")],
                           capture_output=True, text=True)
        self.assertEqual(r.returncode, 1)  # not a bench result (docs/speed-accuracy.md has its shape)
        self.assertIn("schema is None", r.stderr)


def main():
    global SCRATCH
    ap = argparse.ArgumentParser()
    ap.add_argument("--scratch", required=True)
    a = ap.parse_args()
    SCRATCH = os.path.abspath(a.scratch)
    suite = unittest.defaultTestLoader.loadTestsFromTestCase(Schema)
    res = unittest.TextTestRunner(verbosity=2).run(suite)
    sys.exit(0 if res.wasSuccessful() else 1)


if __name__ == "__main__":
    main()
