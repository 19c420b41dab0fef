#!/usr/bin/env python3
"""Architecture sweeps: run `rtlm run` over a grid, a list or a seeded random sample of
parameters, in parallel on Dask, into an SQLite database (docs/sweeps.md).

    .venv/bin/python scripts/sweep.py scripts/sweeps/tre-spes.yaml            # all local cores
    .venv/bin/python scripts/sweep.py FILE --workers 2 --out out/sweeps/x      # 2 local workers
    .venv/bin/python scripts/sweep.py FILE --scheduler tcp://host:8786         # a Dask cluster
    .venv/bin/python scripts/sweep.py FILE --dry-run                           # validate, list points
    .venv/bin/python scripts/sweep.py --db out/sweeps/x/results.sqlite --export-csv x.csv

A sweep file (YAML or JSON) holds:
    name: tre-spes                 # optional; default: the file's stem
    scenes: [tre-default]          # required: one scene or a list (a grid axis)
    fidelity: lt                   # optional: fixed --fidelity
    frames: 3                      # optional: fixed --frames
    assets: [my/meshes]            # optional: --assets folders (scenes/data/models is always searched)
    set: {tre.g5.enable: false}    # optional: fixed --set parameters
    grid:                          # optional: the Cartesian product of these axes
      cell.chips: [1, 2]
      cell.spes: {range: [1, 8]}   # also {linspace: [a, b, n]}, {geomspace: [a, b, n]}
    list:                          # optional: explicit points (each a mapping)
      - {cell.clock: 2400000000}
      - {cell.clock: 3200000000}
    random:                        # optional: a seeded random sample
      samples: 10
      seed: 1
      params:
        mpbr.rttc.fifo_depth: {int: [1, 64]}   # also logint, uniform, loguniform, choice
The points are scenes x grid x list x random (each part that is absent counts once); list
entries may name their own `scene` (then leave out `scenes`) to mix platforms. Any
axis may also be `fidelity`, `frames`, `assets` or `label` (a text column for grouping in
charts, not passed to rtlm). Every point runs `rtlm run` into its own
directory OUT/points/KEY, where KEY hashes the point's inputs; the database OUT/results.sqlite
holds one row per point, committed as each point finishes, so a rerun skips finished points and
a sweep killed midway loses none.

Exit codes: 0 the sweep ran (failed points are rows with status 'failed'; --fail-on-error
makes them exit 1), 2 a sweep-file or usage error, 130 interrupted (finished points kept).
"""
import argparse
import csv
import difflib
import hashlib
import itertools
import json
import math
import os
import random
import re
import signal
import socket
import sqlite3
import subprocess
import sys
import time

# Inputs that are not --set parameters; `label` is a free text column for grouping in charts
# (part of the point's key, not passed to rtlm).
RESERVED = ("scene", "fidelity", "frames", "assets", "label")
FIDELITIES = ("functional", "lt", "at", "cycle", "auto")
TOP_KEYS = ("name", "description", "scenes", "fidelity", "frames", "assets", "set", "grid",
            "list", "random")
RANDOM_KINDS = ("uniform", "loguniform", "int", "logint", "choice")
# Columns the sweep itself writes; report metrics with these names get a "report." prefix.
META_COLUMNS = ("key", "sweep", "idx", "status", "exit_code", "stderr_tail", "wall_s", "worker",
                "started_at", "finished_at", "out_dir", "command", "inputs", "report")
# Test-only hook (verification/scripts/test_sweep.py): points whose index is >= this number
# sleep for an hour before running, so a test can kill the sweep at a known point.
HANG_ENV = "RTLM_SWEEP_TEST_HANG_FROM"
# The most points one sweep may expand to, and the largest sweep file read: checked before
# anything is expanded or read, so a {range: [1, 1000000000]} axis cannot exhaust memory.
MAX_POINTS = 100_000
MAX_FILE_BYTES = 16 << 20
STDERR_TAIL = 2000
# rtlm children started by this process's thread workers, killed on Ctrl-C / SIGTERM.
_RUNNING = set()


class SweepError(Exception):
    """A sweep-file or usage error: exit code 2."""


def _short_repr():
    import reprlib
    r = reprlib.Repr()
    r.maxlevel, r.maxlist, r.maxtuple, r.maxdict, r.maxset = 3, 8, 8, 6, 8
    r.maxstring, r.maxother, r.maxlong = 80, 80, 40
    return r


_SHORT = _short_repr()


def short(v):
    """repr() for messages, bounded: a YAML alias bomb (a 400-byte file whose value is 9^9
    items) would otherwise be printed whole (found by verification/scripts/test_sweep_fuzz.py)."""
    return _SHORT.repr(v)


# ---------------------------------------------------------------- the sweep file

def load_file(path):
    import stat
    try:
        st = os.stat(path)
    except OSError as e:
        raise SweepError(f"{path}: cannot read: {e.strerror}")
    if not stat.S_ISREG(st.st_mode):  # a FIFO would block the open
        raise SweepError(f"{path}: not a regular file")
    if st.st_size > MAX_FILE_BYTES:
        raise SweepError(f"{path}: {st.st_size} bytes; a sweep file may have at most {MAX_FILE_BYTES}")
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        raise SweepError(f"{path}: cannot read: {e.strerror}")
    except UnicodeDecodeError as e:
        raise SweepError(f"{path}: not UTF-8 text (byte {e.start})")
    # Both parsers recurse per nesting level: "[[[[..." deeper than Python's stack is a
    # RecursionError, not a parse error (found by verification/scripts/test_sweep_fuzz.py).
    if path.endswith(".json"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise SweepError(f"{path}:{e.lineno}:{e.colno}: invalid JSON: {e.msg}")
        except RecursionError:
            raise SweepError(f"{path}: invalid JSON: nested too deeply")
    else:
        import yaml
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as e:
            mark = getattr(e, "problem_mark", None)
            where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else path
            raise SweepError(f"{where}: invalid YAML: {getattr(e, 'problem', None) or e}")
        except RecursionError:
            raise SweepError(f"{path}: invalid YAML: nested too deeply")
    if not isinstance(data, dict):
        raise SweepError(f"{path}: the sweep must be a mapping (name, scenes, grid, ...), "
                         f"not {type(data).__name__}")
    return data


def is_scalar(v):
    return isinstance(v, (str, int, float, bool))


def expand_values(where, spec):
    """The values of one grid axis: a list, or a {range|linspace|geomspace: [...]} mapping."""
    if isinstance(spec, list):
        if not spec:
            raise SweepError(f"{where}: empty list of values")
        for i, v in enumerate(spec):
            if not (is_scalar(v) or (isinstance(v, list) and all(isinstance(a, str) for a in v))):
                raise SweepError(f"{where}[{i}]: a value must be a number, string or boolean, "
                                 f"not {type(v).__name__}")
        return list(spec)
    if isinstance(spec, dict) and len(spec) == 1:
        (kind, args), = spec.items()
        nums = isinstance(args, list) and all(isinstance(a, (int, float)) and
                                              not isinstance(a, bool) for a in args)
        if kind == "range":
            if not nums or len(args) not in (2, 3) or not all(isinstance(a, int) for a in args):
                raise SweepError(f"{where}.range: needs [start, stop] or [start, stop, step] "
                                 f"integers (stop included), got {short(args)}")
            step = args[2] if len(args) == 3 else 1
            if step == 0:
                raise SweepError(f"{where}.range: step must not be 0")
            r = range(args[0], args[1] + (1 if step > 0 else -1), step)
            try:
                count = len(r)
            except OverflowError:  # more than sys.maxsize values
                count = math.inf
            if count > MAX_POINTS:
                raise SweepError(f"{where}.range: {short(args)} gives {count} values; a sweep may have "
                                 f"at most {MAX_POINTS} points")
            vals = list(r)
            if not vals:
                raise SweepError(f"{where}.range: {short(args)} gives no values")
            return vals
        if kind in ("linspace", "geomspace"):
            if not nums or len(args) != 3 or not isinstance(args[2], int) or args[2] < 1 or \
                    not all(math.isfinite(a) for a in args[:2]):
                raise SweepError(f"{where}.{kind}: needs [first, last, count] with finite first and "
                                 f"last and count a positive integer, got {short(args)}")
            a, b, n = args
            if n > MAX_POINTS:
                raise SweepError(f"{where}.{kind}: count {n}; a sweep may have at most "
                                 f"{MAX_POINTS} points")
            if kind == "geomspace" and (a <= 0 or b <= 0):
                raise SweepError(f"{where}.geomspace: first and last must be > 0, got {short(args)}")
            if n == 1:
                return [a]
            # b - a or b / a can overflow for finite a and b: then the weighted forms, which
            # stay finite (the usual forms otherwise: they give 10, 100, 1000 exactly).
            if kind == "linspace":
                if math.isfinite(b - a):
                    return [a + (b - a) * i / (n - 1) for i in range(n)]
                return [a * (1 - i / (n - 1)) + b * (i / (n - 1)) for i in range(n)]
            if math.isfinite(b / a) and b / a > 0:
                return [a * (b / a) ** (i / (n - 1)) for i in range(n)]
            la, lb = math.log(a), math.log(b)
            return [math.exp(la * (1 - i / (n - 1)) + lb * (i / (n - 1))) for i in range(n)]
        raise SweepError(f"{where}: unknown value generator '{kind}' "
                         f"(valid: a list, range, linspace, geomspace)")
    raise SweepError(f"{where}: expected a list of values or one of "
                     f"{{range|linspace|geomspace: [...]}}, got {short(spec)}")


def sample_value(where, spec, rng):
    if not (isinstance(spec, dict) and len(spec) == 1):
        raise SweepError(f"{where}: expected one of {{{'|'.join(RANDOM_KINDS)}: [...]}}, "
                         f"got {short(spec)}")
    (kind, args), = spec.items()
    if kind == "choice":
        if not isinstance(args, list) or not args or not all(is_scalar(a) for a in args):
            raise SweepError(f"{where}.choice: needs a non-empty list of values, got {short(args)}")
        return args[rng.randrange(len(args))]
    if kind not in RANDOM_KINDS:
        raise SweepError(f"{where}: unknown distribution '{kind}' "
                         f"(valid: {', '.join(RANDOM_KINDS)})")
    if not (isinstance(args, list) and len(args) == 2 and
            all(isinstance(a, (int, float)) and not isinstance(a, bool) and
                abs(a) < 1e300 for a in args)):  # also refuses inf, nan, and ints beyond floats
        raise SweepError(f"{where}.{kind}: needs [low, high] finite numbers (|x| < 1e300), "
                         f"got {short(args)}")
    lo, hi = args
    if lo > hi:
        raise SweepError(f"{where}.{kind}: low {lo} is above high {hi}")
    if kind in ("int", "logint"):
        if not all(isinstance(a, int) for a in args):
            raise SweepError(f"{where}.{kind}: needs integer bounds, got {short(args)}")
        if kind == "int":
            return rng.randint(lo, hi)
        if lo <= 0:
            raise SweepError(f"{where}.logint: low must be > 0, got {lo}")
        # log-uniform over [lo, hi + 1), rounded down: every integer in range can be drawn
        return min(hi, int(math.exp(rng.uniform(math.log(lo), math.log(hi + 1)))))
    if kind == "uniform":
        return rng.uniform(lo, hi)
    if lo <= 0:
        raise SweepError(f"{where}.loguniform: low must be > 0, got {lo}")
    return math.exp(rng.uniform(math.log(lo), math.log(hi)))


def build_points(path, data):
    """The sweep's name, its points (a list of {input: (value, where)}, in a fixed order) and
    the random distributions' bounds and choices to check as well."""
    for k in data:
        if k not in TOP_KEYS:
            hint = difflib.get_close_matches(str(k), TOP_KEYS, 1)
            raise SweepError(f"{path}: unknown key '{k}'" +
                             (f" (did you mean '{hint[0]}'?)" if hint else "") +
                             f"; valid keys: {', '.join(TOP_KEYS)}")
    name = data.get("name", os.path.splitext(os.path.basename(path))[0])
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise SweepError(f"{path}: name: must be letters, digits, '_', '.', '-', got {short(name)}")

    lst = data.get("list")
    list_scenes_only = isinstance(lst, list) and lst and \
        all(isinstance(e, dict) and "scene" in e for e in lst)
    if "scenes" not in data and not list_scenes_only:
        raise SweepError(f"{path}: scenes: missing (one scene or a list; see `rtlm list`; "
                         f"or give a scene in every list entry)")
    scenes = data.get("scenes", [])
    if isinstance(scenes, str):
        scenes = [scenes]
    if "scenes" in data and not (isinstance(scenes, list) and scenes and
                                 all(isinstance(s, str) for s in scenes)):
        raise SweepError(f"{path}: scenes: must be a scene name or a non-empty list of names, "
                         f"got {short(data['scenes'])}")
    if scenes and list_scenes_only:
        raise SweepError(f"{path}: list: entries name their scene, so drop the top-level "
                         f"'scenes' (or the entries' 'scene')")

    fixed = {}  # input -> (value, where)
    for k in ("fidelity", "frames", "assets"):
        if k in data:
            fixed[k] = (data[k], f"{path}: {k}")
    sets = data.get("set", {})
    if not isinstance(sets, dict):
        raise SweepError(f"{path}: set: must be a mapping parameter: value, got {short(sets)}")
    for k, v in sets.items():
        if k in RESERVED:
            raise SweepError(f"{path}: set.{k}: '{k}' is not a --set parameter; give it at the "
                             f"top level")
        fixed[str(k)] = (v, f"{path}: set.{k}")

    extra = []  # (input, value, where): values to check that are not in any point
    axes = [[{"scene": (s, f"{path}: scenes[{i}]")} for i, s in enumerate(scenes)]] \
        if scenes else []
    owner = {k: "set" if k not in RESERVED else k for k in fixed}

    def claim(k, section):
        if k == "scene" and not (section == "list" and list_scenes_only):
            raise SweepError(f"{path}: {section}.scene: sweep scenes with the top-level "
                             f"'scenes' (or give a scene in every list entry)")
        if k in owner and owner[k] != section:
            raise SweepError(f"{path}: {section}.{k}: '{k}' is also given in {owner[k]}; "
                             f"give each input in one place")
        owner[k] = section

    grid = data.get("grid", {})
    if not isinstance(grid, dict):
        raise SweepError(f"{path}: grid: must be a mapping parameter: values, got {short(grid)}")
    for k, spec in grid.items():
        claim(str(k), "grid")
        vals = expand_values(f"{path}: grid.{k}", spec)
        axes.append([{str(k): (v, f"{path}: grid.{k}[{i}]")} for i, v in enumerate(vals)])

    if lst is not None:
        if not (isinstance(lst, list) and lst):
            raise SweepError(f"{path}: list: must be a non-empty list of mappings, got {short(lst)}")
        entries = []
        for i, e in enumerate(lst):
            if not isinstance(e, dict) or not e:
                raise SweepError(f"{path}: list[{i}]: must be a non-empty mapping "
                                 f"parameter: value, got {short(e)}")
            for k in e:
                claim(str(k), "list")
            entries.append({str(k): (v, f"{path}: list[{i}].{k}") for k, v in e.items()})
            if not isinstance(e.get("scene", ""), str):
                raise SweepError(f"{path}: list[{i}].scene: must be a scene name")
        axes.append(entries)

    rnd = data.get("random")
    if rnd is not None:
        if not isinstance(rnd, dict):
            raise SweepError(f"{path}: random: must be a mapping (samples, seed, params)")
        for k in rnd:
            if k not in ("samples", "seed", "params"):
                raise SweepError(f"{path}: random.{k}: unknown key (valid: samples, seed, params)")
        n = rnd.get("samples")
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise SweepError(f"{path}: random.samples: must be a positive integer, got {short(n)}")
        if n > MAX_POINTS:
            raise SweepError(f"{path}: random.samples: {n}; a sweep may have at most {MAX_POINTS} points")
        seed = rnd.get("seed")
        if not isinstance(seed, int) or isinstance(seed, bool):
            raise SweepError(f"{path}: random.seed: must be an integer (the sample is seeded so "
                             f"a rerun draws the same points), got {short(seed)}")
        params = rnd.get("params")
        if not isinstance(params, dict) or not params:
            raise SweepError(f"{path}: random.params: must be a non-empty mapping "
                             f"parameter: {{distribution: [...]}}")
        for k, spec in params.items():
            claim(str(k), "random")
            # the distribution's bounds (or choices) are checked against the parameter's
            # range too, not only the values this seed happens to draw
            if isinstance(spec, dict) and len(spec) == 1:
                (kind, a), = spec.items()
                if isinstance(a, list):
                    extra += [(str(k), v, f"{path}: random.params.{k}.{kind}[{i}]")
                              for i, v in enumerate(a) if is_scalar(v)]
        rng = random.Random(seed)
        entries = []
        for i in range(n):
            entries.append({str(k): (sample_value(f"{path}: random.params.{k}", spec, rng),
                                     f"{path}: random.params.{k} (sample {i})")
                            for k, spec in params.items()})
        axes.append(entries)

    return name, points_of(axes, fixed, path), extra


def points_of(axes, fixed, path="sweep"):
    total = 1
    for a in axes:
        total *= len(a)
    if total > MAX_POINTS:
        sizes = " x ".join(str(len(a)) for a in axes)
        raise SweepError(f"{path}: the sweep expands to {sizes} = {total} points; at most {MAX_POINTS} "
                         f"are allowed (split it, or use random sampling)")
    points = []
    for combo in itertools.product(*axes):
        p = dict(fixed)
        for part in combo:
            p.update(part)
        points.append(p)
    return points


# ---------------------------------------------------------------- checking against rtlm

_LIST_CACHE = {}


def rtlm_output(rtlm, args):
    """The stdout of `rtlm ARGS` (a `list` command), cached per binary and arguments."""
    ck = (os.path.abspath(rtlm), tuple(args))
    if ck in _LIST_CACHE:
        return _LIST_CACHE[ck]
    try:
        r = subprocess.run([rtlm] + args, capture_output=True, text=True, timeout=120)
    except OSError as e:
        raise SweepError(f"cannot run {rtlm}: {e.strerror} (build it: cmake --build "
                         f"build/release --target rtlm, or pass --rtlm PATH)")
    if r.returncode != 0:
        raise SweepError(f"`{rtlm} {' '.join(args)}` failed ({r.returncode}): {r.stderr.strip()}")
    _LIST_CACHE[ck] = r.stdout
    return r.stdout


def list_scenes(rtlm):
    out = rtlm_output(rtlm, ["list"])
    scenes, on = [], False
    for line in out.splitlines():
        if line.startswith("Scenes:"):
            on = True
        elif on and line.startswith("  "):
            scenes.append(line.split()[0])
        elif on and line.strip():
            on = False
    return scenes


def parse_params_table(text):
    """{name: (range text)} from the table `rtlm list --params --scene S` prints."""
    params, cols = {}, None
    for line in text.splitlines():
        if line.startswith("NAME "):
            cols = {h: line.index(h) for h in ("NAME", "VALUE", "DEFAULT", "UNIT",
                                               "RANGE/CHOICES", "DESCRIPTION")}
            continue
        if cols is None or not line.strip() or line.startswith("Parameters"):
            continue
        name = line[:cols["VALUE"]].strip()
        rng = line[cols["RANGE/CHOICES"]:cols["DESCRIPTION"]].strip()
        params[name] = rng
    return params


def check_range(where, name, value, rng):
    """An error text if value is outside the range/choices rtlm lists, else None."""
    if isinstance(value, bool):
        value = "true" if value else "false"
    if "|" in rng and not rng.startswith("["):
        choices = rng.split("|")
        if str(value) not in choices:
            return f"{where}: {name} = {short(value)} is not one of {rng}"
        return None
    m = re.fullmatch(r"\[([-+0-9.eE]+), ([-+0-9.eE]+)\]", rng)
    if not m:
        return None  # durations ('[0 s, 10 ms]') and free text: rtlm checks them itself
    lo, hi = float(m.group(1)), float(m.group(2))
    try:
        x = float(value)
    except (TypeError, ValueError):
        return f"{where}: {name} = {short(value)} is not a number (range {rng})"
    if not (lo <= x <= hi):
        return f"{where}: {name} = {short(value)} is outside {rng}"
    return None


def package_tables():
    """(scenes, {scene: {name: range text}} on demand) from the rtlm Python package."""
    rtlm_pkg = import_package()
    cache = {}

    def table(scene):
        if scene not in cache:
            cache[scene] = dict(rtlm_pkg.params(scene)["range"])
        return cache[scene]
    return rtlm_pkg.scenes(), table


def validate(points, extra, rtlm, in_process=False):
    """Every scene exists, every parameter belongs to its scene's platform and lies in range
    (as `rtlm list` says, or the rtlm package with in_process)."""
    if in_process:
        scenes, table_of = package_tables()
    else:
        # the `rtlm list` calls at once (each is a process start, ~0.5 s)
        from concurrent.futures import ThreadPoolExecutor
        wanted = sorted({p["scene"][0] for p in points})
        with ThreadPoolExecutor(max_workers=min(8, len(wanted) + 1)) as pool:
            jobs = [pool.submit(rtlm_output, rtlm, ["list"])] + \
                   [pool.submit(rtlm_output, rtlm, ["list", "--params", "--scene", s])
                    for s in wanted]
            for j in jobs:
                try:
                    j.result()
                except SweepError:
                    pass  # an unknown scene: reported below with its place in the file
        scenes = list_scenes(rtlm)

        def table_of(scene):
            return parse_params_table(rtlm_output(rtlm, ["list", "--params", "--scene", scene]))
    tables = {}
    checked_extra = set()
    for p in points:
        scene, where = p["scene"]
        if scene not in scenes:
            hint = difflib.get_close_matches(scene, scenes, 1)
            raise SweepError(f"{where}: unknown scene '{scene}'" +
                             (f" (did you mean '{hint[0]}'?)" if hint else "") +
                             " (see `rtlm list`)")
        if scene not in tables:
            tables[scene] = table_of(scene)
        table = tables[scene]
        checks = list(p.items())
        if scene not in checked_extra:
            checked_extra.add(scene)
            checks += [(k, (v, where)) for k, v, where in extra]
        for k, (v, where) in checks:
            if k == "scene":
                continue
            if k == "fidelity":
                if v not in FIDELITIES:
                    raise SweepError(f"{where}: fidelity = {short(v)} is not one of "
                                     f"{', '.join(FIDELITIES)}")
            elif k == "frames":
                if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                    raise SweepError(f"{where}: frames = {short(v)} must be a positive integer")
            elif k == "label":
                if not isinstance(v, str):
                    raise SweepError(f"{where}: label must be a string, got {short(v)}")
            elif k == "assets":
                dirs = [v] if isinstance(v, str) else v
                if not (isinstance(dirs, list) and all(isinstance(d, str) for d in dirs)):
                    raise SweepError(f"{where}: assets must be a folder or a list of folders")
                for d in dirs:
                    if not os.path.isdir(d):
                        raise SweepError(f"{where}: assets folder '{d}' does not exist")
            else:
                if k not in table:
                    hint = difflib.get_close_matches(k, list(table), 1)
                    raise SweepError(f"{where}: unknown parameter '{k}' for scene '{scene}'" +
                                     (f" (did you mean '{hint[0]}'?)" if hint else "") +
                                     f" (see `rtlm list --params --scene {scene}`)")
                if not is_scalar(v):
                    raise SweepError(f"{where}: {k}: a value must be a number, string or "
                                     f"boolean, got {short(v)}")
                err = check_range(where, k, v, table[k])
                if err:
                    raise SweepError(err)


# ---------------------------------------------------------------- one point

def set_text(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(int(v)) if v.is_integer() and abs(v) < 2**53 else repr(v)
    return str(v)


def point_inputs(p):
    """The point's inputs as plain values: {scene, fidelity?, frames?, assets?, param: text}."""
    out = {}
    for k, (v, _) in p.items():
        if k == "assets":
            out[k] = [v] if isinstance(v, str) else list(v)
        elif k in RESERVED:
            out[k] = v
        else:
            out[k] = set_text(v)
    return out


def point_key(inputs):
    canon = json.dumps(inputs, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canon.encode()).hexdigest()[:16]


def command_of(rtlm, inputs, out_dir):
    cmd = [rtlm, "run", inputs["scene"], "--out", out_dir, "--quiet"]
    if "fidelity" in inputs:
        cmd += ["--fidelity", inputs["fidelity"]]
    if "frames" in inputs:
        cmd += ["--frames", str(inputs["frames"])]
    for d in inputs.get("assets", []):
        cmd += ["--assets", d]
    for k in sorted(inputs):
        if k not in RESERVED:
            cmd += ["--set", f"{k}={inputs[k]}"]
    return cmd


def _die_with_parent():
    # The rtlm child dies with the worker that started it (Linux), so a killed sweep leaves
    # no orphaned simulations behind.
    try:
        import ctypes
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def import_package():
    """The rtlm Python package (--in-process; docs/python.md), or a SweepError saying how to get it."""
    try:
        import rtlm as rtlm_pkg
    except ImportError as e:
        raise SweepError(f"--in-process: cannot import the rtlm package ({e}); install it with "
                         f"scripts/setup (pip install -e .)")
    return rtlm_pkg


def run_point_in_process(task, res):
    """One point through rtlm.run in this worker (the GIL is released while it simulates):
    the exit code and messages the `rtlm run` subprocess would have had."""
    rtlm_pkg = import_package()
    inputs = task["inputs"]
    deadline = time.monotonic() + task["timeout"] if task.get("timeout") else None
    try:
        r = rtlm_pkg.run(inputs["scene"], fidelity=inputs.get("fidelity", "auto"),
                         frames=inputs.get("frames"), assets=inputs.get("assets"),
                         set={k: v for k, v in inputs.items() if k not in RESERVED},
                         out=task["out_dir"],
                         stop=(lambda: time.monotonic() > deadline) if deadline else None)
        res["exit_code"] = 0
        res["stderr_tail"] = r.log[-STDERR_TAIL:]
    except rtlm_pkg.Interrupted as e:
        res["exit_code"] = None
        res["stderr_tail"] = (e.log + f"\nsweep: timed out after {task['timeout']} s")[-STDERR_TAIL:]
    except rtlm_pkg.Error as e:
        res["exit_code"] = e.exit_code
        res["stderr_tail"] = e.log[-STDERR_TAIL:]


def run_point(task):
    """Runs on a Dask worker: one `rtlm run` (a subprocess, or rtlm.run in this process with
    --in-process), its report.json read back. Returns a plain dict."""
    if task.get("hang"):
        time.sleep(3600)
    os.makedirs(task["out_dir"], exist_ok=True)
    report_path = os.path.join(task["out_dir"], "report.json")
    if os.path.exists(report_path):
        os.remove(report_path)  # a stale report from a killed run must not pass for this one
    started = time.time()
    t0 = time.monotonic()
    res = {"key": task["key"], "worker": socket.gethostname(), "started_at": started}
    proc = None
    if task.get("in_process"):
        run_point_in_process(task, res)
    else:
        try:
            proc = subprocess.Popen(task["cmd"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                    text=True, errors="replace", preexec_fn=_die_with_parent)
        except OSError as e:
            res["exit_code"] = None
            res["stderr_tail"] = f"sweep: cannot run {task['cmd'][0]}: {e.strerror}"
    if proc is not None:
        _RUNNING.add(proc)
        try:
            _, err = proc.communicate(timeout=task.get("timeout"))
            res["exit_code"] = proc.returncode
            res["stderr_tail"] = err[-STDERR_TAIL:]
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
            res["exit_code"] = None
            res["stderr_tail"] = ((err or "") +
                                  f"\nsweep: timed out after {task['timeout']} s")[-STDERR_TAIL:]
        finally:
            _RUNNING.discard(proc)
    res["wall_s"] = time.monotonic() - t0
    res["finished_at"] = time.time()
    report = None
    try:
        with open(report_path, encoding="utf-8") as f:
            report = json.load(f)
    except (OSError, json.JSONDecodeError):
        pass
    res["report"] = report
    ok = res["exit_code"] == 0 and report is not None
    if res["exit_code"] == 0 and report is None:
        res["stderr_tail"] += "\nsweep: rtlm exited 0 but wrote no readable report.json"
    res["status"] = "ok" if ok else "failed"
    return res


# ---------------------------------------------------------------- the database

def flatten(obj, prefix, out, with_stats):
    """Scalars of report.json by dotted path; lists stay in the `report` JSON column."""
    for k, v in obj.items():
        name = f"{prefix}{k}"
        if prefix == "" and k == "params":
            continue  # every parameter's value: kept in the report column
        if prefix == "" and k == "stats":
            if with_stats:
                flatten_stats(v, "stats.", out)
            continue
        if isinstance(v, dict):
            flatten(v, name + ".", out, with_stats)
        elif isinstance(v, bool):
            out[name] = int(v)
        elif isinstance(v, (int, float, str)) or v is None:
            out[name] = v


def flatten_stats(obj, prefix, out):
    for k, v in obj.items():
        if isinstance(v, dict) and "value" in v and not isinstance(v["value"], dict):
            if isinstance(v["value"], (int, float)):
                out[f"{prefix}{k}"] = v["value"]
        elif isinstance(v, dict):
            flatten_stats(v, f"{prefix}{k}.", out)


class Store:
    """The sweep's SQLite database: table `points`, one row per point, keyed by its hash."""

    def __init__(self, path):
        d = os.path.dirname(path)
        if d:
            os.makedirs(d, exist_ok=True)
        self.db = sqlite3.connect(path)
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute(
            "CREATE TABLE IF NOT EXISTS points (key TEXT PRIMARY KEY, sweep TEXT, idx INTEGER, "
            "status TEXT, exit_code INTEGER, stderr_tail TEXT, wall_s REAL, worker TEXT, "
            "started_at REAL, finished_at REAL, out_dir TEXT, command TEXT, inputs TEXT, "
            "report TEXT)")
        self.db.commit()
        self.columns = self._columns()
        self.warned = False

    def _columns(self):
        return [r[1] for r in self.db.execute("PRAGMA table_info(points)")]

    def done(self, retry_failed):
        q = "SELECT key FROM points WHERE status = 'ok'" if retry_failed else \
            "SELECT key FROM points WHERE status IN ('ok', 'failed')"
        return {r[0] for r in self.db.execute(q)}

    def touch(self, key, sweep, idx):
        self.db.execute("UPDATE points SET sweep = ?, idx = ? WHERE key = ?", (sweep, idx, key))

    def add(self, row):
        for c in list(row):
            if c not in self.columns:
                try:
                    self.db.execute(f'ALTER TABLE points ADD COLUMN "{c.replace(chr(34), "")}"')
                    self.columns.append(c)
                except sqlite3.OperationalError as e:  # SQLite's 2000-column limit
                    if not self.warned:
                        print(f"sweep: warning: {e}: column '{c}' and later new columns are "
                              f"not stored (report.json in the point's folder has them)",
                              file=sys.stderr)
                        self.warned = True
                    del row[c]
        cols = ", ".join(f'"{c}"' for c in row)
        marks = ", ".join("?" for _ in row)
        self.db.execute(f"INSERT OR REPLACE INTO points ({cols}) VALUES ({marks})",
                        list(row.values()))
        self.db.commit()  # per point: a killed sweep keeps every finished result

    def export_csv(self, path):
        cols = [c for c in self._columns() if c != "report"]
        rows = self.db.execute("SELECT " + ", ".join(f'"{c}"' for c in cols) +
                               " FROM points ORDER BY sweep, idx")
        d = os.path.dirname(path)
        if d:
            os.makedirs(d, exist_ok=True)
        with open(path, "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(cols)
            n = 0
            for r in rows:
                w.writerow(["" if v is None else v for v in r])
                n += 1
        return n


def column_value(v):
    """A parameter's --set text as the database stores it: a number if it reads as one."""
    if isinstance(v, str):
        for conv in (int, float):
            try:
                x = conv(v)
                return x if conv is int or math.isfinite(x) else v
            except ValueError:
                pass
    return v


def make_row(task, res, with_stats):
    row = {"key": task["key"], "sweep": task["sweep"], "idx": task["idx"],
           "status": res["status"], "exit_code": res["exit_code"],
           "stderr_tail": res["stderr_tail"], "wall_s": res["wall_s"], "worker": res["worker"],
           "started_at": res["started_at"], "finished_at": res["finished_at"],
           "out_dir": task["out_dir"], "command": " ".join(task["cmd"]),
           "inputs": json.dumps(task["inputs"], sort_keys=True)}
    for k, v in task["inputs"].items():
        row[k] = json.dumps(v) if isinstance(v, list) else column_value(v)
    rep = res["report"]
    if rep is not None:
        row["report"] = json.dumps({k: v for k, v in rep.items() if k != "stats"})
        metrics = {}
        flatten(rep, "", metrics, with_stats)
        for k, v in metrics.items():
            row[f"report.{k}" if k in row or k in META_COLUMNS else k] = v
    return row


# ---------------------------------------------------------------- running

class Progress:
    """tqdm on a terminal, nothing otherwise."""

    def __init__(self, total, skipped):
        self.bar = None
        if sys.stderr.isatty() and total:
            try:
                from tqdm import tqdm
                self.bar = tqdm(total=total, file=sys.stderr, unit="point",
                                desc=f"sweep ({skipped} already done)", dynamic_ncols=True)
            except ImportError:
                pass

    def update(self, failed):
        if self.bar:
            self.bar.set_postfix(failed=failed)
            self.bar.update(1)

    def close(self):
        if self.bar:
            self.bar.close()


def run_sweep(args, name, points):
    rtlm = os.path.abspath(args.rtlm)
    out = os.path.abspath(args.out or os.path.join("out", "sweeps", name))
    db_path = os.path.abspath(args.db or os.path.join(out, "results.sqlite"))
    store = Store(db_path)
    hang_from = os.environ.get(HANG_ENV)
    hang_from = int(hang_from) if hang_from else None

    done = set() if args.force else store.done(args.retry_failed)
    todo, skipped = [], 0
    for idx, p in enumerate(points):
        inputs = point_inputs(p)
        key = point_key(inputs)
        if key in done:
            store.touch(key, name, idx)
            skipped += 1
            continue
        pdir = os.path.join(out, "points", key)
        todo.append({"key": key, "sweep": name, "idx": idx, "inputs": inputs, "out_dir": pdir,
                     "cmd": command_of(rtlm, inputs, pdir), "timeout": args.timeout,
                     "in_process": args.in_process,
                     "hang": hang_from is not None and idx >= hang_from})
    store.db.commit()
    print(f"sweep {name}: {len(points)} points, {skipped} already in {db_path}, "
          f"{len(todo)} to run", file=sys.stderr)
    if not todo:
        return 0, 0

    from dask.distributed import Client, LocalCluster, as_completed
    cluster = None
    if args.scheduler:
        client = Client(args.scheduler)
    else:
        workers = args.workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                               processes=args.processes, dashboard_address=None)
        client = Client(cluster)
    bar = Progress(len(todo), skipped)
    by_key = {t["key"]: t for t in todo}
    futures = [client.submit(run_point, t, key=f"rtlm-point-{t['key']}", pure=False,
                             retries=0) for t in todo]
    counts = {"ok": 0, "failed": 0}
    try:
        for fut in as_completed(futures):
            try:
                res = fut.result()
            except Exception as e:  # the worker died: not stored, so a rerun retries it
                print(f"sweep: point lost ({type(e).__name__}: {e}); rerun to retry it",
                      file=sys.stderr)
                continue
            task = by_key[res["key"]]
            store.add(make_row(task, res, args.stats))
            # The row is committed: let the scheduler forget the result. A result the client
            # still holds lives in its worker's memory, and when that worker dies the scheduler
            # recomputes it (the point would run a second time into its folder).
            fut.release()
            counts[res["status"]] += 1
            if res["status"] != "ok":
                lines = [l for l in res["stderr_tail"].splitlines() if l.strip()]
                first = next((l for l in lines if l.startswith(("rtlm:", "sweep:"))),
                             lines[0] if lines else "")
                msg = f"sweep: point {task['idx']} failed (exit {res['exit_code']}): {first}"
                if bar.bar:
                    bar.bar.write(msg, file=sys.stderr)
                else:
                    print(msg, file=sys.stderr)
            bar.update(counts["failed"])
    except KeyboardInterrupt:
        # Every finished point is committed already. Stop the running simulations and leave
        # at once: closing the cluster would wait for them.
        bar.close()
        for proc in list(_RUNNING):
            proc.kill()
        store.db.close()
        print(f"sweep {name}: interrupted after {counts['ok']} ok, {counts['failed']} failed; "
              f"they are in {db_path}, rerun to continue", file=sys.stderr)
        sys.stderr.flush()
        os._exit(130)
    bar.close()
    client.cancel(futures)
    client.close()
    if cluster is not None:
        cluster.close()
    ok, failed = counts["ok"], counts["failed"]
    print(f"sweep {name}: {ok} ok, {failed} failed, {skipped} skipped; results in {db_path}",
          file=sys.stderr)
    return ok, failed


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv=None):
    ap = argparse.ArgumentParser(
        description="Run rtlm over a sweep of parameters into an SQLite database "
                    "(docs/sweeps.md).")
    ap.add_argument("sweep", nargs="?", help="sweep file (.yaml, .yml or .json)")
    ap.add_argument("--rtlm", default=os.environ.get("RTLM", "build/release/rtlm"),
                    help="the rtlm binary (default $RTLM or build/release/rtlm)")
    ap.add_argument("--out", help="output folder (default out/sweeps/NAME): points/KEY/ per "
                                  "point and results.sqlite")
    ap.add_argument("--db", help="SQLite database (default OUT/results.sqlite)")
    ap.add_argument("--scheduler", metavar="ADDRESS",
                    help="a running Dask scheduler (tcp://host:8786); default: a LocalCluster")
    ap.add_argument("--workers", type=int, help="LocalCluster workers (default: all cores)")
    ap.add_argument("--processes", action="store_true",
                    help="LocalCluster workers as separate processes (default: threads of this "
                         "process, enough since every point is an rtlm subprocess; processes "
                         "take ~4 s more to start and stop)")
    ap.add_argument("--in-process", action="store_true",
                    help="run each point through the rtlm Python package in its worker "
                         "(rtlm.run, the GIL released while it simulates) instead of an rtlm "
                         "subprocess; scenes and parameters are checked with the package too "
                         "(docs/sweeps.md, docs/python.md)")
    ap.add_argument("--timeout", type=float, help="seconds one point may run (default: no limit)")
    ap.add_argument("--force", action="store_true", help="rerun points already in the database")
    ap.add_argument("--retry-failed", action="store_true",
                    help="rerun points stored as failed (finished ok ones are still skipped)")
    ap.add_argument("--stats", action="store_true",
                    help="also store every stats value of report.json as a stats.* column")
    ap.add_argument("--dry-run", action="store_true",
                    help="validate the sweep file and print the points, run nothing")
    ap.add_argument("--no-validate", action="store_true",
                    help="do not check scenes and parameters against `rtlm list`")
    ap.add_argument("--export-csv", metavar="FILE", help="write the database's rows to FILE")
    ap.add_argument("--fail-on-error", action="store_true",
                    help="exit 1 if a point failed")
    args = ap.parse_args(argv)
    try:
        if args.workers is not None and args.workers < 1:
            raise SweepError(f"--workers {args.workers}: must be at least 1")
        if args.timeout is not None and args.timeout <= 0:
            raise SweepError(f"--timeout {args.timeout}: must be > 0")
        if args.sweep is None:
            if not (args.db and args.export_csv):
                raise SweepError("give a sweep file, or --db DB --export-csv FILE to export only")
            if not os.path.exists(args.db):
                raise SweepError(f"--db {args.db}: no such database")
            n = Store(args.db).export_csv(args.export_csv)
            print(f"sweep: {n} rows -> {args.export_csv}", file=sys.stderr)
            return 0
        name, points, extra = build_points(args.sweep, load_file(args.sweep))
        if not args.no_validate:
            validate(points, extra, args.rtlm, args.in_process)
        if args.dry_run:
            for idx, p in enumerate(points):
                inputs = point_inputs(p)
                print(idx, point_key(inputs), json.dumps(inputs, sort_keys=True))
            print(f"sweep {name}: {len(points)} points (dry run)", file=sys.stderr)
            return 0
        if args.in_process:
            import_package()  # a missing package is a usage error before anything runs
        elif not os.access(args.rtlm, os.X_OK):
            raise SweepError(f"--rtlm {args.rtlm}: not an executable (build it: cmake --build "
                             f"build/release --target rtlm)")
        # SIGTERM (a batch system's stop) ends the sweep like Ctrl-C
        signal.signal(signal.SIGTERM, _interrupt)
        try:
            ok, failed = run_sweep(args, name, points)
        except KeyboardInterrupt:  # before the points were submitted
            print("sweep: interrupted; finished points are in the database, rerun to continue",
                  file=sys.stderr)
            return 130
        if args.export_csv:
            db = args.db or os.path.join(args.out or os.path.join("out", "sweeps", name),
                                         "results.sqlite")
            n = Store(db).export_csv(args.export_csv)
            print(f"sweep: {n} rows -> {args.export_csv}", file=sys.stderr)
        return 1 if (failed and args.fail_on_error) else 0
    except SweepError as e:
        print(f"sweep: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
