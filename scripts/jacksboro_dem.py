#!/usr/bin/env python3
"""Writes a real DEM as a TRE heightmap: matplotlib's sample data `jacksboro_fault_dem.npz`
(a USGS 3 arc-second DEM around the Jacksboro fault, Tennessee; it ships with matplotlib) as a
16-bit greyscale PNG plus a JSON sidecar with the texel spacing, the height scale and
checksums that the unit tests compare against.

    .venv/bin/python scripts/jacksboro_dem.py OUTDIR

Writes OUTDIR/jacksboro_fault_dem.png and OUTDIR/jacksboro_fault_dem.json.

Map frame: PNG row 0 is the DEM's first row, the northern edge (the npz's `ymin` holds the
larger latitude, 36.73 N, i.e. the top of the image as matplotlib's examples draw it); x runs
east. Heights are the npz's integer metres divided by the height scale (0.1 m per unit keeps
every metre exact). The DEM's texels are not square: 3 arc-seconds are ~92.7 m north-south
but only ~74.4 m east-west at 36.6 N; the TRE map has one spacing, so the sidecar's spacing_m
is their geometric mean (83 m) and both are recorded (spacing_x_m, spacing_y_m).
"""
import json
import struct
import sys
import zlib
from pathlib import Path

import numpy as np
import matplotlib
from matplotlib import cbook

# Metres per degree of latitude used by matplotlib's own "Topographic hillshading" example for
# this file (dy = 111200 * dy; dx = 111200 * dx * cos(latitude)).
METRES_PER_DEGREE = 111200.0
HEIGHT_SCALE_M = 0.1  # metres per 16-bit unit: integer metres stay exact, 6553.5 m of range
NAME = "jacksboro_fault_dem"


def png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def write_png16(path: Path, units: np.ndarray) -> None:
    """16-bit greyscale PNG (colour type 0, bit depth 16, big-endian samples, filter 0)."""
    h, w = units.shape
    rows = units.astype(">u2").tobytes()
    stride = 2 * w
    raw = b"".join(b"\x00" + rows[r * stride:(r + 1) * stride] for r in range(h))
    ihdr = struct.pack(">IIBBBBB", w, h, 16, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", ihdr) +
                     png_chunk(b"IDAT", zlib.compress(raw, 9)) + png_chunk(b"IEND", b""))


def main() -> int:
    if len(sys.argv) != 2:
        print(__doc__.strip().splitlines()[0], file=sys.stderr)
        print("usage: jacksboro_dem.py OUTDIR", file=sys.stderr)
        return 2
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)

    dem = cbook.get_sample_data(f"{NAME}.npz")
    for key in ("elevation", "dx", "dy", "xmin", "xmax", "ymin", "ymax"):
        if key not in dem.files:
            print(f"{NAME}.npz: no array '{key}' (has {dem.files})", file=sys.stderr)
            return 1
    elev = np.asarray(dem["elevation"], dtype=np.float64)
    if elev.ndim != 2 or not np.all(np.isfinite(elev)):
        print(f"{NAME}.npz: elevation is not a finite 2-D array", file=sys.stderr)
        return 1
    if elev.min() < 0 or elev.max() / HEIGHT_SCALE_M > 65535:
        print(f"{NAME}.npz: elevation range [{elev.min()}, {elev.max()}] m does not fit 16 bits "
              f"at {HEIGHT_SCALE_M} m per unit", file=sys.stderr)
        return 1

    units = np.rint(elev / HEIGHT_SCALE_M).astype(np.uint16)
    height, width = units.shape
    lat = 0.5 * (float(dem["ymin"]) + float(dem["ymax"]))
    dy_m = METRES_PER_DEGREE * float(dem["dy"])
    dx_m = METRES_PER_DEGREE * float(dem["dx"]) * float(np.cos(np.radians(lat)))
    spacing = float(np.sqrt(dx_m * dy_m))

    png = out / f"{NAME}.png"
    write_png16(png, units)
    # A few texels (corners, centre, extremes) for the loader's test to check by position.
    picks = [(0, 0), (width - 1, 0), (0, height - 1), (width - 1, height - 1),
             (width // 2, height // 2)]
    iy, ix = np.unravel_index(int(np.argmax(units)), units.shape)
    picks.append((int(ix), int(iy)))
    iy, ix = np.unravel_index(int(np.argmin(units)), units.shape)
    picks.append((int(ix), int(iy)))
    sidecar = {
        "height_file": png.name,
        "width": width,
        "height": height,
        "spacing_m": spacing,
        "spacing_x_m": dx_m,
        "spacing_y_m": dy_m,
        "height_scale_m": HEIGHT_SCALE_M,
        "min_m": float(elev.min()),
        "max_m": float(elev.max()),
        "mean_m": float(elev.mean()),
        "units_sum": int(units.astype(np.int64).sum()),
        "samples": [{"x": x, "y": y, "units": int(units[y, x])} for x, y in picks],
        "bounds_deg": {"west": float(dem["xmin"]), "east": float(dem["xmax"]),
                       "north": float(dem["ymin"]), "south": float(dem["ymax"])},
        "source": f"matplotlib {matplotlib.__version__} sample data {NAME}.npz "
                  "(USGS DEM, Jacksboro fault, Tennessee)",
    }
    (out / f"{NAME}.json").write_text(json.dumps(sidecar, indent=2) + "\n")
    print(f"wrote {png} ({width}x{height}, {dx_m:.1f} x {dy_m:.1f} m texels, "
          f"{elev.min():.0f}..{elev.max():.0f} m)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
