#!/usr/bin/env python3
"""Which BDPT strategies make the noise of the anchor scene's caustic window (scenes/cornell-caustic.json).

Renders SEEDS images of SPP samples with `--strategies` (the MIS-weighted image of every (s, t) up to
--depth segments), then prints, for the caustic window of benches/sidebyside.py split into the pixels whose
camera ray hits the glass sphere and the others, the window's relMSE (variance across seeds / (mean +
0.01)², averaged over the pixels) and each strategy's, largest first. Session 8 used it to find that the
directly seen floor's caustic noise is (0, 5)'s, E D S S L (benches/README.md, "Session 8: specular
splits").

    python3 benches/strategy_noise.py target/release/veach --spp 8 --seeds 6 [--args "--specular-splits 0"]
"""
import argparse
import os
import shlex
import subprocess
import sys
import tempfile

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(REPO, "benches"))
from sidebyside import anchor_windows  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("veach")
    ap.add_argument("--spp", type=int, default=8)
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--depth", type=int, default=7)
    ap.add_argument("--args", default="", help="extra options of every render")
    ap.add_argument("--top", type=int, default=12)
    args = ap.parse_args()
    import mitsuba as mi

    mi.set_variant("scalar_rgb")

    def read(p):
        return np.array(mi.Bitmap(p), dtype=np.float64)[..., :3]

    tmp = tempfile.mkdtemp(prefix="strategy-noise-")
    for s in range(args.seeds):
        subprocess.run([args.veach, "render", os.path.join(REPO, "scenes", "cornell-caustic.json"), "--integrator",
                        "bdpt", "--spp", str(args.spp), "--seed", str(100 + s), "--strategies",
                        os.path.join(tmp, str(s)), "--strategies-depth", str(args.depth), "-q", "-o",
                        os.path.join(tmp, f"{s}.exr")] + shlex.split(args.args), check=True, capture_output=True)
    full = np.array([read(os.path.join(tmp, f"{s}.exr")) for s in range(args.seeds)])
    res = full.shape[1]
    ref = full.mean(axis=0)
    # pixels whose camera ray hits the glass sphere (the anchor's pinhole: eye (0, 0, 3.9), 39.3 degrees)
    eye, t = np.array([0.0, 0.0, 3.9]), np.tan(np.radians(39.3) / 2)
    ys, xs = np.mgrid[0:res, 0:res]
    d = np.stack([((xs + 0.5) / res * 2 - 1) * t, (1 - (ys + 0.5) / res * 2) * t, -np.ones((res, res))], -1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    oc = eye - np.array([0.45, -0.7, 0.35])
    b = (d * oc).sum(-1)
    glass = b * b - ((oc * oc).sum() - 0.09) > 0
    x0, y0, x1, y1 = anchor_windows(res, res)[0]["caustic"]
    win = np.zeros((res, res), bool)
    win[y0:y1, x0:x1] = True

    def rel(imgs, m):
        v = imgs.var(axis=0, ddof=1) / (ref + 0.01) ** 2
        return float(v.mean(axis=-1)[m].mean())

    masks = {"seen directly": win & ~glass, "through the glass": win & glass}
    print(f"cornell-caustic {res}x{res} bdpt, {args.spp} spp x {args.seeds} seeds {args.args!r}: caustic window "
          + ", ".join(f"{k} {rel(full, m):.4g} ({m.sum() / win.sum():.2f} of its pixels)" for k, m in masks.items()))
    rows = []
    for f in sorted(os.listdir(os.path.join(tmp, "0"))):
        imgs = np.array([read(os.path.join(tmp, str(s), f)) for s in range(args.seeds)])
        rows.append((rel(imgs, masks["seen directly"]), rel(imgs, masks["through the glass"]), f[:-4]))
    rows.sort(reverse=True)
    print("strategy (k segments, s, t): relMSE seen directly / through the glass")
    for a, g, name in rows[:args.top]:
        print(f"  {name}: {a:.4f} / {g:.4f}")


if __name__ == "__main__":
    main()
