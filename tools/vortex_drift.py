#!/usr/bin/env python3
"""How the vortices' V, own motion and left-over force depart from rigid rotation, in time bins of
a vortex run's vortices.csv (vortices only, Γ ≥ qκ): the rms of V − Ω×r (V: the mean superfluid
velocity around the cluster, which its Magnus force takes), of the members' motion − Ω×r, and of
|F_Magnus + F_interaction| / (ρs qκ), the drift that `vortex.mobility = 1` gives (cm/s). Ω is the
row's `vortex_rotation` from metrics.csv; ρs and qκ from the run's manifest.

usage: python3 tools/vortex_drift.py RUN_DIR [--from T] [--bin S]   (defaults: all rows, 0.25 s)
"""
import collections
import csv
import json
import math
import os
import sys


def main(argv):
    if not argv or argv[0].startswith("-"):
        sys.exit(__doc__)
    run, t0, width = argv[0], float("-inf"), 0.25
    args = argv[1:]
    while args:
        k, v = args[0], args[1]
        if k == "--from":
            t0 = float(v)
        elif k == "--bin":
            width = float(v)
        else:
            sys.exit(f"unknown option {k}\n{__doc__}")
        args = args[2:]
    man = json.load(open(os.path.join(run, "manifest.json")))
    scene = man["scene"]
    cyl = scene["cylinder"]
    helium = cyl["helium"]
    rho_s = helium["density"] * helium["rho_s_fraction"]
    qk = scene["vortex"]["q"] * cyl["kappa"]
    omega = {}
    for r in csv.DictReader(open(os.path.join(run, "metrics.csv"))):
        if r.get("vortex_rotation") not in (None, "", "nan"):
            omega[r["step"]] = float(r["vortex_rotation"])
    bins = collections.defaultdict(lambda: [0, 0.0, 0.0, 0.0])
    for r in csv.DictReader(open(os.path.join(run, "vortices.csv"))):
        t = float(r["time"])
        if r["vortex"] != "1" or t < t0 or r["step"] not in omega:
            continue
        w = omega[r["step"]]
        x, y = float(r["x"]), float(r["y"])
        dv = (float(r["vx"]) + w * y, float(r["vy"]) - w * x)
        dm = (float(r["motion_x"]) + w * y, float(r["motion_y"]) - w * x)
        f = (
            float(r["magnus_x"]) + float(r["interaction_x"]),
            float(r["magnus_y"]) + float(r["interaction_y"]),
        )
        b = bins[math.floor(t / width + 1e-9) * width]
        b[0] += 1
        b[1] += dv[0] ** 2 + dv[1] ** 2
        b[2] += dm[0] ** 2 + dm[1] ** 2
        b[3] += (f[0] ** 2 + f[1] ** 2) / (rho_s * qk) ** 2
    print("t (s) | rows | rms V - Ωr | rms motion - Ωr | rms |F_M + F_I| / (ρs qκ)   (cm/s)")
    for k in sorted(bins):
        n, a, m, u = bins[k]
        print(f"{k:.2f} | {n} | {math.sqrt(a / n):.4f} | {math.sqrt(m / n):.4f} | {math.sqrt(u / n):.4f}")


if __name__ == "__main__":
    main(sys.argv[1:])
