#!/usr/bin/env python3
"""Shapes of the normal-fluid groups in he4sph checkpoints: how many groups, how large, how round.

Reads the newest checkpoint of each run directory (tools/he4sph_checkpoint.py), links normal
particles closer than LINK·dp (default 1.5, the clustering measure's link) and prints, for the
groups of at least MIN particles (default 10): their number, mean size, the three largest, the
median aspect ratio √(λmax/λmin) of their position covariance (1 for a round group), the share of
groups with aspect below 1.5, and the share of normal particles they hold. Needs numpy.

    python3 tools/cluster_shapes.py RUN... [--dp DP] [--link 1.5] [--min 10]
"""
import argparse

import numpy as np

import he4sph_checkpoint


def groups(px, py, link):
    n = len(px)
    d2 = (px[:, None] - px[None, :]) ** 2 + (py[:, None] - py[None, :]) ** 2
    adj = d2 < link * link
    label = -np.ones(n, int)
    g = 0
    for i in range(n):
        if label[i] >= 0:
            continue
        stack = [i]
        label[i] = g
        while stack:
            k = stack.pop()
            for j in np.nonzero(adj[k] & (label < 0))[0]:
                label[j] = g
                stack.append(j)
        g += 1
    return label, g


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--dp", type=float, default=0.2 / 80, help="particle spacing (cm); default: the small scene's")
    ap.add_argument("--link", type=float, default=1.5)
    ap.add_argument("--min", type=int, default=10)
    a = ap.parse_args()
    for run in a.runs:
        h, kind, x, y = he4sph_checkpoint.read(he4sph_checkpoint.newest(run))
        sel = kind == 0
        px, py = x[sel], y[sel]
        label, g = groups(px, py, a.link * a.dp)
        sizes = np.bincount(label, minlength=g)
        big = [k for k in range(g) if sizes[k] >= a.min]
        aspect = []
        for k in big:
            m = label == k
            c = np.cov(np.vstack([px[m] - px[m].mean(), py[m] - py[m].mean()]))
            ev = np.linalg.eigvalsh(c)
            aspect.append(np.sqrt(ev[1] / max(ev[0], 1e-300)))
        aspect = np.array(aspect)
        largest = ", ".join(str(int(s)) for s in sorted(sizes)[-3:])
        print(
            f"{run} (t = {h['time']:.2f} s): {len(big)} groups of >= {a.min}, "
            f"mean size {sizes[big].mean() if big else 0:.1f}, largest {largest}, "
            f"median aspect {np.median(aspect) if len(aspect) else float('nan'):.2f}, "
            f"aspect < 1.5: {np.mean(aspect < 1.5) if len(aspect) else 0:.0%}, "
            f"normal particles in them: {sizes[big].sum() / len(px):.0%}"
        )


if __name__ == "__main__":
    main()
