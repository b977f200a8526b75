#!/usr/bin/env python3
"""Side-by-side comparison of veach with Mitsuba 3 on one Mitsuba XML scene (issue 8; not part of CI).

Two measurements, in one run, one renderer process after the other:

1. Cost. Each renderer (veach path, veach bdpt, Mitsuba 3 `path` in its `llvm_ad_rgb` and `scalar_rgb`
   variants) renders the scene at its own resolution and depth twice, with a small and a larger spp, on 1
   and on 2 threads. The CPU time (user + sys) of each process is the delta of
   `resource.getrusage(RUSAGE_CHILDREN)` around it, and its wall time is timed around it too. The cost per
   spp is the marginal one, (CPU_b - CPU_a) / (spp_b - spp_a): process start, scene loading, Mitsuba's
   Python import and JIT compilation cancel out, and are reported as the fixed overhead CPU_a - spp_a * cost.
   Camera paths per CPU-second = pixels / (CPU-s per spp). Each Mitsuba process renders 1 spp first, with an
   empty Dr.Jit kernel cache (HOME is a fresh directory), and reports the CPU time of that first render
   inside the process: the JIT compile time is that minus the cost of one spp.

2. Equal-time noise, as issue 8 defines it: the relative MSE of one image = the per-pixel variance across
   N independent seeds / (reference + 0.01)^2, averaged over pixels and RGB, over the whole image and over
   windows (the caustic under the glass sphere; the ceiling, lit only indirectly). The budget is CPU time
   (the machine is shared, so wall time depends on others' load): each renderer renders every seed at
   spp = round(budget / its marginal CPU-s per spp on --threads threads), measured in step 1. Default 20
   CPU-s = 10 s on 2 threads, the anchor of the issue. `--wall` makes the budget wall-clock seconds instead
   (true equal time, meaningful only on an idle machine). The reference is the mean of all seeds of all
   renderers (default) or `--reference EXR`. The ratios compare relMSE at exactly the budget: relMSE x (the
   render's time - the fixed overhead of step 1) / budget, as relMSE goes as 1 / time.

Windows are pixel rectangles [x0, x1) x [y0, y1) of the image (row 0 at the top). For
scenes/cornell-caustic.xml (or --anchor-windows) they are derived from the scene's geometry at its
resolution (see `anchor_windows`): the caustic window is the image of the floor region that the glass
sphere covers as seen from the centre of the light (the central projection of the sphere onto the floor
y = -1, where its caustic and shadow lie), and the ceiling window is the image of the ceiling rectangle
x in [-0.5, 0.5], z in [0.5, 0.9] (in front of the light, which ends at z = 0.25). `--window NAME=x0,y0,x1,y1`
adds or replaces one.

Both renderers read the same file: max_depth (segments, -1 unbounded, in both) and rr_depth come from the
scene; `-D NAME=VALUE` is passed to both (veach `-D`, Mitsuba `load_file(..., NAME=VALUE)`). The spp and
seed of each render are given on veach's command line and to `mi.render`, so the scene needs no parameter.

Setup (a fresh machine): `bash benches/mitsuba/setup.sh` (Mitsuba 3.9 from PyPI, Debian's libllvm19
unpacked under target/mitsuba/; see benches/README.md), then `cargo build --release`, then from the
repository root:

    python3 benches/sidebyside.py                        # the full run: ~7 min on 2 idle cores (27 at load 5-8)
    python3 benches/sidebyside.py --quick                # a smoke test: about 1 min
    python3 benches/sidebyside.py --renderers veach-bdpt,mitsuba-llvm --seeds 4 --budget 10 --out /tmp/sbs

Prints the tables and the ratios issue 8's targets are stated in, and writes everything (every process's
times, spp, the windows, the metrics, the load) to DIR/sidebyside.json (`--out`, default
target/sidebyside), with each seed's image as DIR/RENDERER-seedK.exr.
"""
import argparse
import datetime
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

RENDERERS = ["veach-path", "veach-bdpt", "mitsuba-llvm", "mitsuba-scalar"]
# Not run unless named in --renderers: veach with its Owen-scrambled Sobol sampler (`--sampler sobol`; the
# names above pin `--sampler independent`, the sampler Mitsuba's `independent` matches)
# and veach bdpt without its specular splits (`--specular-splits 0`, the estimator before session 8)
EXTRA_RENDERERS = ["veach-path-sobol", "veach-bdpt-sobol", "veach-bdpt-nosplit"]
VARIANT = {"mitsuba-llvm": "llvm_ad_rgb", "mitsuba-scalar": "scalar_rgb"}
# First guesses of CPU-s per spp at 256 x 256 on the anchor scene, to size the calibration runs only
GUESS = {"veach-path": 0.09, "veach-bdpt": 0.4, "mitsuba-llvm": 0.045, "mitsuba-scalar": 0.11,
         "veach-path-sobol": 0.09, "veach-bdpt-sobol": 0.4, "veach-bdpt-nosplit": 0.4}
# pbrt-v4's bdpt on the anchor scene, 256 x 256, depth 16 (issue 8): CPU-s per spp
PBRT_BDPT_CPU_PER_SPP = 1.38
# Mitsuba llvm_ad_rgb path's anchors (issue 8): relMSE at 10 s on 2 threads, whole image and caustic
ANCHOR_MITSUBA_LLVM = {"whole": 0.0114, "caustic": 0.0218}
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LLVM_UNPACKED = os.path.join(REPO, "target/mitsuba/llvm19/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1")


# ----------------------------------------------------------------------------------------------------------
# The Mitsuba worker: one render in its own process, so that its CPU time is the process's
# ----------------------------------------------------------------------------------------------------------


def mitsuba_worker(spec):
    """Renders spec["spp"] spp with spec["seed"]; with spec["warmup"] first 1 spp (seed + 2^20) to time the
    first render of the process (Dr.Jit tracing and kernel compilation). Prints a JSON line of in-process
    timings (time.process_time: all threads of the process)."""
    c0, w0 = time.process_time(), time.time()
    import drjit as dr
    import mitsuba as mi

    mi.set_variant(spec["variant"])
    dr.set_thread_count(spec["threads"])
    out = {"import_cpu": time.process_time() - c0, "import_wall": time.time() - w0}
    c0, w0 = time.process_time(), time.time()
    scene = mi.load_file(spec["scene"], **spec["defines"])
    out.update(load_cpu=time.process_time() - c0, load_wall=time.time() - w0)
    if spec["warmup"]:
        c0, w0 = time.process_time(), time.time()
        np.array(mi.render(scene, spp=1, seed=spec["seed"] + (1 << 20)))
        out.update(warmup_cpu=time.process_time() - c0, warmup_wall=time.time() - w0)
    c0, w0 = time.process_time(), time.time()
    img = np.array(mi.render(scene, spp=spec["spp"], seed=spec["seed"]), dtype=np.float32)
    out.update(render_cpu=time.process_time() - c0, render_wall=time.time() - w0)
    # .npy, not EXR: mi.Bitmap.write deadlocks after dr.set_thread_count(1) (Mitsuba 3.9.1, Dr.Jit 1.5.0)
    np.save(spec["out"], img[..., :3])
    out["mitsuba"] = mi.__version__
    print("SIDEBYSIDE " + json.dumps(out), flush=True)


# ----------------------------------------------------------------------------------------------------------
# Running one render and timing its process
# ----------------------------------------------------------------------------------------------------------


def run_timed(cmd, env=None):
    """Runs cmd to completion; returns (CPU-s user + sys, wall s, stdout + stderr) of that child alone (the
    processes run one at a time, so the RUSAGE_CHILDREN delta is this one's)."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    w0 = time.perf_counter()
    p = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.perf_counter() - w0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        sys.exit(f"sidebyside: {' '.join(cmd)} failed ({p.returncode}):\n{p.stdout}")
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return cpu, wall, p.stdout


def render(args, name, spp, seed, threads, out, warmup=False, home=None):
    """One render of the scene by renderer `name`; returns a dict of its times."""
    defines = dict(d.split("=", 1) for d in args.define)
    rec = {"renderer": name, "spp": spp, "seed": seed, "threads": threads}
    if name.startswith("veach"):
        cmd = [args.veach, "render", args.scene, "--integrator", name.split("-")[1], "--spp", str(spp),
               "--seed", str(seed), "--threads", str(threads), "-q", "-o", out,
               "--sampler", "sobol" if name.endswith("-sobol") else "independent"]
        if name.endswith("-nosplit"):
            cmd += ["--specular-splits", "0"]
        for k, v in defines.items():
            cmd += ["-D", f"{k}={v}"]
        cpu, wall, text = run_timed(cmd)
        rec["summary"] = text.strip().splitlines()[0] if text.strip() else ""
    else:
        spec = {"variant": VARIANT[name], "threads": threads, "scene": args.scene, "spp": spp,
                "seed": seed, "out": out + ".npy", "warmup": warmup, "defines": defines}
        env = dict(os.environ, DRJIT_LIBLLVM_PATH=args.libllvm)
        if home:
            env["HOME"] = home  # Dr.Jit keeps its kernel cache in ~/.drjit
        cpu, wall, text = run_timed([sys.executable, __file__, "--mitsuba-worker", json.dumps(spec)], env)
        line = [s for s in text.splitlines() if s.startswith("SIDEBYSIDE ")]
        if not line:
            sys.exit(f"sidebyside: the Mitsuba worker printed no result:\n{text}")
        rec.update(json.loads(line[-1][len("SIDEBYSIDE "):]))
        import mitsuba as mi  # the parent's scalar_rgb: an EXR copy of the image, as veach writes

        mi.Bitmap(np.load(out + ".npy")).write(out)
        os.remove(out + ".npy")
    rec.update(cpu=cpu, wall=wall)
    return rec


def read_exr(path):
    import mitsuba as mi

    return np.array(mi.Bitmap(path), dtype=np.float64)[..., :3]


# ----------------------------------------------------------------------------------------------------------
# Geometry of the anchor scene's windows
# ----------------------------------------------------------------------------------------------------------


def project(points, eye, fov_y_deg, width, height):
    """Pixel coordinates (x right, y down from the top row) of world points seen by the anchor's pinhole,
    which looks along -z from `eye` with +y up (scenes/cornell-caustic.*)."""
    t = np.tan(np.radians(fov_y_deg) / 2)
    d = points - eye
    depth = -d[:, 2]
    x_ndc = d[:, 0] / depth / t / (width / height)
    y_ndc = d[:, 1] / depth / t
    return (x_ndc + 1) / 2 * width, (1 - y_ndc) / 2 * height


def rect_of(px, py, width, height):
    x0, y0 = max(0, int(np.floor(px.min()))), max(0, int(np.floor(py.min())))
    x1, y1 = min(width, int(np.ceil(px.max()))), min(height, int(np.ceil(py.max())))
    return [x0, y0, x1, y1]


def anchor_windows(width, height):
    """The caustic and ceiling windows of scenes/cornell-caustic.* (issue 8's scene description): camera at
    (0, 0, 3.9) looking at the origin, vertical fov 39.3 degrees; glass sphere centre (0.45, -0.7, 0.35),
    radius 0.3; light centre (0, 0.998, 0); floor y = -1; ceiling y = 1."""
    eye, fov = np.array([0.0, 0.0, 3.9]), 39.3
    centre, radius, light = np.array([0.45, -0.7, 0.35]), 0.3, np.array([0.0, 0.998, 0.0])
    # the sphere's points (a dense Fibonacci set), projected from the light's centre onto the floor
    n = 20000
    k = np.arange(n) + 0.5
    cos_t = 1 - 2 * k / n
    phi = np.pi * (1 + 5**0.5) * k
    sin_t = np.sqrt(1 - cos_t**2)
    p = centre + radius * np.stack([sin_t * np.cos(phi), cos_t, sin_t * np.sin(phi)], axis=1)
    s = (-1 - light[1]) / (p[:, 1] - light[1])
    floor = light + s[:, None] * (p - light)
    caustic = rect_of(*project(floor, eye, fov, width, height), width, height)
    xs, zs = np.meshgrid(np.linspace(-0.5, 0.5, 11), np.linspace(0.5, 0.9, 5))
    ceil = np.stack([xs.ravel(), np.ones(xs.size), zs.ravel()], axis=1)
    ceiling = rect_of(*project(ceil, eye, fov, width, height), width, height)
    return {"caustic": caustic, "ceiling": ceiling}, {
        "caustic": "floor y = -1 under the glass sphere: the sphere projected from the light's centre "
        f"(world x {floor[:, 0].min():.3f}..{floor[:, 0].max():.3f}, z {floor[:, 2].min():.3f}.."
        f"{floor[:, 2].max():.3f})",
        "ceiling": "ceiling y = 1, x in [-0.5, 0.5], z in [0.5, 0.9] (indirect light only)",
    }


# ----------------------------------------------------------------------------------------------------------
# Metrics
# ----------------------------------------------------------------------------------------------------------


def rel_mse(var, ref, win=None):
    """Issue 8's relative MSE of one image: per-pixel variance across seeds / (reference + 0.01)^2,
    averaged over the pixels (of the window) and RGB."""
    r = var / (ref + 0.01) ** 2
    if win is not None:
        x0, y0, x1, y1 = win
        r = r[y0:y1, x0:x1]
    return float(r.mean())


def bootstrap_rel_mse(images, ref, windows, scale, picks):
    """Bootstrap replicates of relMSE (whole and each window) x `scale`, one per row of `picks` (indices of
    the seeds drawn with replacement), the reference held fixed. Returns {window: array of values}."""
    reps = len(picks)
    out = {w: np.empty(reps) for w in ["whole"] + list(windows)}
    inv = 1.0 / (ref + 0.01) ** 2
    for b in range(reps):
        im = images[picks[b]]
        r = im.var(axis=0, ddof=1) * inv
        out["whole"][b] = r.mean() * scale
        for w, (x0, y0, x1, y1) in windows.items():
            out[w][b] = r[y0:y1, x0:x1].mean() * scale
    return out


BOOTSTRAP_REPS = 400


def block_rel_mse(a, b, k=8):
    """relMSE of a against b after averaging k x k blocks: a bias check between converged means."""
    h, w = (a.shape[0] // k) * k, (a.shape[1] // k) * k
    ba = a[:h, :w].reshape(h // k, k, w // k, k, 3).mean(axis=(1, 3))
    bb = b[:h, :w].reshape(h // k, k, w // k, k, 3).mean(axis=(1, 3))
    return float(np.mean((ba - bb) ** 2 / (bb + 0.01) ** 2))


def uptime():
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def fmt(x, digits=4):
    if x is None:
        return "-"
    if abs(x) >= 100:
        return f"{x:.0f}"
    return f"{x:.{digits}g}"


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------------------------
# The comparison
# ----------------------------------------------------------------------------------------------------------


def parse_args():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default="scenes/cornell-caustic.xml")
    ap.add_argument("--budget", type=float, help="CPU-seconds per image (default 20), or wall seconds "
                    "with --wall (default 10)")
    ap.add_argument("--wall", action="store_true", help="equal wall-clock time instead of equal CPU time")
    ap.add_argument("--seeds", type=int, default=8, help="independent images per renderer (default 8)")
    ap.add_argument("--renderers", default=",".join(RENDERERS))
    ap.add_argument("--threads", type=int, default=2, help="threads of the equal-time renders (default 2)")
    ap.add_argument("--cost-threads", default="1,2", help="thread counts of the cost runs (default 1,2)")
    ap.add_argument("--calibrate", type=float, default=4.0,
                    help="CPU-seconds of the larger cost run of each renderer (default 4)")
    ap.add_argument("--quick", action="store_true", help="a smoke test: budget 1, 3 seeds, short cost runs")
    ap.add_argument("--reference", help="reference EXR for the denominator (default: the pooled mean)")
    ap.add_argument("--window", action="append", default=[], metavar="NAME=x0,y0,x1,y1")
    ap.add_argument("--anchor-windows", action="store_true",
                    help="use cornell-caustic's caustic and ceiling windows whatever the scene")
    ap.add_argument("-D", "--define", action="append", default=[], metavar="NAME=VALUE",
                    help="a scene parameter for both renderers")
    ap.add_argument("--veach", default=os.path.join(REPO, "target/release/veach"))
    ap.add_argument("--libllvm", default=os.environ.get("DRJIT_LIBLLVM_PATH", LLVM_UNPACKED),
                    help="libLLVM for Mitsuba's llvm variant (default $DRJIT_LIBLLVM_PATH, else the one "
                    "benches/mitsuba/setup.sh unpacks)")
    ap.add_argument("--out", default=os.path.join(REPO, "target/sidebyside"))
    ap.add_argument("--rescore", action="store_true",
                    help="render nothing: score the images and times of an earlier run in --out again "
                    "(e.g. with another --reference or --window)")
    return ap.parse_args()


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "--mitsuba-worker":
        return mitsuba_worker(json.loads(sys.argv[2]))
    args = parse_args()
    import mitsuba as mi

    mi.set_variant("scalar_rgb")
    if args.rescore:
        with open(os.path.join(args.out, "sidebyside.json")) as f:
            result = json.load(f)
        names = list(result["noise"])
        result.setdefault("cost_threads", sorted({int(k.split("/")[1][:-1]) for k in result["cost"]}))
        images = {n: np.stack([read_exr(os.path.join(args.out, f"{n}-seed{k}.exr"))
                               for k in range(1, result["seeds"] + 1)]) for n in names}
        windows, window_doc = result["windows"], result["window_definitions"]
        for w in args.window:
            name, rect = w.split("=", 1)
            windows[name] = [int(v) for v in rect.split(",")]
            window_doc[name] = "given by --window"
        result["rescored"] = " ".join([os.path.basename(sys.argv[0])] + sys.argv[1:])
        return score(result, images, args.reference, args.out)

    if args.quick:
        args.seeds = min(args.seeds, 3)
        args.calibrate = min(args.calibrate, 0.6)
    if args.budget is None:
        args.budget = (0.5 if args.wall else 1.0) if args.quick else (10.0 if args.wall else 20.0)
    names = [r for r in args.renderers.split(",") if r]
    for r in names:
        if r not in RENDERERS + EXTRA_RENDERERS:
            sys.exit(f"sidebyside: unknown renderer {r!r} (known: {', '.join(RENDERERS + EXTRA_RENDERERS)})")
    if args.seeds < 2:
        sys.exit("sidebyside: --seeds must be at least 2 (a variance across seeds)")
    if "mitsuba-llvm" in names and not os.path.exists(args.libllvm):
        sys.exit(f"sidebyside: no libLLVM at {args.libllvm}: run benches/mitsuba/setup.sh")
    if any(r.startswith("veach") for r in names) and not os.path.exists(args.veach):
        sys.exit(f"sidebyside: no {args.veach}: run cargo build --release")
    cost_threads = sorted({int(t) for t in args.cost_threads.split(",")} | {args.threads})
    os.makedirs(args.out, exist_ok=True)
    work = tempfile.mkdtemp(prefix="sidebyside-")

    scene0 = mi.load_file(args.scene, **dict(d.split("=", 1) for d in args.define))
    width, height = (int(v) for v in scene0.sensors()[0].film().size())
    depth_info = " ".join(str(scene0.integrator()).split())
    pixels = width * height
    scale = pixels / 65536.0

    windows, window_doc = {}, {}
    if args.anchor_windows or os.path.basename(args.scene) == "cornell-caustic.xml":
        windows, window_doc = anchor_windows(width, height)
    for w in args.window:
        name, rect = w.split("=", 1)
        windows[name] = [int(v) for v in rect.split(",")]
        window_doc[name] = "given by --window"

    started = datetime.datetime.now(datetime.timezone.utc)
    load_before = uptime()
    commit = subprocess.run(["git", "-C", REPO, "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    print(f"sidebyside: {args.scene}, {width}x{height}, {started:%Y-%m-%d %H:%M} UTC, load {load_before}, "
          f"veach {commit}, mitsuba {mi.__version__}")
    print(f"  Mitsuba's integrator: {depth_info}")

    # ---- 1. cost ----
    cost = {}
    for name in names:
        g = GUESS[name] * scale
        for t in cost_threads:
            spp_a = max(1, round(0.1 * args.calibrate / g))
            spp_b = spp_a + max(2, round(args.calibrate / g))
            runs = []
            for spp in (spp_a, spp_b):
                home = tempfile.mkdtemp(dir=work) if name.startswith("mitsuba") else None
                out = os.path.join(work, f"cost-{name}-{t}-{spp}.exr")
                runs.append(render(args, name, spp, 1000 + spp, t, out, warmup=True, home=home))
            a, b = runs
            cpu_spp = (b["cpu"] - a["cpu"]) / (b["spp"] - a["spp"])
            wall_spp = (b["wall"] - a["wall"]) / (b["spp"] - a["spp"])
            c = {"runs": runs, "cpu_per_spp": cpu_spp, "wall_per_spp": wall_spp,
                 "paths_per_cpu_s": pixels / cpu_spp if cpu_spp > 0 else None,
                 "overhead_cpu": a["cpu"] - a["spp"] * cpu_spp, "overhead_wall": a["wall"] - a["spp"] * wall_spp}
            if name == "mitsuba-llvm":  # scalar_rgb compiles nothing
                c["jit_cpu"] = float(np.mean([r["warmup_cpu"] for r in runs])) - cpu_spp
                c["jit_wall"] = float(np.mean([r["warmup_wall"] for r in runs])) - wall_spp
                c["in_process_cpu_per_spp"] = b["render_cpu"] / b["spp"]
            cost[f"{name}/{t}t"] = c
            print(f"  cost {name:>14} {t}t: spp {spp_a}+{spp_b}: {cpu_spp * 1e3:.1f} ms CPU/spp, "
                  f"{wall_spp * 1e3:.1f} ms wall/spp, {pixels / cpu_spp / 1e6:.3f} M paths/CPU-s, "
                  f"overhead {c['overhead_cpu']:.2f} CPU-s"
                  + (f", JIT {c['jit_cpu']:.2f} CPU-s" if "jit_cpu" in c else ""), flush=True)

    # ---- 2. equal-time noise ----
    per = "wall_per_spp" if args.wall else "cpu_per_spp"
    noise, images = {}, {}
    shared_home = tempfile.mkdtemp(dir=work)  # one Dr.Jit kernel cache for all seeds: compiled once
    for name in names:
        c = cost[f"{name}/{args.threads}t"]
        spp = max(1, round(args.budget / c[per]))
        recs, imgs = [], []
        for k in range(1, args.seeds + 1):
            out = os.path.join(args.out, f"{name}-seed{k}.exr")
            home = shared_home if name.startswith("mitsuba") else None
            recs.append(render(args, name, spp, k, args.threads, out, home=home))
            imgs.append(read_exr(out))
        images[name] = np.stack(imgs)
        noise[name] = {"spp": spp, "runs": recs,
                       "cpu_mean": float(np.mean([r["cpu"] for r in recs])),
                       "wall_mean": float(np.mean([r["wall"] for r in recs]))}
        print(f"  noise {name:>14}: {args.seeds} seeds x {spp} spp, {noise[name]['cpu_mean']:.2f} CPU-s, "
              f"{noise[name]['wall_mean']:.2f} s wall each", flush=True)

    finished = datetime.datetime.now(datetime.timezone.utc)
    result = {
        "command": " ".join([os.path.basename(sys.argv[0])] + sys.argv[1:]),
        "scene": args.scene, "resolution": [width, height], "mitsuba_integrator": depth_info,
        "veach_commit": commit, "mitsuba_version": mi.__version__, "host": platform.node(),
        "started_utc": started.isoformat(), "finished_utc": finished.isoformat(),
        "load_before": load_before, "load_after": uptime(),
        "budget": args.budget, "budget_clock": "wall" if args.wall else "cpu", "threads": args.threads,
        "cost_threads": cost_threads, "seeds": args.seeds, "windows": windows,
        "window_definitions": window_doc, "cost": cost, "noise": noise,
    }
    return score(result, images, args.reference, args.out)


def score(result, images, reference, out_dir):
    """Computes the metrics, prints the tables and ratios, and writes out_dir/sidebyside.json."""
    names = list(result["noise"])
    noise, cost, windows = result["noise"], result["cost"], result["windows"]
    width, height = result["resolution"]
    pixels, scale = width * height, width * height / 65536.0
    cost_threads, threads, budget = result["cost_threads"], result["threads"], result["budget"]
    wall_clock = result["budget_clock"] == "wall"
    for k, v in windows.items():
        print(f"  window {k}: x {v[0]}..{v[2]}, y {v[1]}..{v[3]} ({(v[2] - v[0]) * (v[3] - v[1])} px): "
              f"{result['window_definitions'][k]}")

    if reference:
        ref = read_exr(reference)
        if ref.shape != (height, width, 3):
            sys.exit(f"sidebyside: {reference} is {ref.shape[1]}x{ref.shape[0]}, the scene {width}x{height}")
        ref_doc = f"--reference {reference}"
    else:
        ref = np.concatenate([images[n] for n in names]).mean(axis=0)
        ref_doc = f"pooled mean of all {sum(len(images[n]) for n in names)} images of {', '.join(names)}"
    result["reference"] = ref_doc
    boot, picks = {}, None
    for name in names:
        im = images[name]
        var = im.var(axis=0, ddof=1)
        mean = im.mean(axis=0)
        m = noise[name]
        m["relmse"] = {"whole": rel_mse(var, ref)}
        for w, rect in windows.items():
            m["relmse"][w] = rel_mse(var, ref, rect)
        # the render's own time (less the process's fixed overhead measured in the cost runs), and the
        # relMSE scaled to exactly the budget (relMSE goes as 1 / time): what the ratios compare
        c = cost[f"{name}/{threads}t"]
        spent = (m["wall_mean"] - c["overhead_wall"]) if wall_clock else (m["cpu_mean"] - c["overhead_cpu"])
        m["render_time"] = spent
        m["relmse_at_budget"] = {k: v * spent / budget for k, v in m["relmse"].items()}
        # the seeds' sampling error of these relMSEs, for the ratios' intervals (the reference held fixed).
        # Every renderer resamples the same seeds in each replicate: renderers that share random streams
        # (veach with and without an option) keep their correlation, and independent ones lose nothing.
        if picks is None or picks.shape[1] != len(im):
            picks = np.random.default_rng(0x5EED).integers(0, len(im), size=(BOOTSTRAP_REPS, len(im)))
        boot[name] = bootstrap_rel_mse(im, ref, windows, spent / budget, picks)
        m["mean_radiance"] = float(mean.mean())
        m["mean_vs_reference"] = float(mean.mean() / ref.mean())
        m["block8_relmse_vs_reference"] = block_rel_mse(mean, ref)

    wn = ["whole"] + list(windows)
    rows = []
    for name in names:
        row = [name]
        for t in cost_threads:
            c = cost[f"{name}/{t}t"]
            row += [f"{c['cpu_per_spp'] * 1e3:.1f}", f"{c['wall_per_spp'] * 1e3:.1f}",
                    f"{c['paths_per_cpu_s'] / 1e6:.3f}"]
        t1, t2 = cost_threads[0], cost_threads[-1]
        if t1 != t2:
            row.append(f"{cost[f'{name}/{t1}t']['wall_per_spp'] / cost[f'{name}/{t2}t']['wall_per_spp']:.2f}")
        c = cost[f"{name}/{threads}t"]
        row.append(f"{c['jit_cpu']:.2f}" if "jit_cpu" in c else "-")
        row.append(f"{c['overhead_cpu']:.2f}")
        rows.append(row)
    header = ["renderer"]
    for t in cost_threads:
        header += [f"ms CPU/spp {t}t", f"ms wall/spp {t}t", f"M paths/CPU-s {t}t"]
    if len(cost_threads) > 1:
        header.append(f"wall {cost_threads[0]}t/{cost_threads[-1]}t")
    header += ["JIT CPU-s", "fixed CPU-s"]
    cost_table = table(header, rows)

    clock = "wall-" if wall_clock else "CPU-"
    rows = []
    for name in names:
        m = noise[name]
        rows.append([name, m["spp"], f"{m['cpu_mean']:.2f}", f"{m['wall_mean']:.2f}", f"{m['render_time']:.2f}"]
                    + [fmt(m["relmse"][w]) for w in wn] + [fmt(m["relmse_at_budget"][w]) for w in wn]
                    + [f"{m['mean_vs_reference']:.4f}", fmt(m["block8_relmse_vs_reference"], 3)])
    noise_table = table(["renderer", "spp", "CPU-s", "wall s", f"render {clock}s"]
                        + [f"relMSE {w}" for w in wn] + [f"at {budget:g} {clock}s: {w}" for w in wn]
                        + ["mean / ref", "8x8 relMSE vs ref"], rows)

    ratios = []

    def ratio(label, a, b, target=None):
        if a is None or b is None or b == 0:
            return
        r = {"ratio": label, "value": a / b, "target": target}
        # relMSE ratios of two renderers: a 90 % bootstrap interval over each one's seeds
        if isinstance(a, RelMse) and isinstance(b, RelMse):
            q = np.percentile(boot[a.name][a.window] / boot[b.name][b.window], [5, 95])
            r["interval90"] = [float(q[0]), float(q[1])]
        ratios.append(r)

    class RelMse(float):
        """A renderer's relMSE at the budget in one window, which knows its bootstrap replicates."""

        def __new__(cls, value, name, window):
            x = float.__new__(cls, value)
            x.name, x.window = name, window
            return x

    def rm(n, w):
        if n not in noise or w not in noise[n]["relmse_at_budget"]:
            return None
        return RelMse(noise[n]["relmse_at_budget"][w], n, w)

    def cs(n, t, key):
        return cost[f"{n}/{t}t"][key] if f"{n}/{t}t" in cost else None

    for w in ["whole", "caustic"]:
        if w == "whole" or w in windows:
            ratio(f"veach bdpt / Mitsuba llvm path, relMSE {w}", rm("veach-bdpt", w), rm("mitsuba-llvm", w),
                  "<= 1" if w == "whole" else "<= 2")
            ratio(f"veach path / Mitsuba llvm path, relMSE {w}", rm("veach-path", w), rm("mitsuba-llvm", w),
                  "<= 1" if w == "whole" else None)
    if "ceiling" in windows:
        ratio("veach bdpt / Mitsuba llvm path, relMSE ceiling", rm("veach-bdpt", "ceiling"),
              rm("mitsuba-llvm", "ceiling"))
        ratio("veach bdpt / veach path, relMSE ceiling", rm("veach-bdpt", "ceiling"), rm("veach-path", "ceiling"))
    for i in ["path", "bdpt"]:
        for w in wn:
            ratio(f"veach {i} sobol / independent, relMSE {w}", rm(f"veach-{i}-sobol", w), rm(f"veach-{i}", w))
            ratio(f"veach {i} sobol / Mitsuba llvm path, relMSE {w}", rm(f"veach-{i}-sobol", w),
                  rm("mitsuba-llvm", w))
        for t in cost_threads:
            ratio(f"veach {i} sobol / independent, CPU-s per spp, {t}t", cs(f"veach-{i}-sobol", t, "cpu_per_spp"),
                  cs(f"veach-{i}", t, "cpu_per_spp"))
    for w in wn:
        ratio(f"veach bdpt / bdpt without specular splits, relMSE {w}", rm("veach-bdpt", w),
              rm("veach-bdpt-nosplit", w))
        ratio(f"veach bdpt without specular splits / Mitsuba llvm path, relMSE {w}", rm("veach-bdpt-nosplit", w),
              rm("mitsuba-llvm", w))
    for t in cost_threads:
        ratio(f"veach bdpt / bdpt without specular splits, CPU-s per spp, {t}t", cs("veach-bdpt", t, "cpu_per_spp"),
              cs("veach-bdpt-nosplit", t, "cpu_per_spp"))
    for t in cost_threads:
        ratio(f"veach path / Mitsuba llvm path, camera paths per CPU-s, {t}t",
              cs("veach-path", t, "paths_per_cpu_s"), cs("mitsuba-llvm", t, "paths_per_cpu_s"), ">= 1")
        ratio(f"veach bdpt CPU-s per spp / pbrt-v4 bdpt's {PBRT_BDPT_CPU_PER_SPP}, {t}t",
              cs("veach-bdpt", t, "cpu_per_spp"), PBRT_BDPT_CPU_PER_SPP * scale, "<= 0.29 (0.4 CPU-s/spp)")
        ratio(f"veach bdpt / veach path, CPU-s per spp, {t}t", cs("veach-bdpt", t, "cpu_per_spp"),
              cs("veach-path", t, "cpu_per_spp"), "<= 3")

    # the same ratio from the equal-time renders: every seed's render time (less the fixed overhead) over its
    # spp, on the noise phase's threads; steadier than the two short cost runs
    def noise_cpu_per_spp(n):
        return noise[n]["render_time"] / noise[n]["spp"] if n in noise and not wall_clock else None

    ratio(f"veach bdpt / veach path, CPU-s per spp, equal-time renders ({threads}t, {result['seeds']} seeds)",
          noise_cpu_per_spp("veach-bdpt"), noise_cpu_per_spp("veach-path"), "<= 3")
    for n in names:
        for w in ["whole", "caustic"]:
            if rm(n, w) is not None and w in ANCHOR_MITSUBA_LLVM and w in ["whole"] + list(windows):
                # the anchor is at 10 s on 2 threads (about 20 CPU-s); relMSE goes as 1 / time
                anchor = ANCHOR_MITSUBA_LLVM[w] * (10.0 if wall_clock else 20.0) / budget
                ratio(f"{n} relMSE {w} / issue 8's Mitsuba llvm anchor {ANCHOR_MITSUBA_LLVM[w]} "
                      "(scaled to the budget)", rm(n, w), anchor)
    ratio_table = table(["ratio", "value", "90 % bootstrap interval (seeds)", "target"],
                        [[r["ratio"], f"{r['value']:.3f}",
                          f"{r['interval90'][0]:.3f}-{r['interval90'][1]:.3f}" if "interval90" in r else "",
                          r["target"] or ""] for r in ratios])

    print()
    print(f"Cost (marginal, per spp at {width}x{height}; JIT = first render of a process with an empty kernel "
          f"cache, minus one spp; fixed = process start + load + JIT, at {threads}t):")
    print(cost_table)
    print()
    print(f"Equal time: {budget:g} {clock}s per image on {threads} thread(s); {result['seeds']} seeds each; "
          f"reference = {ref_doc}; 'at {budget:g} {clock}s' = relMSE x render time / budget:")
    print(noise_table)
    print()
    print("Ratios (issue 8's targets; relMSE ratios at exactly the budget):")
    print(ratio_table)
    print(f"\nload average {result['load_before']} before, {result['load_after']} after; "
          f"{result['started_utc'][11:19]}-{result['finished_utc'][11:19]} UTC")

    result["ratios"] = ratios
    result["tables"] = {"cost": cost_table, "noise": noise_table, "ratios": ratio_table}
    path = os.path.join(out_dir, "sidebyside.json")
    with open(path, "w") as f:
        json.dump(result, f, indent=1)
    print(f"wrote {path}; the images of every seed are in {out_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
