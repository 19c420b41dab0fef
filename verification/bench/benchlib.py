#!/usr/bin/env python3
"""The one JSON shape every bench writes (schema rtlm-bench/1, docs/performance.md, "Bench
results: one JSON schema"), and the options every bench takes. Standard library only, so the
system python3 of the bench scripts can import it.

    {"schema": "rtlm-bench/1", "bench": "tre", "command": "scripts/bench-tre --quick ...",
     "date": "2026-12-25 08:30 UTC", "commit": "9ba106c0a1b2+dirty",
     "machine": {"cpu": "AMD EPYC", "cores": 2, "os": "Linux 6.1.0", "host": "vm",
                 "load_average_start": 0.9, "load_average_end": 1.0},
     "params": {"scene": "tre-benchmark", "frames": 2, "repeat": 1},
     "rows": [{"name": "host_speed", "metric": "host_s_per_frame_lt", "value": 1.54,
               "unit": "s", "fidelity": "lt", "published": null, ...}, ...]}

One row is one measured number: `name` (what was measured: a benchmark, workload, scene,
object or mesh), `metric`, `value` (a number or null; infinities as the strings "inf" and
"-inf" in the file, floats once loaded), `unit`. Optional row fields with the same meaning in
every bench: `published` (the paper's figure), `goal`, `fidelity`, `host_s`, `config`; any
other field qualifies the row (size_bytes, width, view_share, ...).

    python3 verification/bench/benchlib.py stamp FILE --bench NAME --command TEXT [--load-start L]
    python3 verification/bench/benchlib.py check FILE...
`stamp` completes a file a bench binary wrote (schema rows without the machine) with the
machine, commit, date and command; `check` validates files (exit 1 naming the problem).
"""
import argparse
import datetime
import json
import math
import os
import platform
import subprocess
import sys

SCHEMA = "rtlm-bench/1"
ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
TOP_KEYS = ("schema", "bench", "command", "date", "commit", "machine", "params", "rows")
ROW_KEYS = ("name", "metric", "value", "unit")
MACHINE_KEYS = ("cpu", "cores", "os", "host", "load_average_start", "load_average_end")


def add_build_args(ap, rtlm=True):
    """--build DIR and --no-build, the options of every bench; with rtlm, --rtlm PATH too
    (default DIR/rtlm). The Python benches never build (their scripts/ wrappers do), so they
    accept --no-build only to take the same command lines."""
    ap.add_argument("--build", metavar="DIR", default=os.path.join(ROOT, "build", "release"),
                    help="the build directory whose binaries to run (default build/release)")
    ap.add_argument("--no-build", action="store_true",
                    help="do not build first (these scripts never do; scripts/ wrappers pass it on)")
    if rtlm:
        ap.add_argument("--rtlm", help="the rtlm binary (default BUILD/rtlm)")


def rtlm_of(args):
    return args.rtlm or os.path.join(args.build, "rtlm")


def cpu_model():
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None


def machine():
    return {"cpu": cpu_model(), "cores": os.cpu_count(), "os": f"{platform.system()} {platform.release()}",
            "host": platform.node(), "load_average_start": os.getloadavg()[0], "load_average_end": None}


def commit():
    """The checked-out commit (12 digits), '+dirty' with uncommitted changes to tracked files."""
    def git(*a):
        return subprocess.run(["git", "-C", ROOT] + list(a), capture_output=True, text=True).stdout.strip()
    try:
        c = git("rev-parse", "--short=12", "HEAD")
        return (c + ("+dirty" if git("status", "--porcelain", "--untracked-files=no") else "")) or None
    except OSError:
        return None


def now():
    return datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")


def start(bench, params=None, command=None):
    """A new result document; the machine's load is taken now, the end load by write()."""
    if command is None:
        command = " ".join([os.path.relpath(sys.argv[0], ROOT)] + sys.argv[1:])
    return {"schema": SCHEMA, "bench": bench, "command": command, "date": now(), "commit": commit(),
            "machine": machine(), "params": dict(params or {}), "rows": []}


def row(doc, name, metric, value, unit, **extra):
    r = {"name": name, "metric": metric, "value": value, "unit": unit}
    r.update(extra)
    doc["rows"].append(r)
    return r


def _encode(x):
    if isinstance(x, float) and not math.isfinite(x):
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(x, dict):
        return {k: _encode(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_encode(v) for v in x]
    return x


def _decode_value(v):
    return float(v) if v in ("inf", "-inf", "nan") else v


def validate(doc, where="bench result"):
    """Raises ValueError naming the first problem."""
    if not isinstance(doc, dict):
        raise ValueError(f"{where}: not an object (a {SCHEMA} document)")
    if doc.get("schema") != SCHEMA:
        raise ValueError(f"{where}: schema is {doc.get('schema')!r}, not {SCHEMA!r}")
    for k in TOP_KEYS:
        if k not in doc:
            raise ValueError(f"{where}: no '{k}'")
    extra = [k for k in doc if k not in TOP_KEYS]
    if extra:
        raise ValueError(f"{where}: unknown keys {extra} (valid: {', '.join(TOP_KEYS)})")
    if not isinstance(doc["bench"], str) or not doc["bench"]:
        raise ValueError(f"{where}: bench must be a name")
    for k in ("command", "date", "commit"):
        if doc[k] is not None and not isinstance(doc[k], str):
            raise ValueError(f"{where}: {k} must be text or null")
    if not isinstance(doc["machine"], dict) or any(k not in MACHINE_KEYS for k in doc["machine"]):
        raise ValueError(f"{where}: machine must be an object with keys among {', '.join(MACHINE_KEYS)}")
    if not isinstance(doc["params"], dict):
        raise ValueError(f"{where}: params must be an object")
    if not isinstance(doc["rows"], list):
        raise ValueError(f"{where}: rows must be a list")
    for i, r in enumerate(doc["rows"]):
        if not isinstance(r, dict):
            raise ValueError(f"{where}: rows[{i}] is not an object")
        for k in ROW_KEYS:
            if k not in r:
                raise ValueError(f"{where}: rows[{i}] has no '{k}': {r}")
        for k in ("name", "metric", "unit"):
            if not isinstance(r[k], str):
                raise ValueError(f"{where}: rows[{i}].{k} must be text: {r}")
        v = r["value"]
        if not (v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) or
                v in ("inf", "-inf", "nan")):
            raise ValueError(f"{where}: rows[{i}].value must be a number or null: {r}")
    return doc


def dumps(doc):
    """The document as text: the header indented, one row per line (short diffs, one grep hit
    per row)."""
    def ordered(d, first):  # the schema's keys first (a C++ bench's JSON sorts them)
        return {**{k: d[k] for k in first if k in d}, **d}
    head = json.dumps({k: v for k, v in ordered(doc, TOP_KEYS).items() if k != "rows"}, indent=1,
                      allow_nan=False)
    rows = ",\n".join("  " + json.dumps(ordered(r, ROW_KEYS), allow_nan=False) for r in doc["rows"])
    return head[:-2] + ',\n "rows": [' + (f"\n{rows}\n ]" if rows else "]") + "\n}\n"


def write(doc, path):
    """Takes the end load, validates, writes (infinities as strings: JSON has none)."""
    if doc["machine"].get("load_average_start") is not None and doc["machine"].get("load_average_end") is None:
        doc["machine"]["load_average_end"] = os.getloadavg()[0]
    out = _encode(doc)
    validate(out, path)
    d = os.path.dirname(path)
    if d:
        os.makedirs(d, exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        f.write(dumps(out))
    return path


def load(path):
    """A validated document; row values "inf"/"-inf"/"nan" become floats."""
    with open(path, encoding="utf-8") as f:
        doc = json.load(f)
    validate(doc, path)
    for r in doc["rows"]:
        r["value"] = _decode_value(r["value"])
    return doc


def select(doc, **match):
    """The rows whose fields equal every given one: select(doc, name="1.bandwidth", fidelity="at")."""
    return [r for r in doc["rows"] if all(r.get(k) == v for k, v in match.items())]


def stamp(path, bench, command, load_start=None):
    """Completes what a bench binary wrote: machine, commit, date and command (the load now is
    the end load; load_start, taken by the caller before the binary ran). A bare list of rows
    (a binary built before the schema: `benchmark` for name, `model` for value) is wrapped
    first."""
    with open(path, encoding="utf-8") as f:
        data = json.load(f)
    if isinstance(data, list):
        rows = []
        for r in data:
            r = dict(r)
            if "benchmark" in r:
                r["name"] = r.pop("benchmark")
            if "model" in r:
                r["value"] = r.pop("model")
            rows.append(r)
        data = {"schema": SCHEMA, "bench": bench, "params": {}, "rows": rows}
    m = machine()
    m["load_average_end"] = m.pop("load_average_start")  # the bench has just finished
    m["load_average_start"] = load_start
    data.setdefault("machine", {})
    for k in MACHINE_KEYS:
        if data["machine"].get(k) is None:
            data["machine"][k] = m[k]
    data.setdefault("bench", bench)
    if not data.get("command"):
        data["command"] = command
    if not data.get("date"):
        data["date"] = now()
    if not data.get("commit"):
        data["commit"] = commit()
    data = _encode(data)
    validate(data, path)
    with open(path, "w", encoding="utf-8") as f:
        f.write(dumps(data))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("stamp", help="add machine, commit, date and command to a bench binary's JSON")
    s.add_argument("file")
    s.add_argument("--bench", required=True)
    s.add_argument("--command", required=True)
    s.add_argument("--load-start", type=float, help="the load average before the bench ran")
    c = sub.add_parser("check", help="validate result files")
    c.add_argument("files", nargs="+")
    a = ap.parse_args(argv)
    try:
        if a.cmd == "stamp":
            stamp(a.file, a.bench, a.command, a.load_start)
        else:
            for p in a.files:
                doc = load(p)
                print(f"{p}: {doc['bench']}, {len(doc['rows'])} rows")
    except (OSError, ValueError) as e:
        print(f"benchlib: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
