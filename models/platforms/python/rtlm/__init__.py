"""RenderTLM from Python (docs/python.md).

    import rtlm
    rtlm.scenes()                                   # built-in scene names
    rtlm.params("tre-default")                      # its parameters (a DataFrame)
    r = rtlm.run("tre-default", fidelity="lt", set={"cell.spes": 4}, frames=2)
    r.fps, r.summary, r.stats, r.frames.shape, r.image
    r.verify()["pass"]

A run is rtlm::run_scene, the code behind `rtlm run`, in this process with the GIL released;
its errors are exceptions with the CLI's messages and exit codes (ConfigError: 2, RunError: 1).
"""
import importlib.machinery
import importlib.util
import json
import os
import shutil
import sys
import tempfile

from ._errors import ConfigError, Error, Interrupted, RunError, error_for
from ._report import Report, last_message, read_images, stats_frame


def _load_module():
    # RTLM_MODULE names an _rtlm build to use instead of the installed one (the CTest tests
    # load the module of the build they test: build/release/python/rtlm/_rtlm*.so).
    path = os.environ.get("RTLM_MODULE")
    if not path:
        from . import _rtlm
        return _rtlm
    loader = importlib.machinery.ExtensionFileLoader(__name__ + "._rtlm", path)
    spec = importlib.util.spec_from_file_location(__name__ + "._rtlm", path, loader=loader)
    if spec is None or not os.path.isfile(path):
        raise ImportError(f"RTLM_MODULE={path}: no such module file")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


_rtlm = _load_module()

__all__ = ["scenes", "scene_info", "platforms", "params", "run", "read_png", "Report", "Error",
           "ConfigError", "RunError", "Interrupted", "stats_frame"]
__version__ = "0.1.0"
FIDELITIES = ("functional", "lt", "at", "cycle", "auto")


def scenes():
    """The built-in scenes' names, as `rtlm list` lists them."""
    return [s["name"] for s in _rtlm.scenes()]


def scene_info():
    """The built-in scenes as a DataFrame: name (index), platform, description, default_frames,
    settings (the parameters the scene sets, a dict)."""
    import pandas as pd
    rows = []
    for s in _rtlm.scenes():
        s = dict(s)
        s["settings"] = json.loads(s["settings"])
        rows.append(s)
    return pd.DataFrame(rows).set_index("name")


def platforms():
    """The platforms as a DataFrame: name (index), description, levels (fidelities offered)."""
    import pandas as pd
    return pd.DataFrame([dict(p) for p in _rtlm.platforms()]).set_index("name")


def params(scene):
    """The parameters of a scene's platform with the values the scene sets (`rtlm list
    --params --scene SCENE` as data): a DataFrame indexed by name with columns value, default,
    unit, range (the CLI's text), description, type, min, max, choices, set_by_scene, source.
    Time values are text ("10 ns"), as --set takes them. ConfigError for an unknown scene."""
    import pandas as pd
    rc, message, rows = _rtlm.params(str(scene))
    if rc != 0:
        raise error_for(rc, message, message)
    cols = ["name", "value", "default", "unit", "range", "description", "type", "min", "max",
            "choices", "set_by_scene", "source"]
    return pd.DataFrame(json.loads(rows), columns=cols).set_index("name")


def read_png(path):
    """An image file (PNG, or anything OpenImageIO reads) as a (height, width, 3) uint8 array,
    read by the project's own reader (scenes/image_io)."""
    return _rtlm.read_png(os.fspath(path))


def _set_text(v):
    """A --set value's text: booleans true/false, floats exactly, the rest as str()."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(int(v)) if v.is_integer() and abs(v) < 2**53 else repr(v)
    return str(v)


def _set_list(set):
    if set is None:
        return []
    if isinstance(set, dict):
        return [f"{k}={_set_text(v)}" for k, v in set.items()]
    if isinstance(set, str):
        return [set]
    return [str(s) for s in set]


def _strs(v):
    if v is None:
        return []
    if isinstance(v, (str, os.PathLike)):
        return [os.fspath(v)]
    return [os.fspath(x) for x in v]


def _stat_key(path):
    try:
        st = os.stat(path)
        return (st.st_ino, st.st_mtime_ns, st.st_size)
    except OSError:
        return None


def _read_json(path):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def run(scene, fidelity="auto", set=None, frames=None, *, out=None, config=None, assets=None,
        tolerance=None, calibration=None, trace=None, trace_window=None, trace_filter=None,
        stats_text=False, verify=False, stop=None):
    """Runs a built-in scene, as `rtlm run SCENE` (or `rtlm verify SCENE` with verify=True)
    does, and returns its Report.

    fidelity    functional, lt, at, cycle or auto (--fidelity); tolerance: with auto only
    set         parameters: {"cell.spes": 4, "tre.render.width": 160} or ["cell.spes=4"]
    frames      frames to simulate (default: the scene's)
    out         output folder kept after the run (default: a temporary folder, removed once
                the report and images are read)
    config      a JSON parameter file (--config); assets: folder(s) for meshes and maps
    calibration a fitted parameter file or "none" (--calibration; default: built-in fitted)
    trace       "vcd", "perfetto" or a list (needs out=); trace_window, trace_filter as the CLI
    stats_text  also write stats.txt (needs out= to be useful)
    verify      the golden check (`rtlm verify`): report.verification holds verify.json; a
                check below its goal raises RunError (the CLI's exit 1) with e.report
    stop        a threading.Event or a callable, checked every ~20 ms: when set/true the run
                stops at its next time step and Interrupted (a RunError) is raised with the
                partial report. Ctrl-C stops the run the same way and raises KeyboardInterrupt.

    Raises ConfigError (exit code 2) or RunError (exit code 1) with the CLI's message.
    The GIL is released while the scene simulates, so runs in several threads overlap.
    """
    if fidelity not in FIDELITIES:  # the CLI's option check (CLI11's message differs)
        raise ConfigError(f"rtlm: --fidelity: {fidelity!r} is not one of {', '.join(FIDELITIES)}")
    if frames is not None and (isinstance(frames, bool) or not isinstance(frames, int) or frames < 1):
        raise ConfigError(f"rtlm: --frames: {frames!r} must be an integer >= 1")
    if out is not None and os.fspath(out) == "":
        raise ConfigError("rtlm: --out: the output directory name is empty (omit --out for out/SCENE)")
    for d in _strs(assets):
        if not os.path.isdir(d):
            raise ConfigError(f"rtlm: --assets: Directory does not exist: {d}")
    if config is not None and not os.path.isfile(os.fspath(config)):
        raise ConfigError(f"rtlm: --config: File does not exist: {os.fspath(config)}")
    if stop is not None and hasattr(stop, "is_set"):
        stop = stop.is_set
    options = {"scene": scene, "fidelity": fidelity, "set": set, "frames": frames, "config": config,
               "assets": assets, "tolerance": tolerance, "calibration": calibration,
               "trace": trace, "trace_window": trace_window, "trace_filter": trace_filter,
               "stats_text": stats_text}
    temp = out is None
    out_dir = tempfile.mkdtemp(prefix="rtlm-run-") if temp else os.path.abspath(os.fspath(out))
    report_path = os.path.join(out_dir, "report.json")
    verify_path = os.path.join(out_dir, "verify.json")
    before = (_stat_key(report_path), _stat_key(verify_path))
    try:
        rc, log, stopped = _rtlm.run(
            str(scene), out_dir, fidelity=fidelity,
            tolerance=None if tolerance is None else float(tolerance),
            frames=0 if frames is None else frames,
            config_file="" if config is None else os.fspath(config), sets=_set_list(set),
            traces=_strs(trace), trace_window=trace_window or "", trace_filter=trace_filter or "",
            stats_text=bool(stats_text), assets=_strs(assets), calibration=calibration or "",
            verify=bool(verify), stop=stop)
        # A report.json this run did not write (an earlier run's, when it stopped before
        # writing) is not read as its own.
        report = _read_json(report_path) if _stat_key(report_path) != before[0] else None
        verification = None
        if verify and _stat_key(verify_path) != before[1]:
            verification = _read_json(verify_path)
        rep = None
        if report is not None:
            rep = Report(report, read_images(out_dir, report) if temp else None, log,
                         None if temp else out_dir, options, verification)
    finally:
        if temp:
            shutil.rmtree(out_dir, ignore_errors=True)
    if rc == 0:
        return rep
    message = last_message(log) or f"rtlm: exit code {rc}"
    if stopped and rc == RunError.exit_code and rep is not None and rep.interrupted:
        raise Interrupted(message, log, rep)
    raise error_for(rc, message, log, rep)
