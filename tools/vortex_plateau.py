#!/usr/bin/env python3
"""The lattice figures of one or more vortex runs, as issue 33 reads them: means over the plateau
(rows with t >= 0.75 t_end) of metrics.csv and vortices.csv, and validation.json's rigid rotation.

usage: python3 tools/vortex_plateau.py [--from T] RUN_DIR [RUN_DIR ...]   (one line per run,
`|`-separated; --from T takes the rows with t >= T instead, for a branch whose tables begin with
its source's, and the half before T as the middle)
"""
import collections
import csv
import json
import os
import sys


def mean(rows, k):
    v = [float(r[k]) for r in rows if r.get(k) not in (None, "", "nan")]
    return sum(v) / len(v) if v else float("nan")


def figures(d, start=None):
    m = list(csv.DictReader(open(os.path.join(d, "metrics.csv"))))
    t_end = float(m[-1]["time"])
    t0 = 0.75 * t_end if start is None else start
    t_mid = 0.5 * t_end if start is None else t0 - (t_end - t0)
    q = [r for r in m if float(r["time"]) >= t0]
    mid = [r for r in m if t_mid <= float(r["time"]) < t0]
    out = collections.OrderedDict()
    out["t_end"] = t_end
    nf = mean(q, "feynman_target")
    out["N_F"] = nf
    out["plateau"] = mean(q, "n_vortices")
    out["plateau/N_F"] = out["plateau"] / nf
    out["clusters"] = mean(q, "n_clusters")
    for k in ("psi6", "psi6_random", "psi6_equilibrium", "lattice_defects", "stokes_ratio",
              "vortex_noise", "births", "deaths", "mergers", "splits"):
        out[k] = mean(q, k)
    out["noise_mid"] = mean(mid, "vortex_noise")
    v = list(csv.DictReader(open(os.path.join(d, "vortices.csv"))))
    g = [float(r["gamma_over_kappa"]) for r in v if float(r["time"]) >= t0 and r["vortex"] == "1"]
    if g:
        bins = collections.Counter(int(x / 0.05) for x in g)
        out["gamma_mode"] = bins.most_common(1)[0][0] * 0.05
        out["gamma>=2"] = sum(x >= 2 for x in g) / len(g)
        out["gamma_median"] = sorted(g)[len(g) // 2]
    # how many of them sit within half a triangular spacing of the wall (the point-vortex
    # equilibrium of N_F vortices keeps its outer ring 0.9 R out: SPEC §4's test)
    sc = {}
    try:
        import tomllib
        sc = tomllib.load(open(os.path.join(d, "scene.toml"), "rb"))
    except (OSError, ValueError, ImportError):
        pass
    cyl = sc.get("cylinder", {})
    R = 0.5 * cyl.get("diameter", 0.2)
    kappa, om = sc.get("helium", {}).get("kappa", 1e-3), cyl.get("omega", 5.0)
    b = (kappa / (3 ** 0.5 * om)) ** 0.5
    rs = [(float(r["x"]) ** 2 + float(r["y"]) ** 2) ** 0.5 for r in v
          if float(r["time"]) >= t0 and r["vortex"] == "1"]
    if rs:
        out["at_wall"] = sum(x > R - 0.5 * b for x in rs) / len(rs)
    # how many plateau vortices were vortices of the same id one row before
    by = collections.defaultdict(set)
    for r in v:
        if r["vortex"] == "1":
            by[r["time"]].add(r["id"])
    times = sorted(by, key=float)
    kept = tot = 0
    for a, b in zip(times, times[1:]):
        if float(b) >= t0:
            tot += len(by[b])
            kept += len(by[b] & by[a])
    if tot:
        out["id_kept_per_row"] = kept / tot
    born, seen = [], set()
    for r in v:
        if r.get("gamma_at_birth") and r["id"] not in seen:
            seen.add(r["id"])
            born.append(float(r["gamma_at_birth"]))
    if born:
        out["born_median"] = sorted(born)[len(born) // 2]
        out["born<1.15"] = sum(x < 1.15 for x in born) / len(born)
    try:
        val = json.load(open(os.path.join(d, "validation.json")))
        for k in ("omega_fit_superfluid_rel_error", "omega_fit_normal_rel_error"):
            if k in val:
                out[k.replace("omega_fit_", "rot_").replace("_rel_error", "")] = val[k]
    except (OSError, ValueError):
        pass
    return out


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    args, start = sys.argv[1:], None
    if args[:1] == ["--from"]:
        if len(args) < 3:
            sys.exit(__doc__)
        start, args = float(args[1]), args[2:]
    for d in args:
        f = figures(d, start)
        print(d, "| " + " | ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in f.items()))
