#!/usr/bin/env python3
"""Independent cross-check of veach's Mitsuba XML loader against Mitsuba 3 itself (not run in CI).

Renders one Mitsuba 3 scene with Mitsuba (scalar_rgb, the scene's integrator) and with veach (`veach render
SCENE.xml`), both at the same small resolution and sample count, and compares them: mean radiance and the
per-pixel relative MSE, sum (a - b)^2 / (b^2 + 1e-2) / N. As a noise floor it also renders veach twice with
different seeds: if the loader got the camera frame, field of view, materials and emitters right, Mitsuba vs
veach is about as far apart as veach vs veach.

Usage (from the repository root, after `cargo build --release`):

    python3 -m venv /tmp/mi && /tmp/mi/bin/pip install mitsuba numpy
    /tmp/mi/bin/python benches/mitsuba_crosscheck.py scenes/cornell-box.xml --res 64 --spp 1024

The scene must take `$res` and `$spp` parameters (scenes/cornell-box.xml does); they are passed to Mitsuba
as keyword arguments of `load_file` and to veach as `-D res=… -D spp=…`.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np


def rel_mse(a, b):
    return float(np.mean((a - b) ** 2 / (b**2 + 1e-2)))


def veach(exe, scene, res, spp, seed, out):
    subprocess.run(
        [exe, "render", scene, "-D", f"res={res}", "-D", f"spp={spp}", "--seed", str(seed),
         "--quiet", "-o", out],
        check=True,
    )
    import mitsuba as mi

    return np.array(mi.Bitmap(out), dtype=np.float64)[..., :3]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("--res", type=int, default=64)
    ap.add_argument("--spp", type=int, default=1024)
    ap.add_argument("--veach", default="target/release/veach")
    args = ap.parse_args()

    import mitsuba as mi

    mi.set_variant("scalar_rgb")
    t = time.time()
    scene = mi.load_file(args.scene, res=str(args.res), spp=str(args.spp))
    img_m = np.array(mi.render(scene, spp=args.spp), dtype=np.float64)[..., :3]
    t_m = time.time() - t
    with tempfile.TemporaryDirectory() as d:
        t = time.time()
        img_v = veach(args.veach, args.scene, args.res, args.spp, 0, os.path.join(d, "a.exr"))
        t_v = time.time() - t
        img_v2 = veach(args.veach, args.scene, args.res, args.spp, 1, os.path.join(d, "b.exr"))
    print(f"scene {args.scene}, {args.res}x{args.res}, {args.spp} spp")
    print(f"mitsuba {mi.__version__} (scalar_rgb): {t_m:.1f} s; veach: {t_v:.1f} s")
    for name, im in [("mitsuba", img_m), ("veach seed 0", img_v), ("veach seed 1", img_v2)]:
        print(f"  mean radiance {name:>13}: {im.mean(axis=(0, 1))}  (all channels {im.mean():.5f})")
    ratio = img_m.mean() / img_v.mean()
    print(f"  mean mitsuba / veach: {ratio:.4f}")
    print(f"  relMSE mitsuba vs veach:      {rel_mse(img_m, img_v):.5f}")
    print(f"  relMSE veach vs veach (noise): {rel_mse(img_v2, img_v):.5f}")
    # the mean over many pixels has a small standard error: compare by blocks of 8x8 pixels too
    b = args.res // 8
    bm = img_m[: b * 8, : b * 8].reshape(b, 8, b, 8, 3).mean(axis=(1, 3))
    bv = img_v[: b * 8, : b * 8].reshape(b, 8, b, 8, 3).mean(axis=(1, 3))
    bv2 = img_v2[: b * 8, : b * 8].reshape(b, 8, b, 8, 3).mean(axis=(1, 3))
    print(f"  8x8-block relMSE mitsuba vs veach: {rel_mse(bm, bv):.6f}; veach vs veach: {rel_mse(bv2, bv):.6f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
