#!/usr/bin/env python3
"""veach's BVH beside Embree 3 on the same mesh and the same rays, on this machine, in one run (issue 8; not CI).

1. Builds benches/bvh.rs (`cargo bench --bench bvh --no-run`) and runs its dump mode (`VEACH_BVH_DUMP`) into
   target/embree/dump: the 998,000-triangle mesh as given to `Accel::new` and the camera, incoherent and
   occlusion ray sets, plus veach's checksums (hit count, sum of hit distances, blocked count).
2. Runs benches/embree/setup.sh (Debian's Embree 3.13.5 unpacked into target/embree, the C driver built).
3. Rounds: per round, veach's driver mode (`VEACH_BVH_DRIVER`, the calling thread, no rayon;
   RAYON_NUM_THREADS=1) and the Embree driver in each configuration (`--embree`, default: build quality medium
   with the best ISA Embree selects, medium capped at AVX2, high, and medium with RTC_SCENE_FLAG_ROBUST, which
   like veach's watertight test lets no ray through an edge), one process after the other, the order
   rotating each round. Each process traces every set `--repeat` times and prints M rays per CPU-second of
   the calling thread (CLOCK_THREAD_CPUTIME_ID) per pass; a process's figure is its best pass (least
   disturbed by the other work on a shared machine).
4. Prints, per ray set: veach's and each Embree configuration's median M rays/CPU-s over rounds (and their
   min-max), the ratio veach / Embree (the min and median over rounds of the per-round ratio), and the
   checksums of both (hit counts must agree within a handful of rays, distance sums within ~1e-5 relative).

Ray sets: camera, incoherent (closest hit, rtcIntersect1), occlusion (any hit, rtcOccluded1), and
occlusion-closest (closest hit on the occlusion rays).

    python3 benches/embree/compare.py                       # 5 rounds x 5 passes: ~2 min on an idle machine
    python3 benches/embree/compare.py --rounds 3 --repeat 3 --embree medium,medium:avx2
    python3 benches/embree/compare.py --json /tmp/embree.json

An Embree configuration is QUALITY[:ISA][:robust] (QUALITY medium or high; ISA as Embree's `isa=` option:
avx2, avx512, sse4.2, ...).
"""
import argparse
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import time

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
DUMP = os.path.join(REPO, "target", "embree", "dump")
SETS = ["camera", "incoherent", "occlusion", "occlusion-closest"]
LINE = re.compile(r"^([a-z-]+): ([0-9.]+) M rays/CPU-s \((\d+) rays; (.*)\)$")


def bench_binary():
    """Builds the bvh bench and returns the path of its executable."""
    out = subprocess.run(
        ["cargo", "bench", "--bench", "bvh", "--no-run"],
        cwd=REPO, check=True, capture_output=True, text=True,
    ).stderr
    m = re.search(r"Executable benches/bvh\.rs \(([^)]+)\)", out)
    if not m:
        sys.exit("compare.py: no bvh executable in cargo's output:\n" + out)
    return os.path.join(REPO, m.group(1))


def parse(out):
    """{set: (best M rays/CPU-s, [every pass], checksum)} and the other lines of a driver's output."""
    runs, other = {}, []
    for line in out.splitlines():
        m = LINE.match(line.strip())
        if not m:
            other.append(line)
            continue
        kind, mrays, check = m.group(1), float(m.group(2)), m.group(4)
        passes = runs.setdefault(kind, ([], check))[0]
        passes.append(mrays)
        if runs[kind][1] != check:
            sys.exit(f"compare.py: {kind}: the checksum changed between passes ({runs[kind][1]} / {check})")
    return {k: (max(p), p, c) for k, (p, c) in runs.items()}, other


def run(cmd, env=None):
    t0 = time.time()
    p = subprocess.run(cmd, cwd=REPO, env=env, check=True, capture_output=True, text=True)
    return p.stdout, time.time() - t0


def checksum_values(check):
    """(hits or blocked count, sum of distances or None) of a driver's checksum text."""
    m = re.match(r"(\d+) hits, sum t ([0-9.]+)", check)
    if m:
        return int(m.group(1)), float(m.group(2))
    m = re.match(r"(\d+) blocked", check)
    return (int(m.group(1)), None) if m else (None, None)


def build_cpu(header):
    """The build's CPU seconds in a driver's header lines (veach `build: W s (C CPU-s)`, Embree `build W s
    (C CPU-s, ...`)."""
    for line in header:
        m = re.search(r"build:? [0-9.]+ s \(([0-9.]+) CPU-s", line)
        if m:
            return float(m.group(1))
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--repeat", type=int, default=5, help="passes over each ray set per process")
    ap.add_argument("--embree", default="medium,medium:avx2,high,medium:robust",
                    help="comma-separated Embree configurations QUALITY[:ISA][:robust]")
    ap.add_argument("--sets", default=",".join(SETS))
    ap.add_argument("--json", help="also write every figure to this file")
    args = ap.parse_args()
    sets = args.sets.split(",")

    binary = bench_binary()
    if not os.path.exists(os.path.join(DUMP, "checksums.txt")) or os.path.getmtime(
        os.path.join(DUMP, "checksums.txt")
    ) < os.path.getmtime(binary):
        out, _ = run([binary], env=dict(os.environ, VEACH_BVH_DUMP=DUMP))
        print(out.strip())
    setup = subprocess.run(["bash", os.path.join(REPO, "benches", "embree", "setup.sh")],
                           cwd=REPO, check=True, capture_output=True, text=True).stdout
    driver = setup.strip().splitlines()[-1]
    isa_lines = [l.strip() for l in setup.splitlines() if l.strip().startswith(("ISA", "Targets"))]
    with open(os.path.join(DUMP, "checksums.txt")) as f:
        dumped = f.read()

    configs = []
    for c in args.embree.split(","):
        parts = c.split(":")
        cmd = [driver, DUMP, "--sets", ",".join(sets), "--repeat", str(args.repeat), "--quality", parts[0]]
        for p in parts[1:]:
            cmd += ["--robust"] if p == "robust" else ["--isa", p]
        configs.append((f"embree {c}", cmd))
    veach_env = dict(os.environ, VEACH_BVH_DRIVER=",".join(sets), VEACH_BVH_REPEAT=str(args.repeat),
                     RAYON_NUM_THREADS="1")
    runners = [("veach", [binary], veach_env)] + [(n, cmd, None) for n, cmd in configs]

    results = {name: [] for name, _, _ in runners}  # name -> [per round {set: (best, passes, check)}]
    headers = {name: [] for name, _, _ in runners}
    t_start = time.time()
    for r in range(args.rounds):
        order = runners[r % len(runners):] + runners[:r % len(runners)]
        for name, cmd, env in order:
            out, wall = run(cmd, env)
            figures, other = parse(out)
            results[name].append(figures)
            headers[name].append([l for l in other if l.strip() and "Gnuplot" not in l])
            print(f"round {r + 1} {name} ({wall:.1f} s): "
                  + ", ".join(f"{k} {v[0]:.3f}" for k, v in figures.items()), flush=True)
    elapsed = time.time() - t_start
    started = time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime(t_start))

    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True,
                            text=True).stdout.strip()
    print()
    print(f"{started}, commit {commit}, {platform.node()}, "
          f"{args.rounds} rounds x {args.repeat} passes, {elapsed:.0f} s, load average "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    print("veach: " + "; ".join(headers["veach"][0]))
    for name, _ in configs:
        print(f"{name}: " + "; ".join(headers[name][0]))
    # Embree's verbose lines: the CPU's ISA, then the targets compiled in; with no `isa=` it selects the best
    supported = [l for l in isa_lines if l.startswith("Targets")][:1]
    best = supported[0].split()[-1] if supported else "?"
    print(f"Embree selects {best} by default (its verbose output: {'; '.join(isa_lines[:2])})")
    print("M rays per CPU-second: median over rounds of each process's best pass (min-max over rounds);")
    print("veach/Embree: min and median over rounds of the per-round ratio")
    print()
    print("| ray set | veach M rays/CPU-s | Embree config | Embree M rays/CPU-s | veach/Embree min | median "
          "| checksums veach - Embree |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    table = {}
    for s in sets:
        v = [rd[s][0] for rd in results["veach"]]
        vcheck = results["veach"][0][s][2]
        for name, _ in configs:
            e = [rd[s][0] for rd in results[name]]
            ratios = [a / b for a, b in zip(v, e)]
            echeck = results[name][0][s][2]
            vc, et = checksum_values(vcheck), checksum_values(echeck)
            agree = f"{vc[0] - et[0]:+d} rays"
            if vc[1] is not None:
                agree += f", sums {(vc[1] - et[1]) / et[1]:+.1e} rel."
            print(f"| {s} | {statistics.median(v):.3f} ({min(v):.3f}-{max(v):.3f}) | {name[7:]} | "
                  f"{statistics.median(e):.3f} ({min(e):.3f}-{max(e):.3f}) | {min(ratios):.2f} | "
                  f"{statistics.median(ratios):.2f} | {agree} |")
            table.setdefault(s, {})[name] = {
                "veach": v, "embree": e, "ratios": ratios, "veach_check": vcheck, "embree_check": echeck,
            }
    builds = {name: [build_cpu(h) for h in headers[name]] for name in results}
    v = builds["veach"]
    for name, _ in configs:
        e = builds[name]
        if None in v or None in e:
            continue
        ratios = [b / a for a, b in zip(v, e)]
        print(f"| build, CPU-s (ratio: Embree / veach CPU-s) | "
              f"{statistics.median(v):.3f} ({min(v):.3f}-{max(v):.3f}) | {name[7:]} | {statistics.median(e):.3f} ({min(e):.3f}-{max(e):.3f}) | {min(ratios):.2f} | "
              f"{statistics.median(ratios):.2f} | |")
        table.setdefault("build", {})[name] = {"veach": v, "embree": e, "ratios": ratios}
    print()
    print("checksums:")
    for s in sets:
        print(f"  {s}: veach {results['veach'][0][s][2]}; "
              + "; ".join(f"{name[7:]} {results[name][0][s][2]}" for name, _ in configs))
    print("checksums.txt of the dump (veach, all rays):")
    print(dumped.strip())
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"commit": commit, "rounds": args.rounds, "repeat": args.repeat, "table": table,
                       "headers": headers, "embree_isa": isa_lines, "results": results}, f, indent=1)


if __name__ == "__main__":
    main()
