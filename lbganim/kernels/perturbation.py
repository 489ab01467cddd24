"""Perturbation kernels: the smooth iteration count of deep Mandelbrot views in float64.

One reference orbit ``Z_m`` (the view centre ``C``, computed in arbitrary precision and
rounded to float64, see ``lbganim.mandelbrot.reference``) serves every sample ``c = C + dc``
of a frame: the sample iterates only its offset ``dz = z - Z``,

    dz_{m+1} = (2 Z_m + dz_m) dz_m + dc,

which float64 holds to full relative precision however narrow the view. Three devices
keep it exact and fast:

- **Rebasing** (glitch correction): whenever ``|Z_m + dz_m| < |dz_m|`` (the sample's orbit
  passes closer to 0 than the offset, where the offset would lose its precision: a
  *glitch*), or when the reference has escaped (``m`` reaches its end), the sample continues
  from ``dz = z`` against the reference's start ``m = 0``. The glitch is detected by that
  test and redone from the rebased offset, so one reference serves the whole frame, even a
  reference that escapes long before its neighbours. (While offsets are scaled, below,
  only the reference's end rebases: ``|Z_m| < |dz|`` would need ``|Z_m|`` under 1e-271,
  which float64 rounds to 0 anyway.)
- **Bilinear approximation (BLA)**: while ``|dz_m| < R`` the ``2^l`` steps from ``m`` are
  ``dz <- A dz + B dc`` up to a relative error ``EPSILON`` per merged step; ``A``, ``B``,
  ``R`` come from a table built per frame (``bla_table``), the radius accounting for the
  largest ``|dc|`` of the frame. Those iterations are skipped.
- **Scaled offsets** (extended exponent range): widths below ``2**SCALE_EXP`` (about
  1e-271) make ``dz`` and ``dc`` smaller than float64 can hold. The offset is then kept as
  ``w = dz / 2^e`` with an integer exponent ``e`` (a float64 mantissa with a separate
  exponent), renormalised as it grows; the term ``dz^2`` is ``2^e w^2``, negligible (and
  correctly rounded to 0) while ``e`` is that small. Once ``2^e`` reaches ``2**SCALE_EXP``
  the offset returns to plain float64.

The derivative is carried per output pixel (``dz/dc * step``, also scaled), so the
gradient of the smooth count comes out in pixel units (``gpx = |grad mu| * step``) at
any depth. A sample's arithmetic is fixed, one thread per sample row: results do not
depend on the thread count.
"""
import math

import numba
import numpy as np

from ._jit import jit, pjit
from .mandelbrot import INSIDE, in_bulbs, sample_darkness, stripe_mean

#: relative error allowed per approximated step of the BLA (its validity radius is
#: ``EPSILON * |Z_m|`` for one step); 2**-40 keeps the smooth count within 1e-6 of the
#: direct arbitrary-precision iteration (tested)
EPSILON = 2.0 ** -40
#: below ``2**SCALE_EXP`` the offsets are kept scaled (extended exponent range)
SCALE_EXP = -900
#: a scaled offset is renormalised when its magnitude passes ``2**RENORM``
RENORM = 50
#: approximations whose coefficients pass this magnitude are not used (overflow guard)
COEF_MAX = 1e150

_LN2 = math.log(2.0)


@jit
def bla_levels(n_bla):
    """Number of BLA levels for blocks starting at reference indices 1 .. n_bla - 1."""
    levels = 1
    while (1 << levels) <= n_bla - 1:
        levels += 1
    return levels


@jit
def bla_table(zr, zi, n_bla, cmax_m, cmax_e, epsilon):
    """Bilinear approximations of the perturbation along the reference orbit.

    Level ``l``, block ``j`` covers the ``2^l`` steps from ``m = 1 + j 2^l`` to ``m + 2^l``
    (all within ``1 .. n_bla``, where the reference stays in ``|Z| <= 2``, so no sample
    escapes inside a block): ``dz_{m+2^l} = A dz_m + B dc``, valid for ``|dz_m| < R``.
    Level 0 is one step (``A = 2 Z_m``, ``B = 1``, ``R = epsilon |Z_m|``, where the
    neglected ``dz^2`` is below ``epsilon |2 Z_m dz|``); level ``l`` merges two blocks x, y
    of level ``l - 1``: ``A = A_y A_x``, ``B = A_y B_x + B_y``,
    ``R = min(R_x, (R_y - |B_x| cmax) / |A_x|)``, with ``cmax = cmax_m 2^cmax_e`` the largest
    ``|dc|`` of the frame.

    Returns
    -------
    ar, ai, br, bi, r2 : float64 (levels, n_bla)
        Coefficients and squared radius of block ``j`` of each level at ``[l, j]``; unused
        entries have ``r2 = -1``.
    """
    levels = bla_levels(n_bla)
    size = max(n_bla, 1)
    ar = np.zeros((levels, size))
    ai = np.zeros((levels, size))
    br = np.zeros((levels, size))
    bi = np.zeros((levels, size))
    rr = np.full((levels, size), -1.0)  # radius (not squared) while building
    for j in range(n_bla - 1):
        m = 1 + j
        a_r = 2.0 * zr[m]
        a_i = 2.0 * zi[m]
        ar[0, j] = a_r
        ai[0, j] = a_i
        br[0, j] = 1.0
        rr[0, j] = epsilon * math.sqrt(zr[m] * zr[m] + zi[m] * zi[m])
    count = n_bla - 1
    for lev in range(1, levels):
        count //= 2
        for j in range(count):
            x = 2 * j
            y = 2 * j + 1
            rx = rr[lev - 1, x]
            ry = rr[lev - 1, y]
            if rx <= 0.0 or ry <= 0.0:
                continue
            axr = ar[lev - 1, x]
            axi = ai[lev - 1, x]
            ayr = ar[lev - 1, y]
            ayi = ai[lev - 1, y]
            bxr = br[lev - 1, x]
            bxi = bi[lev - 1, x]
            a_abs = math.sqrt(axr * axr + axi * axi)
            if a_abs == 0.0:
                continue
            b_abs = math.sqrt(bxr * bxr + bxi * bxi)
            r = (ry - math.ldexp(b_abs * cmax_m, cmax_e)) / a_abs
            if r > rx:
                r = rx
            if r <= 0.0:
                continue
            nar = ayr * axr - ayi * axi
            nai = ayr * axi + ayi * axr
            nbr = ayr * bxr - ayi * bxi + br[lev - 1, y]
            nbi = ayr * bxi + ayi * bxr + bi[lev - 1, y]
            if not (abs(nar) < COEF_MAX and abs(nai) < COEF_MAX
                    and abs(nbr) < COEF_MAX and abs(nbi) < COEF_MAX):
                continue
            ar[lev, j] = nar
            ai[lev, j] = nai
            br[lev, j] = nbr
            bi[lev, j] = nbi
            rr[lev, j] = r
    r2 = np.full((levels, size), -1.0)
    for lev in range(levels):
        for j in range(size):
            if rr[lev, j] > 0.0:
                r2[lev, j] = rr[lev, j] * rr[lev, j]
    return ar, ai, br, bi, r2


@jit
def perturb_point(ox, oy, sm, se, cre, cim, bulbs, zr, zi, n_ref, n_bla,
                  bar, bai, bbr, bbi, br2, max_iter, bailout2):
    """Smooth count of the sample ``c = C + (ox + i oy) sm 2^se`` by perturbation.

    Parameters
    ----------
    ox, oy : float
        The sample's offset from the reference point in pixels (imaginary part up).
    sm, se : float, int
        The pixel size ``sm * 2**se``.
    cre, cim : float
        ``c`` rounded to float64, for the closed-form bulb test when ``bulbs``.
    zr, zi : float64 (n_ref + 1,)
        The reference orbit ``Z_0 = 0 .. Z_{n_ref}``; it escaped at ``n_ref`` unless
        ``n_ref >= max_iter``.
    n_bla : int
        Blocks of the BLA table lie within reference indices ``1 .. n_bla``.
    bar, bai, bbr, bbi, br2 : float64 (levels, n_bla)
        The table from ``bla_table``.
    max_iter : int
        Iteration budget.
    bailout2 : float
        Squared escape radius.

    Returns
    -------
    mu : float
        ``n + 1 - log2(ln |z_n|)`` at escape, or ``INSIDE``.
    gpx : float
        ``|grad mu| * step`` (0 inside).
    steps, skipped : int
        Iterations computed one by one, and iterations skipped by the BLA.
    """
    if bulbs and in_bulbs(cre, cim):
        return INSIDE, 0.0, 0, 0
    scaled = se < SCALE_EXP
    if scaled:
        e = se
        dcr = ox * sm
        dci = oy * sm
        stepu = sm
        sf = math.ldexp(1.0, e)
    else:
        e = 0
        dcr = math.ldexp(ox * sm, se)
        dci = math.ldexp(oy * sm, se)
        stepu = math.ldexp(sm, se)
        sf = 1.0
    wr = 0.0
    wi = 0.0
    vr = 0.0
    vi = 0.0
    m = 0
    n = 0
    steps = 0
    skipped = 0
    levels = br2.shape[0]
    while n < max_iter:
        used = False
        if 1 <= m < n_bla:
            d2 = wr * wr + wi * wi
            if scaled:
                d2 = math.ldexp(d2, 2 * e)
            # a block's radius is at most that of its first step (the merge takes the min),
            # so a step that fails level 0 fails every level: one test on most iterations
            lev = levels - 1 if d2 < br2[0, m - 1] else -1
            while lev >= 0:
                span = 1 << lev
                if ((m - 1) & (span - 1)) == 0 and m + span <= n_bla and n + span <= max_iter:
                    j = (m - 1) >> lev
                    if d2 < br2[lev, j]:
                        a_r = bar[lev, j]
                        a_i = bai[lev, j]
                        b_r = bbr[lev, j]
                        b_i = bbi[lev, j]
                        t = a_r * wr - a_i * wi + b_r * dcr - b_i * dci
                        wi = a_r * wi + a_i * wr + b_r * dci + b_i * dcr
                        wr = t
                        t = a_r * vr - a_i * vi + b_r * stepu
                        vi = a_r * vi + a_i * vr + b_i * stepu
                        vr = t
                        m += span
                        n += span
                        skipped += span
                        used = True
                        break
                lev -= 1
        if not used:
            # one exact step: dz <- (2 Z + dz) dz + dc, der <- 2 z der + step
            big_r = zr[m]
            big_i = zi[m]
            dzr = wr * sf
            dzi = wi * sf
            fr = big_r + dzr
            fi = big_i + dzi
            t = 2.0 * (fr * vr - fi * vi) + stepu
            vi = 2.0 * (fr * vi + fi * vr)
            vr = t
            a_r = 2.0 * big_r + dzr
            a_i = 2.0 * big_i + dzi
            t = a_r * wr - a_i * wi + dcr
            wi = a_r * wi + a_i * wr + dci
            wr = t
            m += 1
            n += 1
            steps += 1
        # the sample's z, escape, rebasing, renormalisation
        dzr = wr * sf
        dzi = wi * sf
        fr = zr[m] + dzr
        fi = zi[m] + dzi
        z2 = fr * fr + fi * fi
        if z2 > bailout2:
            lnz = 0.5 * math.log(z2)
            mu = n + 1.0 - math.log(lnz) / _LN2
            der = math.sqrt(vr * vr + vi * vi)
            if scaled:
                der = math.ldexp(der, e)
            gpx = der / (math.sqrt(z2) * lnz * _LN2)
            return mu, gpx, steps, skipped
        if scaled:
            if m >= n_ref:
                # the reference ended: leave the scaled range and rebase (z itself)
                wr = fr
                wi = fi
                vr = math.ldexp(vr, e)
                vi = math.ldexp(vi, e)
                dcr = math.ldexp(dcr, e)
                dci = math.ldexp(dci, e)
                stepu = math.ldexp(stepu, e)
                e = 0
                sf = 1.0
                scaled = False
                m = 0
                continue
            mag = max(wr * wr + wi * wi, vr * vr + vi * vi)
            if mag > 2.0 ** (2 * RENORM):
                k = -RENORM
                wr = math.ldexp(wr, k)
                wi = math.ldexp(wi, k)
                vr = math.ldexp(vr, k)
                vi = math.ldexp(vi, k)
                dcr = math.ldexp(dcr, k)
                dci = math.ldexp(dci, k)
                stepu = math.ldexp(stepu, k)
                e += RENORM
                if e >= SCALE_EXP:
                    wr = math.ldexp(wr, e)
                    wi = math.ldexp(wi, e)
                    vr = math.ldexp(vr, e)
                    vi = math.ldexp(vi, e)
                    dcr = math.ldexp(dcr, e)
                    dci = math.ldexp(dci, e)
                    stepu = math.ldexp(stepu, e)
                    e = 0
                    scaled = False
                    sf = 1.0
                else:
                    sf = math.ldexp(1.0, e)
        elif m >= n_ref or z2 < wr * wr + wi * wi:
            wr = fr
            wi = fi
            m = 0
    return INSIDE, 0.0, steps, skipped


@pjit
def perturb_grid(zr, zi, n_ref, n_bla, bar, bai, bbr, bbi, br2, sm, se, x0, y0, inv_ss,
                 cre, cim, bulbs, max_iter, bailout2, mu_out, gpx_out, work_out):
    """Smooth counts of a grid of samples by perturbation.

    Sample ``(i, j)`` sits at image point ``((j + 0.5) inv_ss, (i + 0.5) inv_ss)``; its offset
    from the reference point (image point ``(x0, y0)``) is ``(x - x0, y0 - y)`` pixels.

    Parameters
    ----------
    zr, zi, n_ref, n_bla, bar, bai, bbr, bbi, br2, max_iter, bailout2
        As in ``perturb_point``.
    sm, se : float, int
        Pixel size ``sm * 2**se``.
    cre, cim : float
        The reference point rounded to float64 (for the bulb test when ``bulbs``).
    mu_out, gpx_out : float64 (Hs, Ws)
        Written: smooth count (``INSIDE`` for inside) and ``|grad mu| * step``.
    work_out : int64 (Hs, 2)
        Written: per sample row, the iterations computed and the iterations skipped.
    """
    hs, ws = mu_out.shape
    step = sm * 2.0 ** max(se, -1000)
    for i in numba.prange(hs):
        oy = y0 - (i + 0.5) * inv_ss
        done = 0
        skip = 0
        for j in range(ws):
            ox = (j + 0.5) * inv_ss - x0
            mu, g, s, k = perturb_point(ox, oy, sm, se, cre + ox * step, cim + oy * step, bulbs,
                                        zr, zi, n_ref, n_bla, bar, bai, bbr, bbi, br2,
                                        max_iter, bailout2)
            mu_out[i, j] = mu
            gpx_out[i, j] = g
            done += s
            skip += k
        work_out[i, 0] = done
        work_out[i, 1] = skip


@pjit
def darkness_from_counts(mu, gpx, ss, shift, period, gamma, paper, ink, inside,
                         line_px, line_ink, fade, out):
    """Darkness map from supersampled smooth counts: the mapping of
    ``lbganim.kernels.mandelbrot.sample_darkness`` applied to every sample, then the mean of
    the ss x ss samples of a pixel (order sy, then sx), as ``density_grid`` does.

    ``shift`` is subtracted from every escaped sample's count first (at least 0 remains):
    the band origin that follows the view (0: the fixed mapping).

    Parameters
    ----------
    mu, gpx : float64 (H ss, W ss)
        Smooth counts (``INSIDE`` inside) and gradients in pixel units.
    out : float32 (H, W)
        Written.
    """
    h, w = out.shape
    norm = 1.0 / (ss * ss)
    mean_w = stripe_mean(gamma)
    for r in numba.prange(h):
        for c in range(w):
            acc = 0.0
            for sy in range(ss):
                for sx in range(ss):
                    m = mu[r * ss + sy, c * ss + sx]
                    if m >= 0.0:
                        m = max(m - shift, 0.0)
                    acc += sample_darkness(m, gpx[r * ss + sy, c * ss + sx], 1.0, period, gamma,
                                           paper, ink, inside, line_px, line_ink, fade, mean_w)
            out[r, c] = np.float32(acc * norm)
