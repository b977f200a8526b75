#!/usr/bin/env python3
"""Equal-sample relMSE of two veach binaries on one scene, paired over seeds.

For each binary and each seed 2 .. SEEDS+1 (seed 1 is the references' own), runs
`BINARY compare SCENE --reference REF --integrators path,bdpt --spp SPP --steps 2 --seed S [EXTRA...]`
and prints the mean relMSE ± its standard error over the seeds for every integrator and budget, then the
ratio of the means (second binary / first). The same seeds go to both binaries, so where they share most
of their random decisions the ratio is far more precise than either mean.

Usage: python3 benches/paired_seeds.py BEFORE AFTER SCENE REF SPP SEEDS [EXTRA veach compare flags...]
"""
import json, os, statistics as st, subprocess, sys

if len(sys.argv) < 7:
    sys.exit(__doc__)
binaries = {"before": sys.argv[1], "after": sys.argv[2]}
scene, ref, spp, seeds, extra = sys.argv[3], sys.argv[4], sys.argv[5], int(sys.argv[6]), sys.argv[7:]
res = {}
for name, exe in binaries.items():
    for s in range(2, seeds + 2):
        out = os.path.join("target", "paired-seeds", f"{name}-{s}")
        subprocess.run([exe, "compare", scene, "--reference", ref, "--integrators", "path,bdpt", "--spp", spp,
                        "--steps", "2", "--seed", str(s), "--out", out, "--quiet"] + extra,
                       check=True, capture_output=True)
        rep = json.load(open(os.path.join(out, "report.json")))
        for r in rep["integrators"]:
            for step in r["steps"]:
                res.setdefault((name, r["integrator"], step["spp"]), []).append(step["rel_mse"])
for (name, i, n), xs in sorted(res.items()):
    print(f"{name:6s} {i:4s} {n:4d} spp: relMSE {st.mean(xs):.4e} ± {st.stdev(xs) / len(xs) ** 0.5:.1e}"
          f"  ({len(xs)} seeds)")
for i in ["path", "bdpt"]:
    for n in sorted({k[2] for k in res if k[1] == i}):
        a, b = res[("after", i, n)], res[("before", i, n)]
        print(f"ratio after/before {i} {n} spp: {st.mean(a) / st.mean(b):.3f}")
