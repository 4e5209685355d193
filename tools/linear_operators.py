#!/usr/bin/env python3
"""Largest eigenvalues of the two velocity-linear operators of he4sph (SPEC s3), behind the time
step's bounds in src/sph/params.rs (SolverParams::linear_bound) and BENCHMARKS.md "The time
step's linear terms": run `python3 tools/linear_operators.py` (numpy, scipy; a few minutes).
the normal fluid's Morris viscosity with species volumes (forces.rs, Viscosity::Species) and the
two-way mutual friction (pressure.rs + forces.rs + terms/mutual_friction_tsuzuki2021.rs).

Periodic square lattice n x n, spacing dp = 1, h = 1.2 dp, cubic spline (kernel.rs),
species_density = "equal" (all masses m = rho0 dp^2, rho_i = m sum_j W_ij over all particles,
self included). Optional random displacement `jitter` (fraction of dp) of the lattice sites.
"""
import sys
import numpy as np
from scipy.linalg import eigh, eigvals

DP, HOD = 1.0, 1.2
H = HOD * DP
SIGMA = 10.0 / (7.0 * np.pi * H * H)
EPS = 0.01 * H * H
RHO0 = 1.0
M = RHO0 * DP * DP


def w(r):
    q = r / H
    a = np.maximum(2.0 - q, 0.0)
    b = np.maximum(1.0 - q, 0.0)
    return SIGMA * 0.25 * (a ** 3 - 4.0 * b ** 3)


def grad_factor(r):
    """(dW/dr)/r, 0 at r = 0 (kernel.rs grad_factor)."""
    q = r / H
    a = np.maximum(2.0 - q, 0.0)
    b = np.maximum(1.0 - q, 0.0)
    num = 12.0 * b * b - 3.0 * a * a
    return SIGMA * 0.25 / (H * H) * num / np.maximum(q, 1e-12)


def lattice(n, jitter=0.0, rng=None):
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    x = (i.ravel() + 0.5) * DP
    y = (j.ravel() + 0.5) * DP
    if jitter > 0:
        x = x + rng.uniform(-jitter, jitter, x.size) * DP
        y = y + rng.uniform(-jitter, jitter, y.size) * DP
    return x, y


def distances(x, y, n):
    L = n * DP
    dx = x[:, None] - x[None, :]
    dy = y[:, None] - y[None, :]
    dx -= L * np.round(dx / L)
    dy -= L * np.round(dy / L)
    return np.sqrt(dx * dx + dy * dy)


def density(R):
    return M * w(R).sum(axis=1)  # self term included (r = 0 gives W(0))


def viscosity_matrix(R, rho, normal, share, all_pairs=False):
    """-L with a = nu * L v over the normal particles (nu = 1).

    forces.rs, Viscosity::Species, normal i, normal neighbour j:
      es = nu*(rho_hat_i + rho_hat_j), rho_hat = rho*share,
      a_i += m_j * es/(rho_hat_i rho_hat_j) * f * r2/(r2+eps) * (v_i - v_j)
    (superfluid neighbours: es = 0).  AllPairs (one fluid): es = 2 rho0 nu, rho_i rho_j, all j.
    """
    F = grad_factor(R) * R * R / (R * R + EPS)  # <= 0, zero on the diagonal
    if all_pairs:
        idx = np.arange(R.shape[0])
        C = M * 2.0 * RHO0 / np.outer(rho, rho) * F[np.ix_(idx, idx)]
    else:
        idx = np.flatnonzero(normal)
        rh = rho[idx] * share
        C = M * (rh[:, None] + rh[None, :]) / np.outer(rh, rh) * F[np.ix_(idx, idx)]
    # a_i = sum_j C_ij (v_i - v_j) = (L v)_i, L = diag(rowsum C) - C;  -L = diag(-rowsum) + C
    # L = diag(sum C) - C (C <= 0, so L is negative semi-definite); return -L
    Lm = np.diag(C.sum(axis=1)) - C
    return -Lm, idx


def friction_matrix(R, normal):
    """-A with a = r * A v over all particles (x component), r = (2/3) alpha kappa L = CL/rho_s.

    pressure.rs / mutual_friction_superfluid: superfluid i, normal neighbours k (W_ik > 0):
      S_i = sum_k W_ik, Fs(i)/rho_s = r * sum_k W_ik (v_i - v_k)/S_i, a_i = -Fs(i)/rho_s,
      share g_i = m_i Fs(i)/(rho_s S_i).
    forces.rs: normal j: a_j += sum_{i superfluid} g_i W_ij / m_j.
    """
    N = R.shape[0]
    Wm = w(R)
    np.fill_diagonal(Wm, 0.0)
    sf = ~normal
    A = np.zeros((N, N))
    for i in np.flatnonzero(sf):
        wk = Wm[i] * normal
        S = wk.sum()
        if S <= 0:
            continue
        # D_i = v_i - sum_k (W_ik/S) v_k  as a row vector
        d = -wk / S
        d[i] += 1.0
        A[i] -= d  # a_i = -r D_i
        # reaction on each normal j: + (m_i/m_j) (W_ij/S) D_i  (equal masses)
        A += np.outer(wk / S, d)
    return -A


def disc_mask(x, y, n, count):
    c = 0.5 * n * DP
    d = np.hypot(x - c, y - c)
    order = np.argsort(d, kind="stable")
    m = np.zeros(x.size, bool)
    m[order[:count]] = True
    return m


def lam_visc(R, rho, normal, share, all_pairs=False):
    K, idx = viscosity_matrix(R, rho, normal, share, all_pairs)
    if K.shape[0] == 0:
        return 0.0, None
    ev, vec = eigh(K)
    return ev[-1], (idx, vec[:, -1])


def main():
    n = 40
    seeds = range(6)
    out = []
    pr = lambda *a: (print(*a), out.append(" ".join(str(s) for s in a)))
    for jitter in (0.0, 0.1):
        pr(f"\n## jitter = {jitter} dp")
        rng0 = np.random.default_rng(100)
        x, y = lattice(n, jitter, rng0)
        R = distances(x, y, n)
        rho = density(R)
        pr(f"rho/rho0: mean {rho.mean():.5f} min {rho.min():.5f} max {rho.max():.5f}")
        # one fluid (AllPairs)
        lam1, _ = lam_visc(R, rho, np.ones(x.size, bool), 1.0, all_pairs=True)
        pr(f"VISC one-fluid (AllPairs): lam = {lam1:.3f} nu/dp^2 = {lam1*H*H:.3f} nu/h^2")
        for xn in (0.05, 0.166, 0.3, 0.5, 1.0):
            lams = []
            for s in seeds:
                rng = np.random.default_rng(s)
                normal = rng.random(x.size) < xn
                lam, _ = lam_visc(R, rho, normal, xn)
                lams.append(lam)
                if xn == 1.0:
                    break
            lams = np.array(lams) * H * H
            pr(f"VISC random mix x_n={xn}: lam/(nu/h^2) mean {lams.mean():.2f} max {lams.max():.2f}"
               f"  (nu/dp^2: mean {lams.mean()/HOD**2:.2f} max {lams.max()/HOD**2:.2f});"
               f" x_n*lam = {xn*lams.mean():.2f}")
        for xn in (0.05, 0.166, 0.3):
            for cnt in (20, 50):
                normal = disc_mask(x, y, n, cnt)
                lam, _ = lam_visc(R, rho, normal, xn)
                pr(f"VISC disc of {cnt} normal, share={xn}: lam = {lam*H*H:.2f} nu/h^2"
                   f" ({lam:.2f} nu/dp^2); x_n*lam = {xn*lam*H*H:.2f}")
        # mutual friction
        for xn in (0.05, 0.166, 0.3):
            mus, ims = [], []
            for s in seeds[:3]:
                rng = np.random.default_rng(s)
                normal = rng.random(x.size) < xn
                K = friction_matrix(R, normal)
                ev = eigvals(K)
                mus.append(np.max(np.abs(ev)))
                ims.append(np.max(np.abs(ev.imag)))
                # symmetric check: K = B^T B with equal masses
                asym = np.abs(K - K.T).max()
            mus = np.array(mus)
            pr(f"FRIC random mix x_n={xn}: |mu|max/r mean {mus.mean():.2f} max {mus.max():.2f};"
               f" max |Im| {max(ims):.1e}; min Re {np.min(ev.real):.1e}; |K-K^T|max {asym:.1e}")
        for cnt in (1, 2, 3, 20):
            normal = disc_mask(x, y, n, cnt)
            K = friction_matrix(R, normal)
            ev = eigvals(K)
            nb = int(((R[normal][:, ~normal] < 2 * H) & (R[normal][:, ~normal] > 0)).sum(axis=1).max())
            pr(f"FRIC cluster of {cnt} normal: |mu|max = {np.max(np.abs(ev)):.2f} r;"
               f" max |Im| {np.max(np.abs(ev.imag)):.1e}; superfluid nbrs of one normal {nb}")
        # all-superfluid but one normal particle: analytic 1 + N_s


if __name__ == "__main__":
    main()
