#!/usr/bin/env python3
"""CTest: scripts/speed_accuracy.py on a tiny case (the two small example scenes).

Usage: test_speed_accuracy.py RTLM OUT_DIR. Checks the table, the bounds file it writes for
auto, the auto runs against their tolerances, the markdown table and the chart.
"""
import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def main() -> int:
    rtlm, out = Path(sys.argv[1]), Path(sys.argv[2])
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    bounds = out / "bounds.json"
    cmd = [sys.executable, str(ROOT / "scripts/speed_accuracy.py"), "--rtlm", str(rtlm), "--assets", str(out),
           "--scenes", "example-single,example", "--repeat", "1", "--quanta", "1 us,100 us",
           "--tolerances", "0,0.01,1", "--out-dir", str(out), "--bounds-out", str(bounds)]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, f"speed_accuracy.py failed ({r.returncode}):\n{r.stderr}"
    data = json.loads((out / "data/speed-accuracy.json").read_text())
    runs = {(x["scene"], x["config"]): x for x in data["runs"]}
    for scene in ("example-single", "example"):
        for cfg in ("at", "lt", "lt q=100 us", "functional"):
            assert (scene, cfg) in runs, f"no run {scene} {cfg}"
        assert runs[(scene, "at")]["error"] == 0.0 and runs[(scene, "at")]["reference"] == "at"
        assert runs[(scene, "functional")]["error"] == 1.0, "functional has no time: error 1"
        assert runs[(scene, "at")]["frame_time_s"] > 0
    # One generator: nothing contends, lt is exact (the scene's own claim).
    assert runs[("example-single", "lt")]["error"] == 0.0
    b = json.loads(bounds.read_text())
    assert set(b["classes"]) == {"example/single", "example/shared"}, b["classes"].keys()
    for name, c in b["classes"].items():
        assert c["reference"] == {"traffic": "at"}
        levels = [e["levels"]["traffic"] for e in c["configs"]]
        assert sorted(levels) == ["at", "functional", "lt"], (name, levels)  # other quanta are not bounds
        for e in c["configs"]:
            assert e["command"].startswith("rtlm run ") and e["scenes"]
    assert b["generated"]["command"].startswith("scripts/speed_accuracy.py")
    autos = data["auto"]
    assert len(autos) == 6
    for a in autos:
        assert a["meets"] and a["error"] <= a["tolerance"], a
        assert a["bound"] <= a["tolerance"]
    by = {(a["scene"], a["tolerance"]): a for a in autos}
    cls_of = {"example-single": "example/single", "example": "example/shared"}
    for (scene, tol), a in by.items():
        # auto's choice is the least measured host cost among the entries within the tolerance.
        ok = [e for e in b["classes"][cls_of[scene]]["configs"] if e["error"] <= tol]
        cheapest = min(e["host_ratio"] for e in ok)
        chosen = [e for e in ok if e["levels"] == a["levels"]]
        assert chosen and chosen[0]["host_ratio"] == cheapest, (scene, tol, a["levels"], ok)
    with open(out / "data/speed-accuracy.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(data["runs"]) and "host_s_per_frame" in rows[0]
    md = (out / "speed-accuracy.md").read_text()
    assert "BEGIN speed_accuracy.py TABLE" in md and "| example-single | example/single | lt |" in md
    assert (out / "img/speed-accuracy.png").stat().st_size > 10000
    # Bad input: a tolerance out of range is a usage error.
    r = subprocess.run(cmd[:2] + ["--rtlm", str(rtlm), "--tolerances", "2", "--scenes", "example"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "outside [0, 1]" in r.stderr, r.stderr
    print("test_speed_accuracy: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
