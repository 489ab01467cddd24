"""Quality measures for blue-noise / stipple point sets on the unit torus.

The measures are the ones used to compare point distributions in the stippling
literature (Deussen et al. 2017, Fig. 7 and Sec. 3.5), following the point-set
analysis tool *PSA* of Schlömer and Heck and the papers

* Schlömer, Heck, Deussen 2011, "Farthest-point optimized point sets with
  maximized minimum distance" (δ_min, δ_avg),
* Heck, Schlömer, Deussen 2013, "Blue noise sampling with controlled aliasing"
  (effective Nyquist frequency ν_eff, oscillation Ω, frequencies in units of √N),
* Ulichney 1987, "Digital Halftoning" (radially averaged power spectrum and
  anisotropy).

All point sets are ``(N, 2)`` arrays of ``(x, y)`` coordinates in the unit
torus ``[0, 1)²``; coordinates outside are wrapped (reduced modulo 1) where the
torus is meant.

Spectral measures
-----------------
The periodogram is evaluated on the integer frequencies of the unit torus,
``k = (kx, ky) ∈ [-kmax, kmax]²``::

    P(k) = |Σ_j exp(-2πi k·x_j)|² / N

so that a uniformly random (white-noise) set has ``E[P(k)] = 1`` for every
``k ≠ 0``, and ``P(0) = N``.  :func:`radial_power` averages ``P`` over annuli of
width 1 centred on the integer radii ``f = 1 .. kmax`` (the DC term is never
part of an annulus), and :func:`anisotropy` is Ulichney's
``10·log10(s²(f) / P̄(f)²)``.  Radial frequencies are in integer (cycles per
unit length) units; :func:`normalized_frequencies` divides them by √N, the
"Nyquist-like" frequency of N points, the unit that :func:`effective_nyquist`,
:func:`oscillation` and :func:`summary` use (Heck et al. 2013).  In these units
the first peak of the hexagonal lattice lies at ``sqrt(2/√3) ≈ 1.075``.

Spatial measures
----------------
:func:`nn_distances` gives every point's exact nearest-neighbour distance (with
the torus metric by default), found with a uniform grid of buckets searched
ring by ring.  :func:`delta_min` and :func:`delta_avg` are the minimum and the
mean of these distances divided by ``d_max(N) = sqrt(2 / (√3 N))``, the
nearest-neighbour distance of N points in a hexagonal packing of unit area, so
that a hexagonal lattice has ``δ_min = δ_avg = 1``.
"""
from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from lbganim.errors import LbganimError
from lbganim.metrics.neighbours import _as_points, d_max, delta_avg, delta_min, nn_distances  # noqa: F401

__all__ = [
    "periodogram",
    "mean_periodogram",
    "radial_power",
    "anisotropy",
    "normalized_frequencies",
    "white_noise_anisotropy_db",
    "nn_distances",
    "d_max",
    "delta_min",
    "delta_avg",
    "effective_nyquist",
    "oscillation",
    "summary",
]

#: threshold on the (radial) power below which a frequency counts as alias-free
NYQUIST_THRESHOLD = 0.1

# Points per block in the periodogram's matrix products (bounds memory to
# about 2 * block * (2 kmax + 1) complex numbers).
_PERIODOGRAM_BLOCK = 4096


# --------------------------------------------------------------------------
# input checks
# --------------------------------------------------------------------------
def _as_kmax(kmax) -> int:
    if isinstance(kmax, bool) or not isinstance(kmax, (int, np.integer)) or kmax < 1:
        raise LbganimError(f"kmax must be a positive integer, got {kmax!r}")
    return int(kmax)


def _as_square_periodogram(P) -> tuple[np.ndarray, int]:
    P = np.asarray(P, dtype=np.float64)
    if P.ndim != 2 or P.shape[0] != P.shape[1] or P.shape[0] % 2 != 1 or P.shape[0] < 3:
        raise LbganimError(
            f"periodogram must be a square (2*kmax+1, 2*kmax+1) array, got {P.shape}"
        )
    return P, (P.shape[0] - 1) // 2


def _as_curve(freqs, power) -> tuple[np.ndarray, np.ndarray]:
    f = np.asarray(freqs, dtype=np.float64)
    p = np.asarray(power, dtype=np.float64)
    if f.ndim != 1 or f.shape != p.shape:
        raise LbganimError(
            f"freqs and power must be 1-D arrays of one length, got {f.shape} and {p.shape}"
        )
    if f.size and (np.any(np.diff(f) <= 0) or f[0] <= 0):
        raise LbganimError("freqs must be positive and strictly increasing")
    return f, p


# --------------------------------------------------------------------------
# spectral measures
# --------------------------------------------------------------------------
def _phase_table(u: np.ndarray, kmin: int, count: int) -> np.ndarray:
    """``exp(-2πi u_j k)`` for ``k = kmin .. kmin + count - 1``, shape (len(u), count).

    Split ``k = kmin + b·m + r`` with ``0 <= r < b ≈ sqrt(count)``, so only
    ``len(u)·(b + count/b)`` complex exponentials are evaluated and the table is
    their outer products (each entry within a few ulp of the direct ``exp``).
    """
    b = max(1, math.isqrt(count))
    nb = -(-count // b)
    w = (-2j * np.pi) * u
    lo = np.exp(np.multiply.outer(w, np.arange(b, dtype=np.float64)))  # (n, b)
    hi = np.exp(np.multiply.outer(w, kmin + b * np.arange(nb, dtype=np.float64)))  # (n, nb)
    table = (hi[:, :, None] * lo[:, None, :]).reshape(u.shape[0], nb * b)
    return table[:, :count]


def periodogram(xy, kmax: int, *, zero_dc: bool = False) -> np.ndarray:
    """Periodogram of a point set on the integer frequencies of the unit torus.

    ``P(k) = |Σ_j exp(-2πi k·x_j)|² / N`` for ``k = (kx, ky)`` with
    ``-kmax <= kx, ky <= kmax``.  The sum factorises,
    ``exp(-2πi(kx x + ky y)) = ex[j, kx] · ey[j, ky]``, so the whole grid is
    the complex matrix product ``Ey^T Ex`` (points in blocks); only
    ``ky >= 0`` is computed and the rest filled in from ``P(-k) = P(k)``.

    Parameters
    ----------
    xy : array_like, shape (N, 2), float
        Points in the unit torus (any real coordinates work: the frequencies
        are integers, so the periodogram only sees coordinates modulo 1).
        ``N >= 1``.
    kmax : int
        Largest frequency per axis, ``>= 1``.
    zero_dc : bool, optional
        By default the DC term ``P(0) = N`` is left as it is; with ``True`` it
        is set to 0 (as plots do).

    Returns
    -------
    P : ndarray, shape (2*kmax+1, 2*kmax+1), float64
        ``P[kmax + ky, kmax + kx]``: rows are ``ky``, columns ``kx`` (image
        convention, so ``imshow(P, origin="lower")`` puts ``kx`` horizontally),
        DC at the centre ``P[kmax, kmax]``.  White noise has ``E[P(k)] = 1``
        for ``k != 0``; a lattice of N points has ``P = N`` on its reciprocal
        lattice and 0 elsewhere.
    """
    pts = _as_points(xy)
    kmax = _as_kmax(kmax)
    n = pts.shape[0]
    if n == 0:
        raise LbganimError("periodogram needs at least one point")
    # exact reduction to [0, 1): keeps the phases 2π k x small and accurate
    x = np.mod(pts[:, 0], 1.0)
    y = np.mod(pts[:, 1], 1.0)
    F = np.zeros((kmax + 1, 2 * kmax + 1), dtype=np.complex128)
    for s in range(0, n, _PERIODOGRAM_BLOCK):
        ex = _phase_table(x[s:s + _PERIODOGRAM_BLOCK], -kmax, 2 * kmax + 1)  # (b, 2kmax+1)
        ey = _phase_table(y[s:s + _PERIODOGRAM_BLOCK], 0, kmax + 1)  # (b, kmax+1)
        F += ey.T @ ex
    half = (F.real * F.real + F.imag * F.imag) / n  # rows ky = 0 .. kmax
    P = np.empty((2 * kmax + 1, 2 * kmax + 1), dtype=np.float64)
    P[kmax:, :] = half
    # P(-kx, -ky) = P(kx, ky): row kmax - ky is row kmax + ky reversed
    P[:kmax, :] = half[:0:-1, ::-1]
    # the ky = 0 row is computed for both signs of kx; make it exactly symmetric
    row = P[kmax]
    row[:] = 0.5 * (row + row[::-1])
    if zero_dc:
        P[kmax, kmax] = 0.0
    return P


def mean_periodogram(point_sets: Iterable, kmax: int, *, zero_dc: bool = False) -> np.ndarray:
    """Mean of the periodograms of several point sets.

    Parameters
    ----------
    point_sets : iterable of array_like, each shape (N_i, 2), float
        The realisations (the point counts may differ: each periodogram is
        normalised by its own N).
    kmax : int
        Largest frequency per axis.
    zero_dc : bool, optional
        Set the DC term to 0 (default: leave it, it is then the mean N).

    Returns
    -------
    P : ndarray, shape (2*kmax+1, 2*kmax+1), float64
        Same layout as :func:`periodogram`.
    """
    kmax = _as_kmax(kmax)
    acc = np.zeros((2 * kmax + 1, 2 * kmax + 1), dtype=np.float64)
    count = 0
    for xy in point_sets:
        acc += periodogram(xy, kmax, zero_dc=zero_dc)
        count += 1
    if count == 0:
        raise LbganimError("mean_periodogram needs at least one point set")
    return acc / count


def _annulus_index(kmax: int) -> np.ndarray:
    """Annulus of every frequency of the grid: round(|k|), -1 outside the last full one."""
    k = np.arange(-kmax, kmax + 1, dtype=np.float64)
    r = np.sqrt(k[:, None] ** 2 + k[None, :] ** 2)
    idx = np.floor(r + 0.5).astype(np.int64)
    idx[idx > kmax] = -1
    return idx


def _annulus_stats(P: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    P, kmax = _as_square_periodogram(P)
    idx = _annulus_index(kmax).ravel()
    v = P.ravel()
    keep = idx >= 1  # drops the DC term (annulus 0) and the corners
    idx = idx[keep]
    v = v[keep]
    cnt = np.bincount(idx, minlength=kmax + 1)[1:].astype(np.float64)
    s1 = np.bincount(idx, weights=v, minlength=kmax + 1)[1:]
    mean = s1 / cnt
    dev = v - mean[idx - 1]
    ss = np.bincount(idx, weights=dev * dev, minlength=kmax + 1)[1:]
    freqs = np.arange(1, kmax + 1, dtype=np.float64)
    return freqs, mean, ss, cnt


def radial_power(P) -> tuple[np.ndarray, np.ndarray]:
    """Radially averaged power spectrum (Ulichney), DC excluded.

    Annulus ``f`` (``f = 1 .. kmax``) holds the integer frequencies with
    ``f - 1/2 <= |k| < f + 1/2``, i.e. ``round(|k|) = f``; all these annuli
    lie entirely inside the ``[-kmax, kmax]²`` grid.  The DC term is in
    annulus 0 and never used; the grid corners beyond ``kmax + 1/2`` are
    ignored.

    Parameters
    ----------
    P : array_like, shape (2*kmax+1, 2*kmax+1), float
        A periodogram as returned by :func:`periodogram` or
        :func:`mean_periodogram` (DC at the centre; whether it is zeroed does
        not matter).

    Returns
    -------
    freqs : ndarray, shape (kmax,), float64
        Annulus radii ``1, 2, ..., kmax`` in integer frequency units (divide
        by √N with :func:`normalized_frequencies` for Heck et al.'s units).
    power : ndarray, shape (kmax,), float64
        Mean of ``P`` over each annulus; ≈ 1 for white noise.
    """
    freqs, mean, _, _ = _annulus_stats(P)
    return freqs, mean


def anisotropy(P) -> tuple[np.ndarray, np.ndarray]:
    """Ulichney's anisotropy of a periodogram, in dB, per annulus.

    ``A(f) = 10·log10(s²(f) / P̄(f)²)`` with ``P̄(f)`` the annulus mean
    (:func:`radial_power`) and ``s²(f) = Σ (P(k) - P̄(f))² / (n_f - 1)`` the
    unbiased sample variance over the ``n_f`` frequencies of annulus ``f``
    (same annuli as :func:`radial_power`).

    For one white-noise periodogram every ``P(k)``, ``k != 0``, is close to
    exponentially distributed with mean 1, so variance = mean² and
    ``A ≈ 0 dB``; the mean of M independent periodograms has variance
    ``1/M`` and ``A ≈ -10·log10(M)`` dB (see :func:`white_noise_anisotropy_db`).
    Lower is more isotropic *relative to that noise level*; structure such as
    lattice peaks raises it.

    Parameters
    ----------
    P : array_like, shape (2*kmax+1, 2*kmax+1), float
        A periodogram (DC at the centre).

    Returns
    -------
    freqs : ndarray, shape (kmax,), float64
        Annulus radii ``1 .. kmax`` (integer frequency units).
    aniso_db : ndarray, shape (kmax,), float64
        Anisotropy in dB; ``nan`` where the annulus mean is 0 (e.g. between
        the peaks of a lattice) and ``-inf`` where the power is constant over
        a non-empty annulus.
    """
    freqs, mean, ss, cnt = _annulus_stats(P)
    var = ss / (cnt - 1.0)  # every annulus has >= 8 frequencies
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(mean > 0.0, var / (mean * mean), np.nan)
        aniso = 10.0 * np.log10(ratio)
    return freqs, aniso


def white_noise_anisotropy_db(n_realizations: int = 1) -> float:
    """Anisotropy that white noise shows in a mean of M periodograms, in dB.

    ``-10·log10(M)``: the mean of M independent, close to exponential,
    unit-mean ``P(k)`` has variance ``1/M`` (the reference level of PSA's
    anisotropy plots, e.g. -10 dB for 10 realisations).  Two small-sample
    effects of one annulus are left out: ``P(-k) = P(k)`` makes the values
    come in equal pairs, which scales the expected sample variance by
    ``(n_f - 2)/(n_f - 1)``, and ``E[log]`` is below ``log E``; both vanish as
    the annuli grow (about -0.6 dB at ``f = 1``).
    """
    if n_realizations < 1:
        raise LbganimError("n_realizations must be >= 1")
    return -10.0 * math.log10(n_realizations)


def normalized_frequencies(freqs, n_points: int) -> np.ndarray:
    """Frequencies in units of the "Nyquist-like" frequency √N (Heck et al. 2013).

    Parameters
    ----------
    freqs : array_like, float
        Frequencies in integer (cycles per unit length) units, e.g. from
        :func:`radial_power`.
    n_points : int
        Number of points N of the set(s) the spectrum belongs to.

    Returns
    -------
    ndarray, float64, same shape as ``freqs``
        ``freqs / sqrt(N)``.
    """
    if n_points < 1:
        raise LbganimError("n_points must be >= 1")
    return np.asarray(freqs, dtype=np.float64) / math.sqrt(n_points)


def effective_nyquist(
    freqs,
    power,
    *,
    threshold: float = NYQUIST_THRESHOLD,
    cumulative: bool = False,
) -> float:
    """Effective Nyquist frequency ν_eff (Heck et al. 2013).

    The largest sampled frequency ``ν = freqs[i]`` such that the power stays
    below ``threshold`` at every sampled frequency up to and including it,
    ``power[j] < threshold`` for all ``j <= i``; 0 when already
    ``power[0] >= threshold`` (white noise, whose power is ≈ 1 everywhere).
    When the power stays below the threshold over the whole curve, the last
    frequency is returned (a lower bound: evaluate a wider spectrum).  The
    resolution is the bin spacing, ``1/√N`` for :func:`radial_power` curves.

    With ``cumulative=True`` the test is applied to the cumulative power
    ``C(ν_i) = Σ_{j<=i} ν_j P(ν_j) / Σ_{j<=i} ν_j``, the mean power over the
    disk of radius ν_i (annuli weighted by their area), as PSA does; this is
    less sensitive to the noise of a single periodogram.

    Parameters
    ----------
    freqs : array_like, shape (K,), float
        Positive, increasing radial frequencies, normalised by √N (see
        :func:`normalized_frequencies`).
    power : array_like, shape (K,), float
        Radial power at ``freqs`` (:func:`radial_power`, ≈ 1 for white noise).
    threshold : float, optional
        Power threshold, 0.1 by default.
    cumulative : bool, optional
        Test the cumulative power instead of the radial power.

    Returns
    -------
    float
        ν_eff, in the units of ``freqs``.
    """
    f, p = _as_curve(freqs, power)
    if f.size == 0:
        return 0.0
    if cumulative:
        p = np.cumsum(f * p) / np.cumsum(f)
    above = np.flatnonzero(~(p < threshold))  # nan counts as above
    if above.size == 0:
        return float(f[-1])
    first = int(above[0])
    return 0.0 if first == 0 else float(f[first - 1])


def oscillation(
    freqs,
    power,
    *,
    nu_eff: float | None = None,
    nu_max: float | None = None,
    threshold: float = NYQUIST_THRESHOLD,
) -> float:
    """Oscillation Ω of the radial power spectrum above ν_eff (Heck et al. 2013).

    The mean squared relative deviation of the radial power from its
    white-noise asymptote 1 over the frequencies ``ν_eff < ν <= ν_max``,
    each annulus weighted by its area (∝ ν)::

        Ω = Σ ν_i (P(ν_i) - 1)² / Σ ν_i      over  ν_eff < ν_i <= ν_max

    i.e. the variance of the power spectrum about 1 over that ring of the
    frequency plane, relative to the asymptotic power 1 (the power is
    normalised by N).  0 for a perfectly flat spectrum; peaks and ripples
    (Lloyd relaxation, lattices) make it large.  PSA's "Oscillations" number
    is ``10·sqrt`` of the same kind of ring mean, taken over a fixed
    frequency range.  A single periodogram adds estimation noise of about
    ``2 / (π f_max)`` (``f_max`` the largest integer frequency), about 0.004
    for ``f_max = 160``; mean periodograms reduce it.

    Parameters
    ----------
    freqs : array_like, shape (K,), float
        Positive, increasing radial frequencies normalised by √N.
    power : array_like, shape (K,), float
        Radial power at ``freqs``.
    nu_eff : float, optional
        Lower bound (exclusive); by default
        ``effective_nyquist(freqs, power, threshold=threshold)``.
    nu_max : float, optional
        Upper bound (inclusive), in the units of ``freqs``; by default the
        whole curve.  Compare sets with the same ``nu_max``.
    threshold : float, optional
        Passed to :func:`effective_nyquist` when ``nu_eff`` is not given.

    Returns
    -------
    float
        Ω (dimensionless, >= 0); ``nan`` when no frequency lies in the range.
    """
    f, p = _as_curve(freqs, power)
    if nu_eff is None:
        nu_eff = effective_nyquist(f, p, threshold=threshold)
    sel = f > nu_eff
    if nu_max is not None:
        sel &= f <= nu_max
    if not np.any(sel):
        return float("nan")
    w = f[sel]
    d = p[sel] - 1.0
    return float(np.sum(w * d * d) / np.sum(w))


def summary(xy, *, nu_max: float = 2.5, kmax: int | None = None) -> dict:
    """Scalar quality measures of one point set on the unit torus, for report tables.

    Parameters
    ----------
    xy : array_like, shape (N, 2), float, N >= 2
        Points in the unit torus.
    nu_max : float, optional
        Upper frequency, in units of √N, of the spectrum used for ν_eff and Ω.
    kmax : int, optional
        Periodogram size; by default ``ceil(nu_max * √N)`` (cost grows as
        ``N · kmax²``: about 0.1 s for N = 4000).

    Returns
    -------
    dict
        ``{"N": int, "delta_min": float, "delta_avg": float,
        "nu_eff": float, "omega": float}``: δ_min and δ_avg
        (:func:`delta_min`, :func:`delta_avg`), ν_eff
        (:func:`effective_nyquist`, radial test, threshold 0.1) and Ω
        (:func:`oscillation` for ``ν_eff < ν <= nu_max``), frequencies in
        units of √N.
    """
    pts = _as_points(xy)
    n = pts.shape[0]
    if n < 2:
        raise LbganimError("summary needs at least two points")
    nn = nn_distances(pts, periodic=True)
    dm = d_max(n)
    if kmax is None:
        kmax = max(2, math.ceil(nu_max * math.sqrt(n)))
    freqs, power = radial_power(periodogram(pts, kmax))
    nu = normalized_frequencies(freqs, n)
    nu_eff = effective_nyquist(nu, power)
    omega = oscillation(nu, power, nu_eff=nu_eff, nu_max=nu_max)
    return {
        "N": int(n),
        "delta_min": float(nn.min() / dm),
        "delta_avg": float(nn.mean() / dm),
        "nu_eff": float(nu_eff),
        "omega": float(omega),
    }

