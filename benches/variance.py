#!/usr/bin/env python3
"""Variance benchmark: path vs bdpt at equal time on every gallery scene, against the committed references.

Runs `veach compare` for each scene in references/manifest.json and writes the results table into
benches/README.md between the markers <!-- variance:begin --> and <!-- variance:end -->, so the table is
always produced by the command, never typed in.

Usage (from the repository root): python3 benches/variance.py [--time SECONDS] [--integrators path,bdpt]
[--sampler independent|sobol] (passed to `veach compare`; named in the table's stamp)
"""
import argparse, datetime, json, os, platform, re, subprocess, sys

ap = argparse.ArgumentParser()
ap.add_argument("--time", type=float, default=10.0, help="seconds per integrator and scene")
ap.add_argument("--integrators", default="path,bdpt")
ap.add_argument("--sampler", default="independent", choices=["independent", "sobol"],
                help="veach's --sampler for every render")
ap.add_argument("--out", default="target/variance")
ap.add_argument("--readme", default="benches/README.md")
args = ap.parse_args()

subprocess.run(["cargo", "build", "--release", "--quiet"], check=True)
veach = os.path.join("target", "release", "veach")
manifest = json.load(open("references/manifest.json"))
rows = []
for ref in manifest["references"]:
    scene = ref["scene"]
    name = os.path.splitext(os.path.basename(scene))[0]
    out = os.path.join(args.out, name)
    cmd = [veach, "compare", scene, "--reference", os.path.join("references", ref["file"]),
           "--integrators", args.integrators, "--time", str(args.time), "--steps", "4", "--out", out, "--quiet",
           "--sampler", args.sampler]
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)
    rep = json.load(open(os.path.join(out, "report.json")))
    by = {r["integrator"]: r for r in rep["integrators"]}
    def last(i):
        return by[i]["steps"][-1] if i in by else None
    p, b = last("path"), last("bdpt")
    rows.append((name, "%dx%d" % tuple(rep["resolution"]), p, b,
                 by.get("bdpt", {}).get("efficiency_ratio_to_path")))

lines = ["| scene | resolution | path relMSE (spp) | bdpt relMSE (spp) | bdpt / path efficiency |",
         "|---|---|---|---|---|"]
for name, res, p, b, ratio in rows:
    fmt = lambda s: "%.3e (%d)" % (s["rel_mse"], s["spp"]) if s else "-"
    lines.append("| %s | %s | %s | %s | %s |" % (name, res, fmt(p), fmt(b), "%.2fx" % ratio if ratio else "-"))
stamp = "Measured %s on %s (%d cores), %.0f s per integrator, %s sampler, command: `python3 benches/variance.py --time %g%s`." % (
    datetime.date.today().isoformat(), platform.machine(), os.cpu_count() or 0, args.time, args.sampler, args.time,
    "" if args.sampler == "independent" else " --sampler " + args.sampler)
table = "\n".join([stamp, ""] + lines)
print(table)
text = open(args.readme).read() if os.path.exists(args.readme) else ""
block = "<!-- variance:begin -->\n" + table + "\n<!-- variance:end -->"
if "<!-- variance:begin -->" in text:
    text = re.sub(r"<!-- variance:begin -->.*?<!-- variance:end -->", lambda m: block, text, flags=re.S)
else:
    text += "\n## Variance benchmark: path vs bdpt at equal time\n\n" + block + "\n"
open(args.readme, "w").write(text)
