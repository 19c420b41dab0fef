#!/usr/bin/env python3
"""Trains, evaluates and INT8-quantises the Mobile-PBR inverse-rendering network.

The network maps the 480x640 camera image (sRGB display values in [0, 1]) to the four PA maps
(albedo 3, normal 3, depth 1, lighting 3; docs/mpbr-ir-net.md). Its graph uses only the node
kinds of firmware/mpbr/ir_layer.hpp (Conv with optional ReLU, Upsample2x nearest, Concat) and
the quantisation follows that header exactly, so the C++ side (firmware/mpbr/ir_net.*) runs the
written weights bit for bit through ir::run_int8.

Data: .npy files written by the C++ tool mpbr_ir_dataset (the project's synthetic indoor
scenes; channels rgb 0-2, albedo 3-5, normal 6-8, depth 9, lighting 10-12).

  build/release/mpbr_ir_dataset --first-seed 1000 --count 160 --width 640 --height 480 -o train.npy
  build/release/mpbr_ir_dataset --first-seed 9001 --count 16 --width 640 --height 480 -o test.npy
  .venv-train/bin/python scripts/train_ir_net.py --train train.npy --test test.npy \
      --out firmware/mpbr/ir_weights/ir_net.json

Reproducible from --seed: fixed crops and flips (numpy Generator), torch.manual_seed,
deterministic algorithms, a fixed thread count (--threads); the same torch version and thread
count give the same weights.
"""
import argparse
import base64
import json
import math
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F

MAPS = ["albedo_r", "albedo_g", "albedo_b", "normal_x", "normal_y", "normal_z", "log_depth",
        "log_lighting_r", "log_lighting_g", "log_lighting_b"]
LIGHT_FLOOR = 1e-3  # log lighting of max(S, 1e-3): the scenes' ambient term keeps S >= 0.03

# The graph: (name, kind, inputs, conv parameters). Kinds and semantics of ir_layer.hpp.
# Encoder: five stride-2 3x3 convolutions (1/2 .. 1/32); decoder: Upsample2x + Concat skip +
# conv up to 1/2; the output conv at 1/2 is upsampled to full resolution.
GRAPH = [
    ("input", "input", [], None),
    ("e1", "conv", ["input"], dict(cout=12, k=3, stride=2, relu=True)),
    ("e2", "conv", ["e1"], dict(cout=24, k=3, stride=2, relu=True)),
    ("e3", "conv", ["e2"], dict(cout=48, k=3, stride=2, relu=True)),
    ("e4", "conv", ["e3"], dict(cout=64, k=3, stride=2, relu=True)),
    ("e5", "conv", ["e4"], dict(cout=64, k=3, stride=2, relu=True)),
    ("u5", "upsample2x", ["e5"], None),
    ("c4", "concat", ["u5", "e4"], None),
    ("d4", "conv", ["c4"], dict(cout=32, k=3, stride=1, relu=True)),
    ("u4", "upsample2x", ["d4"], None),
    ("c3", "concat", ["u4", "e3"], None),
    ("d3", "conv", ["c3"], dict(cout=32, k=1, stride=1, relu=True)),
    ("u3", "upsample2x", ["d3"], None),
    ("c2", "concat", ["u3", "e2"], None),
    ("d2", "conv", ["c2"], dict(cout=24, k=1, stride=1, relu=True)),
    ("u2", "upsample2x", ["d2"], None),
    ("c1", "concat", ["u2", "e1"], None),
    ("d1", "conv", ["c1"], dict(cout=12, k=1, stride=1, relu=True)),
    ("head", "conv", ["d1"], dict(cout=10, k=1, stride=1, relu=False)),
    ("out", "upsample2x", ["head"], None),
]


class Net(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.convs = torch.nn.ModuleDict()
        ch = {"input": 3}
        for name, kind, ins, p in GRAPH:
            if kind == "conv":
                cin = ch[ins[0]]
                self.convs[name] = torch.nn.Conv2d(cin, p["cout"], p["k"], p["stride"], p["k"] // 2)
                ch[name] = p["cout"]
            elif kind == "upsample2x":
                ch[name] = ch[ins[0]]
            elif kind == "concat":
                ch[name] = ch[ins[0]] + ch[ins[1]]
        self.channels = ch

    def forward(self, x, keep=False):
        t = {"input": x}
        for name, kind, ins, p in GRAPH[1:]:
            if kind == "conv":
                y = self.convs[name](t[ins[0]])
                t[name] = F.relu(y) if p["relu"] else y
            elif kind == "upsample2x":
                t[name] = F.interpolate(t[ins[0]], scale_factor=2, mode="nearest")
            else:
                t[name] = torch.cat([t[ins[0]], t[ins[1]]], 1)
        return t if keep else t["out"]


def macs(h, w):
    """Multiply-accumulates of one h x w frame, per conv layer."""
    size = {"input": (3, h, w)}
    out = []
    for name, kind, ins, p in GRAPH[1:]:
        c, hh, ww = size[ins[0]]
        if kind == "conv":
            pad = p["k"] // 2
            oh = (hh + 2 * pad - p["k"]) // p["stride"] + 1
            ow = (ww + 2 * pad - p["k"]) // p["stride"] + 1
            out.append((name, c, p["cout"], p["k"], p["stride"], oh, ow, oh * ow * p["cout"] * c * p["k"] ** 2))
            size[name] = (p["cout"], oh, ow)
        elif kind == "upsample2x":
            size[name] = (c, 2 * hh, 2 * ww)
        else:
            c2 = size[ins[1]][0]
            size[name] = (c + c2, hh, ww)
    return out


# ------------------------------------------------------------------------------ data
def targets(a):
    """(N, 13, H, W) dataset rows -> (N, 10, H, W) raw targets in the network's encoding."""
    t = np.empty((a.shape[0], 10) + a.shape[2:], np.float32)
    t[:, 0:3] = a[:, 3:6]
    t[:, 3:6] = a[:, 6:9]
    t[:, 6] = np.log(a[:, 9])
    t[:, 7:10] = np.log(np.maximum(a[:, 10:13], LIGHT_FLOOR))
    return t


def load(path, chunk=8):
    a = np.load(path, mmap_mode="r")
    if a.ndim != 4 or a.shape[1] != 13:
        sys.exit(f"train_ir_net: {path}: shape {a.shape}, expected (N, 13, H, W) from mpbr_ir_dataset")
    x = np.empty((a.shape[0], 3) + a.shape[2:], np.float16)
    t = np.empty((a.shape[0], 10) + a.shape[2:], np.float16)
    for i in range(0, a.shape[0], chunk):
        b = np.asarray(a[i:i + chunk], np.float32)
        x[i:i + chunk] = b[:, 0:3]
        t[i:i + chunk] = targets(b)
    return x, t


# ------------------------------------------------------------------------------ metrics
def decode(y, offset, gain):
    """Network output (N, 10, H, W) -> dict of maps (albedo, normal, depth, lighting)."""
    v = y * gain[None, :, None, None] + offset[None, :, None, None]
    n = v[:, 3:6]
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(norm > 1e-6, n / np.maximum(norm, 1e-6), np.array([0, 0, 1], np.float32)[None, :, None, None])
    return {"albedo": np.clip(v[:, 0:3], 0, 1), "normal": n, "depth": np.exp(v[:, 6:7]),
            "lighting": np.exp(v[:, 7:10])}


def truth(a):
    return {"albedo": a[:, 3:6], "normal": a[:, 6:9], "depth": a[:, 9:10], "lighting": a[:, 10:13]}


def log_err(p, r, key):
    """Relative log-encoded L2 error in percent: ||log(1+P) - log(1+R)|| / ||log(1+R)||,
    normals encoded 0.5 n + 0.5 first (docs/mpbr-ir-net.md)."""
    if key == "normal":
        p, r = 0.5 * p + 0.5, 0.5 * r + 0.5
    lp, lr = np.log1p(np.maximum(p, 0)), np.log1p(np.maximum(r, 0))
    return 100.0 * float(np.sqrt(np.sum((lp - lr) ** 2)) / np.sqrt(np.sum(lr ** 2)))


def report(pred, ref):
    """Per-map errors, each the mean over the images (as mpbr_ir_accuracy reports them)."""
    n = ref["depth"].shape[0]
    out = {k: round(float(np.mean([log_err(pred[k][i], ref[k][i], k) for i in range(n)])), 3)
           for k in ("albedo", "normal", "depth", "lighting")}
    cosang = np.clip(np.sum(pred["normal"] * ref["normal"], axis=1), -1, 1)
    out["normal_mean_angle_deg"] = round(float(np.degrees(np.arccos(cosang)).mean()), 3)
    out["depth_abs_rel"] = round(float(np.mean(np.abs(pred["depth"] - ref["depth"]) / ref["depth"])), 4)
    out["albedo_rmse"] = round(float(np.sqrt(np.mean((pred["albedo"] - ref["albedo"]) ** 2))), 4)
    return out


# ------------------------------------------------------------------------------ quantisation
def requant(m):
    """Real multiplier m > 0 -> (mult, shift) with mult in [2^15, 2^16) and m ~= mult / 2^shift."""
    e = math.floor(math.log2(m))
    shift = 15 - e
    mult = int(round(m * 2.0 ** shift))
    if mult >= 1 << 16:
        mult //= 2  # only when rounding carried: mult == 2^16 exactly
        shift -= 1
    if not 1 <= shift <= 62:
        raise ValueError(f"requantisation multiplier {m} needs shift {shift} outside 1..62")
    return mult, shift


def f32(v):
    return float(np.float32(v))


def quantise(net, calib_x, percentile):
    """Per-output-channel symmetric weights, activation scales from calibration (percentile of
    |x| per node), nodes joined by Concat/Upsample2x forced to share one scale."""
    with torch.no_grad():
        ranges = {}
        for i in range(calib_x.shape[0]):
            t = net(torch.from_numpy(calib_x[i:i + 1].astype(np.float32)), keep=True)
            for name, kind, _, _ in GRAPH:
                if kind == "conv":
                    r = float(np.percentile(np.abs(t[name].numpy()), percentile))
                    ranges[name] = max(ranges.get(name, 0.0), r)
    parent = {name: name for name, _, _, _ in GRAPH}

    def find(n):
        while parent[n] != n:
            n = parent[n]
        return n

    for name, kind, ins, _ in GRAPH:
        if kind == "upsample2x":
            parent[find(name)] = find(ins[0])
        elif kind == "concat":
            parent[find(ins[1])] = find(ins[0])
            parent[find(name)] = find(ins[0])
    if find("input") != "input" or any(find(n) == "input" for n, _, _, _ in GRAPH[1:]):
        raise ValueError("the input's scale is fixed: no Concat/Upsample2x may join it")
    group_range = {}
    for n, r in ranges.items():
        group_range[find(n)] = max(group_range.get(find(n), 0.0), r)
    scale = {"input": f32(1.0 / 127.0)}
    for name, kind, ins, _ in GRAPH[1:]:
        if kind == "conv":
            scale[name] = f32(max(group_range[find(name)], 1e-6) / 127.0)
        else:
            scale[name] = scale[ins[0]]
    layers = []
    for name, kind, ins, p in GRAPH:
        if kind != "conv":
            continue
        conv = net.convs[name]
        w = conv.weight.detach().numpy().astype(np.float64)
        b = conv.bias.detach().numpy().astype(np.float64)
        s_in, s_out = scale[ins[0]], scale[name]
        wmax = np.abs(w).reshape(w.shape[0], -1).max(axis=1)
        wscale = np.where(wmax > 0, wmax / 127.0, 1.0)
        wq = np.clip(np.round(w / wscale[:, None, None, None]), -127, 127).astype(np.int8)
        bq = np.round(b / (s_in * wscale)).astype(np.int64)
        if np.any(np.abs(bq) > 2 ** 31 - 1):
            raise ValueError(f"layer {name}: bias does not fit int32")
        mults, shifts = zip(*(requant(s_in * ws / s_out) for ws in wscale))
        layers.append(dict(name=name, cin=int(w.shape[1]), cout=int(w.shape[0]), k=p["k"], stride=p["stride"],
                           pad=p["k"] // 2, relu=p["relu"], in_scale=s_in, out_scale=s_out, weights_int8=wq,
                           bias_int32=bq.astype(np.int32), mult=np.array(mults, np.int64),
                           shift=np.array(shifts, np.int64), weights_f32=w.astype(np.float32),
                           bias_f32=b.astype(np.float32)))
    return layers, scale


def quantise_input(x, scale):
    """ir::quantise_input: q = clamp(floor(v / scale + 0.5), 0, 127) in float32 arithmetic."""
    q = np.floor(np.asarray(x, np.float32) / np.float32(scale) + np.float32(0.5))
    return np.clip(q, 0, 127).astype(np.int64)


def check_pattern(h, w):
    """The INT8 input of the weight file's self-check: q(c, y, x) = (7c + 13y + 29x) mod 128."""
    c, y, x = np.meshgrid(np.arange(3), np.arange(h), np.arange(w), indexing="ij")
    return ((7 * c + 13 * y + 29 * x) % 128).astype(np.int64)[None]


def run_int8(layers, x, scale_in=None, q_input=None):
    """Bit-exact emulation of ir::run_int8 (float64 convolution of integers is exact: every
    partial sum is below 2^53). x: (1, 3, H, W) float in [0, 1] (or q_input: the INT8 input)."""
    L = {l["name"]: l for l in layers}
    if q_input is not None:
        x = None
    t = {"input": q_input if x is None else quantise_input(x, scale_in)}
    for name, kind, ins, p in GRAPH[1:]:
        if kind == "conv":
            l = L[name]
            acc = F.conv2d(torch.from_numpy(t[ins[0]].astype(np.float64)),
                           torch.from_numpy(l["weights_int8"].astype(np.float64)), None, l["stride"], l["pad"])
            acc = acc.numpy().astype(np.int64) + l["bias_int32"].astype(np.int64)[None, :, None, None]
            if np.any(np.abs(acc) > 2 ** 31 - 1):
                raise ValueError(f"layer {name}: accumulator overflow")
            m = l["mult"][None, :, None, None]
            s = l["shift"][None, :, None, None]
            y = (acc * m + (np.int64(1) << (s - 1))) >> s
            if l["relu"]:
                y = np.maximum(y, 0)
            t[name] = np.clip(y, -128, 127)
        elif kind == "upsample2x":
            t[name] = t[ins[0]].repeat(2, axis=2).repeat(2, axis=3)
        else:
            t[name] = np.concatenate([t[ins[0]], t[ins[1]]], 1)
    return t["out"], t


def b64(a, dtype):
    return base64.b64encode(np.ascontiguousarray(a, dtype=np.dtype(dtype).newbyteorder("<")).tobytes()).decode()


def self_check(layers, h=64, w=96):
    """run_int8 of the fixed pattern: ir_net's tests check the C++ run_int8 gives the same."""
    y, _ = run_int8(layers, None, q_input=check_pattern(h, w))
    flat = y.reshape(-1).astype(np.int64)
    weights = (np.arange(flat.size, dtype=np.int64) % 251) + 1
    return {"height": h, "width": w, "input": "q(c, y, x) = (7c + 13y + 29x) mod 128",
            "output_sum": int(flat.sum()), "output_weighted_sum": int((flat * weights).sum()),
            "weighted_sum": "sum of q[i] * (i mod 251 + 1) over the output in CHW order",
            "output_first": [int(v) for v in flat[:16]]}


def write_weights(path, layers, scale, offset, gain, meta):
    names = [n for n, _, _, _ in GRAPH]
    nodes = []
    conv_index = {l["name"]: i for i, l in enumerate(layers)}
    for name, kind, ins, _ in GRAPH:
        node = {"name": name, "kind": kind}
        if ins:
            node["a"] = names.index(ins[0])
        if len(ins) > 1:
            node["b"] = names.index(ins[1])
        if kind == "conv":
            node["layer"] = conv_index[name]
        nodes.append(node)
    doc = {
        "format": "rtlm-mpbr-ir-net",
        "version": 1,
        "input": {"channels": 3, "scale": scale["input"],
                  "encoding": "sRGB display values in [0, 1], q = clamp(round(v / scale), 0, 127)"},
        "output": {"channels": 10, "maps": MAPS, "offset": [f32(v) for v in offset], "gain": [f32(v) for v in gain],
                   "decode": "v = offset + gain * y; albedo clamp 0..1, normal normalised, depth exp, lighting exp"},
        "nodes": nodes,
        "output_node": names.index("out"),
        "layers": [{
            "name": l["name"], "cin": l["cin"], "cout": l["cout"], "k": l["k"], "stride": l["stride"], "pad": l["pad"],
            "relu": l["relu"], "in_scale": l["in_scale"], "out_scale": l["out_scale"],
            "bias_int32": [int(v) for v in l["bias_int32"]], "mult": [int(v) for v in l["mult"]],
            "shift": [int(v) for v in l["shift"]], "bias_f32": [f32(v) for v in l["bias_f32"]],
            "weights_int8": b64(l["weights_int8"], np.int8), "weights_f32": b64(l["weights_f32"], np.float32),
        } for l in layers],
        "check": self_check(layers),
        "training": meta,
    }
    with open(path, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")


# ------------------------------------------------------------------------------ main
def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--train", required=True, help="training .npy from mpbr_ir_dataset (480x640)")
    ap.add_argument("--test", required=True, help="held-out .npy from mpbr_ir_dataset (480x640)")
    ap.add_argument("--out", required=True, help="weight file (JSON) to write")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--iters", type=int, default=700)
    ap.add_argument("--batch", type=int, default=4)
    ap.add_argument("--crop", type=int, nargs=2, default=[128, 192], metavar=("H", "W"),
                    help="training crop (multiples of 32: the net downsamples 32x)")
    ap.add_argument("--lr", type=float, default=3e-3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--calib", type=int, default=8, help="training images used to calibrate activation scales")
    ap.add_argument("--save-model", help="also write the trained FP32 state dict (torch.save) here")
    ap.add_argument("--load-model", help="skip training: quantise and evaluate this state dict")
    ap.add_argument("--percentile", type=float, default=99.99, help="calibration percentile of |activation|")
    args = ap.parse_args()
    if args.crop[0] % 32 or args.crop[1] % 32:
        sys.exit("train_ir_net: --crop must be multiples of 32")

    torch.manual_seed(args.seed)
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(args.seed)
    t0 = time.time()
    x, t = load(args.train)
    n, _, H, W = x.shape
    # Per-channel normalisation of the targets (so one INT8 output scale serves all ten).
    sub = t[:: max(1, n // 16), :, ::4, ::4].astype(np.float32)
    offset = sub.mean(axis=(0, 2, 3))
    gain = sub.std(axis=(0, 2, 3)) + 1e-6
    print(f"loaded {n} training images {H}x{W} in {time.time() - t0:.1f} s; target offset {offset.round(3)} "
          f"gain {gain.round(3)}", flush=True)
    for name, cin, cout, k, s, oh, ow, m in macs(480, 640):
        print(f"  {name:5s} {cin:3d}->{cout:3d} k{k} s{s} out {oh}x{ow}: {m / 1e6:.2f} MMAC")
    total = sum(m for *_, m in macs(480, 640))
    print(f"  total {total} MAC per 480x640 frame ({total / 19.2e9 * 1e3:.2f} ms at 19.2 GMAC/s)", flush=True)

    net = Net()
    opt = torch.optim.Adam(net.parameters(), lr=args.lr)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=args.lr, total_steps=args.iters, pct_start=0.1)
    off_t = torch.from_numpy(offset)[None, :, None, None]
    gain_t = torch.from_numpy(gain)[None, :, None, None]
    ch, cw = args.crop
    losses = []
    t1 = time.time()
    if args.load_model:
        net.load_state_dict(torch.load(args.load_model))
        args.iters = 0
    for it in range(args.iters):
        idx = rng.integers(0, n, args.batch)
        ys = rng.integers(0, H - ch + 1, args.batch)
        xs = rng.integers(0, W - cw + 1, args.batch)
        flip = rng.random(args.batch) < 0.5
        xb = np.stack([x[i, :, y:y + ch, u:u + cw] for i, y, u in zip(idx, ys, xs)]).astype(np.float32)
        tb = np.stack([t[i, :, y:y + ch, u:u + cw] for i, y, u in zip(idx, ys, xs)]).astype(np.float32)
        xb[flip] = xb[flip, :, :, ::-1]
        tb[flip] = tb[flip, :, :, ::-1]
        tb[flip, 3] *= -1.0  # a mirrored image mirrors the normal's x
        xb_t = torch.from_numpy(xb)
        tb_t = (torch.from_numpy(tb) - off_t) / gain_t
        loss = F.mse_loss(net(xb_t), tb_t)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        losses.append(float(loss.detach()))
        if args.save_model and (it + 1) % 100 == 0:
            torch.save(net.state_dict(), args.save_model)  # checkpoint
        if (it + 1) % 100 == 0 or it + 1 == 10:
            print(f"iter {it + 1}/{args.iters} loss {np.mean(losses[-100:]):.4f} "
                  f"({time.time() - t1:.0f} s)", flush=True)
    train_s = time.time() - t1
    if args.save_model:
        torch.save(net.state_dict(), args.save_model)

    # Calibration, quantisation, evaluation on held-out seeds.
    net.eval()
    # Own generator: the calibration set does not depend on how many training draws were made.
    calib_rng = np.random.default_rng(args.seed + 1_000_003)
    calib = x[np.sort(calib_rng.choice(n, size=min(args.calib, n), replace=False))].astype(np.float32)
    layers, scale = quantise(net, calib, args.percentile)
    del x, t
    a = np.load(args.test, mmap_mode="r")
    fp, q, ref = [], [], []
    with torch.no_grad():
        for i in range(a.shape[0]):
            img = np.array(a[i:i + 1], np.float32)
            fp.append(net(torch.from_numpy(img[:, 0:3])).numpy())
            yq, _ = run_int8(layers, img[:, 0:3], scale["input"])
            q.append(yq.astype(np.float32) * layers[-1]["out_scale"])
            ref.append(img)
    fp, q, ref = np.concatenate(fp), np.concatenate(q), np.concatenate(ref)
    d_fp, d_q, d_ref = decode(fp, offset, gain), decode(q, offset, gain), truth(ref)
    acc = {"fp32_vs_truth": report(d_fp, d_ref), "int8_vs_truth": report(d_q, d_ref),
           "int8_vs_fp32": report(d_q, d_fp)}
    for k, v in acc.items():
        print(f"{k}: {v}")
    meta = {"script": "scripts/train_ir_net.py", "seed": args.seed, "iters": args.iters, "batch": args.batch,
            "crop": args.crop, "lr": args.lr, "threads": args.threads, "torch": torch.__version__,
            "train_images": int(n), "train_file": args.train, "test_images": int(a.shape[0]),
            "test_file": args.test, "train_seconds": round(train_s, 1),
            "loss_first100": round(float(np.mean(losses[:100])), 4) if losses else None,
            "loss_last100": round(float(np.mean(losses[-100:])), 4) if losses else None,
            "calib_images": int(calib.shape[0]), "calib_percentile": args.percentile,
            "macs_480x640": int(total), "python_eval_held_out": acc}
    write_weights(args.out, layers, scale, offset, gain, meta)
    print(f"wrote {args.out}; training {train_s:.0f} s, total {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
