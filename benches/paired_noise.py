#!/usr/bin/env python3
"""Paired noise of two veach binaries on one scene (benches/README.md, "BDPT connections by Russian roulette").

Each seed is rendered by both binaries; when they draw the same camera-side random numbers (as BDPT with and
without connection roulette does), the mean of (b - a)^2 / (ref + 0.01)^2 is the relMSE that b adds to a's.
Prints, per window, the relMSE across seeds of each binary, a's plus the paired added part, and the efficiency
of b against a (relMSE x CPU time). Needs numpy and Mitsuba's Python module (to read EXR, as sidebyside.py).

    python3 benches/paired_noise.py SCENE SPP SEEDS BIN_A BIN_B [--threads N]

Two option sets of one binary, or of two (session 7, qmc7): `--integrator path`, `--a-args "--sampler
independent"`, `--b-args "--sampler sobol"`; `--instr-ratio R` (b's instructions per sample over a's, e.g. from
callgrind) adds an efficiency from it instead of the noisy CPU time. When a and b draw different random numbers
the "paired" columns mean nothing (the relMSE columns still do).
"""
import argparse
import os
import resource
import shlex
import subprocess
import sys

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(REPO, "benches"))
from sidebyside import anchor_windows  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("spp", type=int)
    ap.add_argument("seeds", type=int)
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--resolution", type=int, default=256)
    ap.add_argument("--integrator", default="bdpt")
    ap.add_argument("--a-args", default="", help="extra options of a's renders")
    ap.add_argument("--b-args", default="", help="extra options of b's renders")
    ap.add_argument("--instr-ratio", type=float, default=None, help="b's cost per sample over a's")
    ap.add_argument("--keep", default=None, help="save the images to this .npz")
    args = ap.parse_args()
    extra = {"a": shlex.split(args.a_args), "b": shlex.split(args.b_args)}
    import mitsuba as mi

    mi.set_variant("scalar_rgb")

    def read(p):
        return np.array(mi.Bitmap(p), dtype=np.float64)[..., :3]

    res = args.resolution
    ref = read(os.path.join(REPO, "references", args.scene + ".exr"))
    wins = {"whole": None}
    if args.scene == "cornell-caustic":
        wins.update(anchor_windows(res, res)[0])
    imgs = {"a": [], "b": []}
    cpu = {"a": 0.0, "b": 0.0}
    seed_cpu = {"a": [], "b": []}
    for s in range(args.seeds):
        # the order flips every seed, so that a drift of the host's speed does not favour either
        order = (("a", args.a), ("b", args.b)) if s % 2 == 0 else (("b", args.b), ("a", args.a))
        for k, binary in order:
            out = f"/tmp/paired-{os.getpid()}-{k}.exr"
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            subprocess.run(
                [binary, "render", os.path.join(REPO, "scenes", args.scene + ".json"), "--integrator", args.integrator,
                 "--resolution", f"{res}x{res}", "--spp", str(args.spp), "--seed", str(100 + s),
                 "--threads", str(args.threads), "-q", "-o", out] + extra[k],
                check=True, capture_output=True)
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            c = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
            cpu[k] += c
            seed_cpu[k].append(c)
            imgs[k].append(read(out))

    if ref.shape[0] != res:
        # references/ are rendered at other resolutions: the mean of every render here, as sidebyside.py
        ref = np.mean(imgs["a"] + imgs["b"], axis=0)

    def rel(var, w):
        r = var / (ref + 0.01) ** 2
        if w is not None:
            x0, y0, x1, y1 = w
            r = r[y0:y1, x0:x1]
        return float(r.mean())

    a, b = np.array(imgs["a"]), np.array(imgs["b"])
    va, vb, added = a.var(axis=0, ddof=1), b.var(axis=0, ddof=1), ((b - a) ** 2).mean(axis=0)
    ta, tb = (cpu[k] / args.seeds / args.spp for k in ("a", "b"))
    per_seed = np.array(seed_cpu["b"]) / np.array(seed_cpu["a"])
    cpu_paired = (per_seed.mean(), per_seed.std(ddof=1) / np.sqrt(len(per_seed)) if len(per_seed) > 1 else 0.0)
    if args.keep:
        np.savez_compressed(args.keep, a=a.astype(np.float32), b=b.astype(np.float32))
    print(f"{args.scene} {res}x{res} {args.integrator}, {args.spp} spp x {args.seeds} seeds, a {args.a_args!r} "
          f"b {args.b_args!r}, CPU s per spp a {ta:.4f} b {tb:.4f} (b / a per seed {cpu_paired[0]:.3f} ± "
          f"{cpu_paired[1]:.3f}: one render each, so only a rough ratio; alternated rounds of more renders, or "
          f"callgrind's instruction counts, measure cost)")
    for n, w in wins.items():
        r0, r1, ad = rel(va, w), rel(vb, w), rel(added, w)
        # the relMSE estimate's own spread: per seed, the squared error against the pooled mean
        line = (f"  {n}: relMSE a {r0:.4g} b {r1:.4g} (b / a {r1 / r0:.3f}), paired a + added {r0 + ad:.4g} "
                f"(+{ad / r0 * 100:.1f} %), efficiency b / a CPU {r0 * ta / ((r0 + ad) * tb):.3f} "
                f"unpaired {r0 * ta / (r1 * tb):.3f}")
        if args.instr_ratio:
            line += f", by instructions {r0 / (r1 * args.instr_ratio):.3f}"
        print(line)


if __name__ == "__main__":
    main()
