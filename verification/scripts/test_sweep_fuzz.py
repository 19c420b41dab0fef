#!/usr/bin/env python3
"""Property-based tests of scripts/sweep.py's sweep-file parser (CTest sweep_fuzz; issue 16's
fuzzing, docs/reliability.md "Fuzzing"), with hypothesis.

    python verification/scripts/test_sweep_fuzz.py --scratch DIR [--examples N]

For any file, bytes or a structure near a real sweep (the top-level keys, grid generators,
list entries, random distributions, with hostile numbers: huge, negative, zero, inf, nan,
booleans, nesting), `load_file` + `build_points` either return at most MAX_POINTS points or
raise SweepError (exit 2), never another exception, and within a 2 GB address-space limit.
Values a generator makes from finite bounds are finite. No rtlm is needed: the checks against
a scene's parameters (`validate`) are covered by test_sweep.py's errors group.
"""
import argparse
import json
import math
import os
import resource
import sys
import unittest

from hypothesis import HealthCheck, given, settings, strategies as st

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
import sweep  # noqa: E402
import yaml  # noqa: E402

SCRATCH = None
EXAMPLES = 300

numbers = st.one_of(
    st.integers(-3, 12), st.integers(), st.integers(-10**400, 10**400),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0, 1, -1, 10**6, 1e308, -1e308, 5e-324]),
    st.booleans())
scalars = st.one_of(numbers, st.text(max_size=8), st.none())
values = st.recursive(scalars, lambda c: st.one_of(st.lists(c, max_size=4),
                                                   st.dictionaries(st.text(max_size=6), c, max_size=3)),
                      max_leaves=12)
param = st.sampled_from(["example.generators", "tre.render.width", "cell.spes", "fidelity", "frames",
                         "scene", "set", "a..b", ""]) | st.text(max_size=10)
num_args = st.lists(numbers, max_size=4)
generator = st.one_of(
    st.lists(scalars, max_size=5),
    st.fixed_dictionaries({}, optional={"range": num_args, "linspace": num_args, "geomspace": num_args}),
    st.dictionaries(st.sampled_from(["range", "linspace", "geomspace", "other"]), num_args | values,
                    min_size=1, max_size=1),
    values)
distribution = st.one_of(
    st.dictionaries(st.sampled_from(list(sweep.RANDOM_KINDS) + ["normal"]), num_args | st.lists(scalars, max_size=4),
                    min_size=1, max_size=1),
    values)
sweep_doc = st.fixed_dictionaries({}, optional={
    "name": st.one_of(st.text(max_size=10), values),
    "scenes": st.one_of(st.sampled_from(["example", "tre-default"]), st.lists(st.text(max_size=8), max_size=3), values),
    "fidelity": st.one_of(st.sampled_from(list(sweep.FIDELITIES)), values),
    "frames": numbers,
    "set": st.dictionaries(param, scalars, max_size=3) | values,
    "grid": st.dictionaries(param, generator, max_size=3) | values,
    "list": st.lists(st.dictionaries(param, scalars, max_size=3), max_size=3) | values,
    "random": st.fixed_dictionaries({}, optional={
        "samples": numbers, "seed": numbers,
        "params": st.dictionaries(param, distribution, max_size=3)}) | values,
    "bogus": values,
})


# A YAML alias bomb: a 400-byte file whose value *a8 is 9^9 items when expanded or printed.
BOMB = ("scenes: example\nset:\n  x0: &a0 [x, x, x, x, x, x, x, x, x]\n" +
        "".join(f"  x{i}: &a{i} [{', '.join(['*a%d' % (i - 1)] * 9)}]\n" for i in range(1, 9))).encode()


def check_outcome(path, data):
    """The property: a bounded list of points, or SweepError; finite generated numbers."""
    try:
        name, points, extra = sweep.build_points(path, data)
    except sweep.SweepError:
        return
    assert isinstance(name, str)
    assert len(points) <= sweep.MAX_POINTS
    grid = data.get("grid") if isinstance(data.get("grid"), dict) else {}
    for k, spec in grid.items():
        if isinstance(spec, dict) and len(spec) == 1 and next(iter(spec)) in ("linspace", "geomspace"):
            args = next(iter(spec.values()))
            if all(isinstance(a, (int, float)) and math.isfinite(a) for a in args):
                for p in points:
                    v = p[str(k)][0]
                    assert math.isfinite(v), f"grid.{k} = {spec!r} gave {v!r}"


def write(name, content):
    path = os.path.join(SCRATCH, name)
    with open(path, "wb") as f:
        f.write(content)
    return path


class SweepFileProperties(unittest.TestCase):
    @settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck))
    @given(sweep_doc)
    def test_structures(self, data):
        check_outcome("fuzz.yaml", data)

    @settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck))
    @given(sweep_doc, st.sampled_from(["json", "yaml"]))
    def test_files_of_structures(self, data, kind):
        # Through the file: JSON (ints, strings; inf/nan are not JSON) or YAML.
        if kind == "json":
            text = json.dumps(data, default=str).encode()
        else:
            try:
                text = yaml.safe_dump(data).encode()
            except (yaml.YAMLError, ValueError, OverflowError):
                return
        path = write("s." + kind, text)
        try:
            loaded = sweep.load_file(path)
        except sweep.SweepError:
            return
        check_outcome(path, loaded)

    @settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck))
    @given(st.binary(max_size=400) | st.text(max_size=400).map(str.encode), st.sampled_from(["json", "yaml"]))
    def test_bytes(self, content, kind):
        path = write("b." + kind, content)
        try:
            data = sweep.load_file(path)
        except sweep.SweepError:
            return
        check_outcome(path, data)

    def test_hostile_examples(self):
        """Cases found by the properties above, and shapes hypothesis is unlikely to build."""
        cases = {
            # nesting deeper than the parsers' recursion
            "deep.json": b"[" * 100000 + b"]" * 100000,
            "deep.yaml": b"[" * 100000 + b"]" * 100000,
            # a YAML alias bomb: small file, a value whose repr would be 9^9 items
            "bomb.yaml": BOMB + b"grid: {example.generators: {range: *a8}}\n",
            "bomb2.yaml": BOMB + b"grid: {example.generators: *a8}\n",
            "bomb3.yaml": BOMB + b"list: [*a8]\n",
            "range.yaml": b"scenes: example\ngrid: {example.generators: {range: [0, 100000000000000000000000]}}\n",
            "logint.yaml": b"scenes: example\nrandom: {samples: 3, seed: 1, params: {k: {logint: [1, 1" +
                           b"0" * 400 + b"]}}}\n",
            "uniform.yaml": b"scenes: example\nrandom: {samples: 3, seed: 1, params: {k: {uniform: [0, .inf]}}}\n",
            "loguniform.yaml": b"scenes: example\nrandom: {samples: 3, seed: 1, params: {k: {loguniform: [1.0e-300, 1.0e+299]}}}\n",
            "linspace.yaml": b"scenes: example\ngrid: {k: {linspace: [-1.0e+308, 1.0e+308, 3]}}\n",
            "geomspace.yaml": b"scenes: example\ngrid: {k: {geomspace: [1.0e-308, 1.0e+308, 3]}}\n",
            "nan.yaml": b"scenes: example\ngrid: {k: {linspace: [.nan, 1, 3]}}\n",
        }
        for name, content in cases.items():
            with self.subTest(name):
                path = write(name, content)
                try:
                    data = sweep.load_file(path)
                except sweep.SweepError as e:
                    self.assertLess(len(str(e)), 10000, name)
                    continue
                try:
                    check_outcome(path, data)
                except sweep.SweepError as e:
                    self.assertLess(len(str(e)), 10000, name)


def main():
    global SCRATCH, EXAMPLES
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scratch", required=True)
    ap.add_argument("--examples", type=int, default=EXAMPLES, help="hypothesis examples per property")
    args, rest = ap.parse_known_args()
    SCRATCH, EXAMPLES = args.scratch, args.examples
    os.makedirs(SCRATCH, exist_ok=True)
    # Bounded memory: a parse that expands before it checks fails here rather than swap.
    resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))
    sys.setrecursionlimit(max(sys.getrecursionlimit(), 1000))
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)


if __name__ == "__main__":
    main()
