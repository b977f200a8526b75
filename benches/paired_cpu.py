#!/usr/bin/env python3
"""CPU time of two veach renders side by side, in alternated rounds (benches/README.md, session 9).

Each round renders SCENE with binary A (options --a-args) and binary B (--b-args), in an order that flips
every round, on one thread; prints the mean CPU (user + sys) of each and the mean ± standard error of the
per-round ratio B / A. Only ratios measured this way, in one run, mean anything on a shared, noisy host.

    python3 benches/paired_cpu.py SCENE INTEGRATOR SPP ROUNDS BIN_A BIN_B [--a-args ...] [--b-args ...]
        [--resolution 256]
"""
import argparse
import os
import resource
import shlex
import statistics
import subprocess

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", help="a scene of scenes/ without .json, e.g. cornell-caustic")
    ap.add_argument("integrator")
    ap.add_argument("spp", type=int)
    ap.add_argument("rounds", type=int)
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--a-args", default="")
    ap.add_argument("--b-args", default="")
    ap.add_argument("--resolution", type=int, default=256)
    args = ap.parse_args()
    out = f"/tmp/paired-cpu-{os.getpid()}.exr"

    def run(binary, extra):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run([binary, "render", os.path.join(REPO, "scenes", args.scene + ".json"), "--integrator",
                        args.integrator, "--spp", str(args.spp), "--threads", "1", "-q", "--resolution",
                        f"{args.resolution}x{args.resolution}", "-o", out] + shlex.split(extra),
                       check=True, capture_output=True)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)

    if args.rounds % 2:
        args.rounds += 1
        print(f"(an even number of rounds, so that each binary goes first as often: {args.rounds})")
    # a warm-up render of each (page cache, CPU frequency), not counted
    run(args.a, args.a_args)
    run(args.b, args.b_args)
    ta, tb, ratios = [], [], []
    for i in range(args.rounds):
        if i % 2 == 0:
            a = run(args.a, args.a_args)
            b = run(args.b, args.b_args)
        else:
            b = run(args.b, args.b_args)
            a = run(args.a, args.a_args)
        ta.append(a)
        tb.append(b)
        ratios.append(b / a)
    se = statistics.stdev(ratios) / len(ratios) ** 0.5 if len(ratios) > 1 else 0.0
    print(f"{args.scene} {args.integrator} {args.spp} spp {args.resolution}², 1 thread, {args.rounds} rounds: "
          f"A {statistics.mean(ta):.3f} s, B {statistics.mean(tb):.3f} s CPU; B / A paired "
          f"{statistics.mean(ratios):.4f} ± {se:.4f}")
    for p in (out, out[:-4] + ".png"):
        if os.path.exists(p):
            os.remove(p)


if __name__ == "__main__":
    main()
