"""Palette separation kernel: ink coverages per colour under the subtractive filter model.

For a linear target colour t (3,) and ink absorptions c_k (K, 3), the coverages a in
[0, 1]^K minimise

    0.5 * sum_ch w_ch (prod_k (1 - a_k c_k,ch) - t_ch)^2 + 0.5 * cost * sum_k a_k,

w_ch = ((t_ch + 0.01) / 1.01)^(-4/3): an error of the reflectance is seen in proportion to
Y^(-2/3) (CIE L*), so dark colours are matched as closely as light ones and the ink cost
trades dots against a perceived error.

* **Start**: with log(1 - a c) taken as c log(1 - a) (exact for inks that absorb a
  channel fully or not at all), -log R = c^T u with u = -log(1 - a) >= 0, a non-negative
  least squares problem with the same small matrix for every colour, solved by
  accelerated projected gradient (FISTA). Without it the solver starts near the trap where
  black covers a saturated colour and the inks under it no longer matter.
* **Refinement**: projected Levenberg-Marquardt (damping scaled by the diagonal); a step
  is kept only where it lowers the objective, the damping grows where it did not. Plain
  Gauss-Newton diverges when the inks are dependent (more than three, or cyan, magenta and
  yellow with black): J^T W J is singular along the ink mixtures that give one colour.

* **Sensitivity**: da/dt = (J W J^T)^-1 J W over the inks strictly inside [0, 1] (the
  others held), so a table of colours solved on a grid can be corrected to first order
  to the exact colour of each pixel.

Every colour is solved on its own (``prange``), so results do not depend on the thread count.
"""
import numpy as np
from numba import prange

from ._jit import jit, pjit

START_ITERATIONS = 150


@jit
def _objective(a, absorb, target, wt, cost, R):
    """Fills R (3,) with the reflectance of coverages a; returns the objective."""
    k = a.shape[0]
    f = 0.0
    for ch in range(3):
        r = 1.0
        for i in range(k):
            r *= 1.0 - a[i] * absorb[i, ch]
        R[ch] = r
        d = r - target[ch]
        f += 0.5 * wt[ch] * d * d
    for i in range(k):
        f += 0.5 * cost * a[i]
    return f


@jit
def _solve_spd(H, g, x):
    """x = H^-1 g for a symmetric positive definite H (Cholesky, H overwritten)."""
    k = g.shape[0]
    for j in range(k):
        s = H[j, j]
        for p in range(j):
            s -= H[j, p] * H[j, p]
        s = np.sqrt(max(s, 1e-300))
        H[j, j] = s
        for i in range(j + 1, k):
            t = H[i, j]
            for p in range(j):
                t -= H[i, p] * H[j, p]
            H[i, j] = t / s
    for i in range(k):
        t = g[i]
        for p in range(i):
            t -= H[i, p] * x[p]
        x[i] = t / H[i, i]
    for i in range(k - 1, -1, -1):
        t = x[i]
        for p in range(i + 1, k):
            t -= H[p, i] * x[p]
        x[i] = t / H[i, i]


@jit
def _jacobian(a, absorb, J):
    """J[i, ch] = dR_ch / da_i = -c_i,ch times the product of the other inks' factors."""
    k = a.shape[0]
    for i in range(k):
        for ch in range(3):
            r = -absorb[i, ch]
            for j in range(k):
                if j != i:
                    r *= 1.0 - a[j] * absorb[j, ch]
            J[i, ch] = r


@pjit
def palette_coverages(target, absorb, cost, iterations, out, sens):
    """Coverages of every colour: target float64 (M, 3) linear, absorb float64 (K, 3);
    writes out float64 (M, K) and their sensitivity da/dt, sens float64 (M, K, 3) (both
    owned by the caller)."""
    m, k = target.shape[0], absorb.shape[0]
    # FISTA step: 1 / the largest eigenvalue of absorb absorb^T (bounded by its trace)
    lip = 0.0
    for i in range(k):
        for ch in range(3):
            lip += absorb[i, ch] * absorb[i, ch]
    step = 1.0 / max(lip, 1e-12)
    for n in prange(m):
        t = target[n]
        y = np.empty(3)
        wt = np.empty(3)
        for ch in range(3):
            y[ch] = -np.log(min(max(t[ch], 1e-3), 1.0))
            wt[ch] = ((t[ch] + 0.01) / 1.01) ** (-4.0 / 3.0)
        # start: optical densities, non-negative least squares by FISTA
        u = np.zeros(k)
        v = np.zeros(k)
        nxt = np.empty(k)
        res = np.empty(3)
        tk = 1.0
        for _ in range(START_ITERATIONS):
            for ch in range(3):
                s = -y[ch]
                for i in range(k):
                    s += v[i] * absorb[i, ch]
                res[ch] = s
            for i in range(k):
                gi = 0.0
                for ch in range(3):
                    gi += res[ch] * absorb[i, ch]
                nxt[i] = max(v[i] - step * gi, 0.0)
            t1 = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * tk * tk))
            for i in range(k):
                v[i] = nxt[i] + ((tk - 1.0) / t1) * (nxt[i] - u[i])
                u[i] = nxt[i]
            tk = t1
        a = np.empty(k)
        for i in range(k):
            a[i] = min(max(1.0 - np.exp(-u[i]), 0.0), 1.0)
        # refinement: projected Levenberg-Marquardt
        R = np.empty(3)
        Rt = np.empty(3)
        J = np.empty((k, 3))
        g = np.empty(k)
        H = np.empty((k, k))
        dx = np.empty(k)
        trial = np.empty(k)
        F = _objective(a, absorb, t, wt, cost, R)
        lam = 1e-3
        for _ in range(iterations):
            _jacobian(a, absorb, J)
            for i in range(k):
                s = 0.5 * cost
                for ch in range(3):
                    s += J[i, ch] * wt[ch] * (R[ch] - t[ch])
                g[i] = s
                for j in range(i + 1):
                    h = 0.0
                    for ch in range(3):
                        h += J[i, ch] * wt[ch] * J[j, ch]
                    H[i, j] = h
                    H[j, i] = h
            for i in range(k):
                H[i, i] += lam * (H[i, i] + 1e-6)
            _solve_spd(H, g, dx)
            for i in range(k):
                trial[i] = min(max(a[i] - dx[i], 0.0), 1.0)
            Ft = _objective(trial, absorb, t, wt, cost, Rt)
            if Ft < F:
                F = Ft
                for i in range(k):
                    a[i] = trial[i]
                for ch in range(3):
                    R[ch] = Rt[ch]
                lam = max(lam * 0.3, 1e-9)
            else:
                lam = min(lam * 10.0, 1e9)
        for i in range(k):
            out[n, i] = a[i]
        # sensitivity over the free inks (a bounded ink's row stays 0); a little damping
        # keeps it finite where free inks are dependent
        _jacobian(a, absorb, J)
        free = np.zeros(k, np.int64)
        nf = 0
        for i in range(k):
            if 1e-6 < a[i] < 1.0 - 1e-6:
                free[nf] = i
                nf += 1
        for i in range(k):
            for ch in range(3):
                sens[n, i, ch] = 0.0
        if nf == 0:
            continue
        Hf = np.empty((nf, nf))
        rhs = np.empty(nf)
        col = np.empty(nf)
        for ch in range(3):
            for p in range(nf):
                for q in range(p + 1):
                    h = 0.0
                    for c2 in range(3):
                        h += J[free[p], c2] * wt[c2] * J[free[q], c2]
                    Hf[p, q] = h
                    Hf[q, p] = h
            for p in range(nf):
                Hf[p, p] += 1e-3 * Hf[p, p] + 1e-9
                rhs[p] = J[free[p], ch] * wt[ch]
            _solve_spd(Hf, rhs, col)
            for p in range(nf):
                sens[n, free[p], ch] = col[p]
