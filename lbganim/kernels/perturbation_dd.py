"""Double-double perturbation: the smooth counts of the few samples float64 cannot place.

Near the set's boundary the smooth count changes by ``gpx`` per pixel, and ``gpx`` passes
10^6 within 10^-6 pixel of the set. The float64 perturbation (``lbganim.kernels.perturbation``)
carries the offset ``dz`` to a relative 2^-53 per step and its bilinear skips to 2^-40, which
moves such a sample by up to about 10^-12 pixel: 10^-6 in its count. This kernel redoes those
samples with every quantity in double-double (an unevaluated sum ``hi + lo`` of two
float64, about 106 bits): the reference orbit (its float64 value and the rounding
remainder), the offset ``dc`` (exact: a product of two float64), and the offset ``dz``, step
by step without approximation.

``dz`` is kept scaled, ``dz = w 2^e`` with a double-double mantissa ``w`` and an integer
exponent, at every depth: ``w`` is renormalised by ``2^-RENORM`` whenever it passes
``2^RENORM``, and set near 1 when the sample rebases (``dz <- z``, as in the float64
kernel: when ``|z| < |dz|``, or when the reference ends). A term that underflows in a
scaled product is below the double-double's own precision.

Compiled without fastmath: the error-free transformations (two-sum, Dekker's product) must
be evaluated exactly as written.
"""
import functools
import math

import numba
import numpy as np

#: the scaled mantissa is renormalised when a component passes ``2**RENORM``
RENORM = 50

_SPLIT = 134217729.0  # 2^27 + 1
_LN2 = math.log(2.0)

ddjit = functools.partial(numba.njit, cache=True, nogil=True)


@ddjit
def two_sum(a, b):
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


@ddjit
def quick_two_sum(a, b):
    s = a + b
    return s, b - (s - a)


@ddjit
def two_prod(a, b):
    p = a * b
    t = _SPLIT * a
    ah = t - (t - a)
    al = a - ah
    t = _SPLIT * b
    bh = t - (t - b)
    bl = b - bh
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


@ddjit
def dd_add(ah, al, bh, bl):
    s, e = two_sum(ah, bh)
    t, f = two_sum(al, bl)
    e += t
    s, e = quick_two_sum(s, e)
    e += f
    return quick_two_sum(s, e)


@ddjit
def dd_mul(ah, al, bh, bl):
    p, e = two_prod(ah, bh)
    e += ah * bl + al * bh
    return quick_two_sum(p, e)


@ddjit
def dd_point(ox, oy, sm, se, zr, zi, zr_lo, zi_lo, n_ref, max_iter, bailout2):
    """Smooth count of the sample ``c = C + (ox + i oy) sm 2^se`` in double-double.

    Parameters
    ----------
    ox, oy : float
        The sample's offset from the reference point in pixels (exact binary fractions).
    sm, se : float, int
        Pixel size ``sm * 2**se``.
    zr, zi, zr_lo, zi_lo : float64 (n_ref + 1,)
        The reference orbit: float64 values and their rounding remainders.
    n_ref, max_iter, bailout2
        As in ``lbganim.kernels.perturbation.perturb_point``.

    Returns
    -------
    float
        ``n + 1 - log2(ln |z_n|)`` at escape, or -1.0 (no escape within ``max_iter``).
    """
    # dc = (ox + i oy) sm exactly, times 2^se
    dcr_h, dcr_l = two_prod(ox, sm)
    dci_h, dci_l = two_prod(oy, sm)
    e = se
    wr_h = wr_l = wi_h = wi_l = 0.0
    cr_h, cr_l, ci_h, ci_l = dcr_h, dcr_l, dci_h, dci_l  # dc / 2^e
    m = 0
    n = 0
    while n < max_iter:
        # a = 2 Z_m + dz; w <- a w + dc / 2^e
        dr_h = math.ldexp(wr_h, e)
        dr_l = math.ldexp(wr_l, e)
        di_h = math.ldexp(wi_h, e)
        di_l = math.ldexp(wi_l, e)
        ar_h, ar_l = dd_add(2.0 * zr[m], 2.0 * zr_lo[m], dr_h, dr_l)
        ai_h, ai_l = dd_add(2.0 * zi[m], 2.0 * zi_lo[m], di_h, di_l)
        p_h, p_l = dd_mul(ar_h, ar_l, wr_h, wr_l)
        q_h, q_l = dd_mul(ai_h, ai_l, wi_h, wi_l)
        r_h, r_l = dd_add(p_h, p_l, -q_h, -q_l)
        p_h, p_l = dd_mul(ar_h, ar_l, wi_h, wi_l)
        q_h, q_l = dd_mul(ai_h, ai_l, wr_h, wr_l)
        i_h, i_l = dd_add(p_h, p_l, q_h, q_l)
        wr_h, wr_l = dd_add(r_h, r_l, cr_h, cr_l)
        wi_h, wi_l = dd_add(i_h, i_l, ci_h, ci_l)
        m += 1
        n += 1
        # the sample's z = Z_m + dz
        dr_h = math.ldexp(wr_h, e)
        dr_l = math.ldexp(wr_l, e)
        di_h = math.ldexp(wi_h, e)
        di_l = math.ldexp(wi_l, e)
        fr_h, fr_l = dd_add(zr[m], zr_lo[m], dr_h, dr_l)
        fi_h, fi_l = dd_add(zi[m], zi_lo[m], di_h, di_l)
        z2 = fr_h * fr_h + fi_h * fi_h
        if z2 > bailout2:
            z2 = z2 + 2.0 * (fr_h * fr_l + fi_h * fi_l)
            return n + 1.0 - math.log(0.5 * math.log(z2)) / _LN2
        rebase = m >= n_ref
        if not rebase and e > -1000:
            rebase = z2 < dr_h * dr_h + di_h * di_h
        if rebase:
            # dz <- z against Z_0 = 0, scaled near 1
            big = max(abs(fr_h), abs(fi_h))
            e = math.frexp(big)[1] if big > 0.0 else se
            wr_h = math.ldexp(fr_h, -e)
            wr_l = math.ldexp(fr_l, -e)
            wi_h = math.ldexp(fi_h, -e)
            wi_l = math.ldexp(fi_l, -e)
            m = 0
        elif max(abs(wr_h), abs(wi_h)) > 2.0 ** RENORM:
            e += RENORM
            wr_h = math.ldexp(wr_h, -RENORM)
            wr_l = math.ldexp(wr_l, -RENORM)
            wi_h = math.ldexp(wi_h, -RENORM)
            wi_l = math.ldexp(wi_l, -RENORM)
        else:
            continue
        cr_h = math.ldexp(dcr_h, se - e)
        cr_l = math.ldexp(dcr_l, se - e)
        ci_h = math.ldexp(dci_h, se - e)
        ci_l = math.ldexp(dci_l, se - e)
    return -1.0


@numba.njit(cache=True, nogil=True, parallel=True)
def dd_samples(rows, cols, sm, se, x0, y0, inv_ss, zr, zi, zr_lo, zi_lo, n_ref, max_iter,
               bailout2, mu_out):
    """Redo the samples ``(rows[k], cols[k])`` of a grid laid out as in
    ``lbganim.kernels.perturbation.perturb_grid``: ``mu_out[rows[k], cols[k]]`` is written."""
    for k in numba.prange(rows.shape[0]):
        i = rows[k]
        j = cols[k]
        ox = (j + 0.5) * inv_ss - x0
        oy = y0 - (i + 0.5) * inv_ss
        mu_out[i, j] = dd_point(ox, oy, sm, se, zr, zi, zr_lo, zi_lo, n_ref, max_iter, bailout2)


def empty_index():
    return np.zeros(0, dtype=np.int64)
