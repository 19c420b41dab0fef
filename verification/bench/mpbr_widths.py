#!/usr/bin/env python3
"""Where the fixed-point method fails: Mobile-PBR's PE datapath width against error (issue 6).

For each width, runs `rtlm verify SCENE --set mpbr.pe.width=W` and records the ray agreement
with Embree (every ray the kernel traced, by kind), the disagreement classes, and the image
against the 64-bit image: PSNR and SSIM (8-bit luminance, 7x7 Gaussian window sigma 1.5,
K1 = 0.01, K2 = 0.03 - the usual constants; written here with numpy). Charts width against
(1 - agreement) and against PSNR / SSIM into --chart.

usage: verification/bench/mpbr_widths.py [--build DIR] [--rtlm PATH] [--scene S] [--widths 24,32,...]
         [--assets DIR] [--set k=v]... [--json FILE] [--chart PNG]
  --json  the bench schema (docs/performance.md): a row per width (`width`) and metric: agreement,
          rays, agreement.KIND per ray kind, disagreements.CLASS per class, psnr_db, ssim
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

import benchlib


def luminance(path):
    import matplotlib.image as mpimg
    img = mpimg.imread(path)[..., :3].astype(np.float64)
    return 255.0 * (0.299 * img[..., 0] + 0.587 * img[..., 1] + 0.114 * img[..., 2])


def gaussian_filter(x, sigma=1.5, radius=3):
    k = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma) ** 2)
    k /= k.sum()
    pad = np.pad(x, radius, mode="reflect")
    rows = sum(k[i] * pad[:, i:i + x.shape[1]] for i in range(2 * radius + 1))
    return sum(k[i] * rows[i:i + x.shape[0], :] for i in range(2 * radius + 1))


def ssim(a, b):
    c1, c2 = (0.01 * 255) ** 2, (0.03 * 255) ** 2
    mu_a, mu_b = gaussian_filter(a), gaussian_filter(b)
    va = gaussian_filter(a * a) - mu_a ** 2
    vb = gaussian_filter(b * b) - mu_b ** 2
    cov = gaussian_filter(a * b) - mu_a * mu_b
    m = ((2 * mu_a * mu_b + c1) * (2 * cov + c2)) / ((mu_a ** 2 + mu_b ** 2 + c1) * (va + vb + c2))
    return float(m.mean())


def psnr(a, b):
    mse = float(np.mean((a - b) ** 2))
    return float("inf") if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    here = os.path.dirname(os.path.abspath(__file__))
    benchlib.add_build_args(ap)
    ap.add_argument("--scene", default="mpbr-default")
    ap.add_argument("--widths", default="24,28,32,40,48,56,64")
    ap.add_argument("--assets", default=os.path.normpath(os.path.join(here, "..", "..", "scenes", "data", "models")))
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--json")
    ap.add_argument("--chart")
    a = ap.parse_args()
    a.rtlm = benchlib.rtlm_of(a)
    doc = benchlib.start("mpbr-widths", {"scene": a.scene, "sets": a.set})
    widths = sorted({int(w) for w in a.widths.split(",")} | {64})
    tmp = tempfile.mkdtemp(prefix="mpbr-widths-")
    rows = {}
    for w in widths:
        out = os.path.join(tmp, f"w{w}")
        cmd = [a.rtlm, "verify", a.scene, "--out", out, "--assets", a.assets, "--set", f"mpbr.pe.width={w}"]
        for s in a.set:
            cmd += ["--set", s]
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode not in (0, 1) or not os.path.exists(os.path.join(out, "verify.json")):
            sys.exit(f"mpbr_widths: {' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}")
        with open(os.path.join(out, "verify.json")) as f:
            v = json.load(f)
        rows[w] = {"agreement": v["agreement"], "rays": v["rays"], "disagreements": v["disagreements"],
                   "by_kind": {k: x["agreement"] for k, x in v.get("by_kind", {}).items()},
                   "image": os.path.join(out, "image.png")}
        print(f"width {w}: agreement {100 * v['agreement']:.4f} % of {v['rays']} rays", file=sys.stderr)
    ref = luminance(rows[64]["image"])
    for w in widths:
        img = luminance(rows[w]["image"])
        rows[w]["psnr_db"] = psnr(img, ref)
        rows[w]["ssim"] = ssim(img, ref)
    print(f"{'width':>5} {'agreement %':>12} {'1-agreement':>12} {'PSNR dB':>8} {'SSIM':>7}  disagreements")
    for w in widths:
        r = rows[w]
        d = ", ".join(f"{k} {n}" for k, n in r["disagreements"].items() if n)
        ps = "inf" if r["psnr_db"] == float("inf") else f"{r['psnr_db']:.1f}"
        print(f"{w:5d} {100 * r['agreement']:12.4f} {1 - r['agreement']:12.2e} {ps:>8} {r['ssim']:7.4f}  {d}")
    if a.json:
        for w in widths:
            r = rows[w]
            benchlib.row(doc, a.scene, "agreement", r["agreement"], "share", width=w)
            benchlib.row(doc, a.scene, "rays", r["rays"], "rays", width=w)
            for k, n in r["disagreements"].items():
                benchlib.row(doc, a.scene, f"disagreements.{k}", n, "rays", width=w)
            for k, x in r["by_kind"].items():
                benchlib.row(doc, a.scene, f"agreement.{k}", x, "share", width=w)
            benchlib.row(doc, a.scene, "psnr_db", r["psnr_db"], "dB", width=w)
            benchlib.row(doc, a.scene, "ssim", r["ssim"], "", width=w)
        benchlib.write(doc, a.json)
    if a.chart:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
        dis = [max(1 - rows[w]["agreement"], 1e-7) for w in widths]
        ax1.semilogy(widths, dis, "o-")
        ax1.axhline(1e-4, color="grey", ls="--", lw=1)
        ax1.text(widths[0], 1.3e-4, "goal at 64 bits: 99.99 %", fontsize=8, color="grey")
        ax1.set_xlabel("PE datapath width (bits)")
        ax1.set_ylabel("rays disagreeing with Embree (share)")
        ax1.set_title(f"{a.scene}: intersections")
        finite = [w for w in widths if rows[w]["psnr_db"] != float("inf")]
        ax2.plot(finite, [rows[w]["psnr_db"] for w in finite], "o-", color="C1")
        ax2.set_xlabel("PE datapath width (bits)")
        ax2.set_ylabel("PSNR vs 64-bit image (dB)", color="C1")
        ax3 = ax2.twinx()
        ax3.plot(widths, [rows[w]["ssim"] for w in widths], "s--", color="C2")
        ax3.set_ylabel("SSIM vs 64-bit image", color="C2")
        ax2.set_title("image")
        fig.tight_layout()
        fig.savefig(a.chart, dpi=110)


if __name__ == "__main__":
    main()
