"""Report: what one run wrote (report.json, stats.json, its PNG frames) as Python objects."""
import math
import os

import numpy as np
import pandas as pd

# Columns of Report.stats, in this order; a statistic fills those its kind has (NaN/None else).
STAT_COLUMNS = ("kind", "value", "unit", "desc", "count", "sum", "mean", "min", "max", "lo", "hi",
                "bucket_width", "underflow", "overflow", "buckets")


def _is_stat(v):
    return isinstance(v, dict) and isinstance(v.get("kind"), str) and "desc" in v


def stats_rows(tree, prefix=""):
    """(dotted name, statistic) for every statistic of a stats.json tree, in its order."""
    for k, v in tree.items():
        if _is_stat(v):
            yield prefix + k, v
        elif isinstance(v, dict):
            yield from stats_rows(v, f"{prefix}{k}.")


def stats_frame(tree):
    """One row per statistic, indexed by its dotted name (`cell.chip0.eib.data.hops`)."""
    names, rows = [], []
    for name, s in stats_rows(tree):
        names.append(name)
        rows.append({c: s.get(c) for c in STAT_COLUMNS})
    df = pd.DataFrame.from_records(rows, columns=list(STAT_COLUMNS),
                                   index=pd.Index(names, name="name"))
    for c in ("value", "count", "sum", "mean", "min", "max", "lo", "hi", "bucket_width",
              "underflow", "overflow"):
        df[c] = pd.to_numeric(df[c], errors="coerce")  # None (no sample yet) -> NaN
    return df


class Report:
    """One run of a scene.

    report      report.json as a dict (every field the CLI writes)
    summary     its "summary": the platform's own figures (checksums, utilisation, ...)
    stats       a pandas DataFrame, one row per statistic (index: dotted name; columns
                kind, value, unit, desc, and count/sum/mean/min/max, lo/hi/bucket_width/
                underflow/overflow/buckets for averages and histograms)
    stats_tree  stats.json as a dict
    params      every parameter's value in the run (report.json "params")
    frames      the frames as a uint8 array (n, height, width, 3): frame_NNNN.png in order,
                or the platform's single image.png; shape (0, 0, 0, 3) when it writes none
    image       the last frame (height, width, 3), or None
    images      every PNG the run wrote, by its name without .png ("frame_0000", "image",
                "background", "ir/albedo")
    log         everything the run printed (warnings, the closing summary line)
    out_dir     where the files are (None when the run used a temporary folder); with out=
                the images are read when first asked for, else before the folder is removed
    """

    def __init__(self, report, images=None, log="", out_dir=None, options=None, verification=None):
        """`images`: {name: array}, or None to read the PNGs from out_dir when first asked for."""
        self.report = report
        self._images = images
        self.log = log
        self.out_dir = out_dir
        self.verification = verification  # verify.json of a run with verify=True
        self._options = dict(options or {})
        self._stats = None
        self._frames = None

    @property
    def images(self):
        if self._images is None:
            self._images = read_images(self.out_dir, self.report) if self.out_dir else {}
        return self._images

    @property
    def frames(self):
        if self._frames is None:
            images = self.images
            names = sorted(n for n in images if n.startswith("frame_"))
            if not names and "image" in images:
                names = ["image"]
            if names:
                self._frames = np.stack([images[n] for n in names])
            else:
                self._frames = np.zeros((0, 0, 0, 3), dtype=np.uint8)
        return self._frames

    @property
    def image(self):
        f = self.frames
        return f[-1] if len(f) else None

    # Plain fields of report.json.
    @property
    def summary(self):
        return self.report.get("summary", {})

    @property
    def stats_tree(self):
        return self.report.get("stats", {})

    @property
    def stats(self):
        if self._stats is None:
            self._stats = stats_frame(self.stats_tree)
        return self._stats

    @property
    def params(self):
        return self.report.get("params", {})

    scene = property(lambda self: self.report.get("scene"))
    platform = property(lambda self: self.report.get("platform"))
    fidelity = property(lambda self: self.report.get("fidelity"), doc="the level used")
    frames_done = property(lambda self: self.report.get("frames"), doc="frames simulated")
    sim_time_s = property(lambda self: self.report.get("sim_time_s"))
    frame_times_s = property(lambda self: self.report.get("frame_times_s", []))
    host_time_s = property(lambda self: self.report.get("host_time_s"))
    interrupted = property(lambda self: bool(self.report.get("interrupted")))
    warnings = property(lambda self: [m for m in _messages(self.log) if m.startswith("rtlm: warning:")])

    @property
    def fps(self):
        """Simulated frames per second (None at functional fidelity: no time)."""
        v = self.report.get("fps")
        return None if v is None or (isinstance(v, float) and math.isnan(v)) else v

    def verify(self, out=None):
        """The golden check of this run's scene and settings, as `rtlm verify` makes it: every
        sample against Embree (TRE, Mobile-PBR ray tracing). Returns verify.json as a dict
        (its "pass" says whether the agreement meets the goal). A run made with verify=True
        has it already; otherwise the same scene, parameters and frames run again, recording
        what the check needs (at the run's fidelity, functional for auto; results do not
        depend on it). Raises ConfigError for platforms without a golden check."""
        if self.verification is not None:
            return self.verification
        from . import RunError, run  # the package's run(): the same option handling
        o = dict(self._options)
        o["verify"] = True
        o["out"] = out
        if o.get("fidelity", "auto") == "auto":
            o["fidelity"] = "functional"
            o.pop("tolerance", None)
        for k in ("trace", "trace_window", "trace_filter", "stats_text", "stop"):
            o.pop(k, None)
        scene = o.pop("scene")
        try:
            self.verification = run(scene, **o).verification
        except RunError as e:  # below the goal: the CLI's exit 1, the result is still the answer
            if e.report is None or e.report.verification is None:
                raise
            self.verification = e.report.verification
        return self.verification

    def __repr__(self):
        fps = self.fps
        return (f"<rtlm.Report {self.scene} ({self.platform}) at {self.fidelity}: "
                f"{self.frames_done} frame(s), " +
                (f"{fps:.4g} fps" if fps is not None else "no time") +
                f", {len(self.frames)} image(s)>")


def read_images(out_dir, report):
    """Every PNG among a report's outputs, by name without .png, read by the project's reader."""
    from . import read_png
    images = {}
    for name in report.get("outputs", []):
        if name.endswith(".png"):
            p = os.path.join(out_dir, name)
            if os.path.isfile(p):
                images[name[:-4]] = read_png(p)
    return images


def _messages(log):
    """The messages of a run's log: each starts with "rtlm: ", continuation lines joined."""
    out = []
    for line in log.splitlines():
        if line.startswith("rtlm: ") or not out:
            out.append(line)
        else:
            out[-1] += "\n" + line
    return [m for m in out if m.strip()]


def last_message(log):
    m = _messages(log)
    return m[-1] if m else ""
