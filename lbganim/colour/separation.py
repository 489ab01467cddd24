"""Colour stippling: one darkness layer per ink, each stippled by LBG, drawn subtractively.

Inks are transparent filters on white paper: where an ink's dots cover a fraction a of
the paper, the reflected light of each channel is multiplied by (1 - a (1 - c)), c the
ink's reflectance in that channel, in linear light (what the eye averages from afar).
Dots of different inks are placed independently, so the expected reflectance of a
pixel is the product over the inks (the Demichel assumption of halftoning), and a
separation is the set of coverages a_k whose product matches the input colour:

* ``cmyk``: ideal cyan, magenta, yellow and black inks with grey-component replacement:
  black takes ``gcr`` of the grey that the three colour inks have in common, the colour
  inks the rest, solved exactly per channel.
* a palette of any pens: coverages by projected Gauss-Newton on the same product model,
  with a small cost per unit of ink so equal colours prefer fewer dots.

Each coverage map is a darkness map for :class:`~lbganim.stipple.Stippler` (its own dot
count follows from its ink), so each layer's tone is the black engine's tone.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from .. import params as P
from ..errors import LbganimError
from ..params import option
from ..io.image import to_rgb

CMYK = (("cyan", "#00ffff"), ("magenta", "#ff00ff"), ("yellow", "#ffff00"), ("black", "#000000"))


@P.register
@dataclass(frozen=True)
class ColourParams(P.ParamGroup):
    """Colour stippling: inks, separation, layering."""

    section = "colour"
    colors: str = option("black", choices=("black", "cmyk"),
                         help="inks: black (grey stipple) or cmyk (cyan, magenta, yellow, black with "
                              "grey-component replacement); see --palette for any pens")
    palette: str | None = option(None, help="comma-separated pen colours as hex, e.g. '#1f77b4,#d62728,"
                                            "#000000' (one stippled layer per pen; overrides --colors)")
    gcr: float = option(1.0, lo=0.0, hi=1.0, help="grey-component replacement of cmyk: share of the common "
                                                  "grey printed in black")
    ink_cost: float = option(0.002, lo=0.0, hi=1.0,
                             help="palette separation: cost per unit of coverage (prefers fewer dots)")
    multiclass: int = option(0, lo=0, hi=100,
                             help="multi-class relaxation iterations after stippling: each dot moves halfway "
                                  "between its own ink's cell centroid and its cell centroid among all inks' "
                                  "dots, keeping inks apart (0: inks placed independently)")
    overlap: bool = option(True, help="stipple each ink's coverage through the measured coverage curve of "
                                      "LBG dots, so dark areas, where dots overlap, reach their coverage")

    def _check_together(self):
        if self.palette is not None:
            parse_palette(self.palette)

    @property
    def is_colour(self) -> bool:
        return self.palette is not None or self.colors != "black"

    def inks(self) -> list[tuple[str, str]]:
        """(name, #rrggbb) of every ink, in layer order."""
        if self.palette is not None:
            return [(h, h) for h in (_hex(c) for c in _split(self.palette))]
        if self.colors == "cmyk":
            return list(CMYK)
        return [("black", "#000000")]


_HEX = re.compile(r"#?([0-9a-fA-F]{6}|[0-9a-fA-F]{3})")


def _split(text: str) -> list[str]:
    return [c.strip() for c in str(text).split(",")]


def _hex(c: str) -> str:
    m = _HEX.fullmatch(c)
    if not m:
        raise LbganimError(f"malformed colour {c!r} in the palette (use hex: #rrggbb or #rgb)")
    h = m.group(1).lower()
    if len(h) == 3:
        h = "".join(ch * 2 for ch in h)
    return "#" + h


def parse_palette(text: str) -> np.ndarray:
    """float64 (K, 3) sRGB colours in [0, 1] of a comma-separated hex list."""
    items = _split(text)
    if not text or not str(text).strip() or all(not c for c in items):
        raise LbganimError("the palette is empty: give one or more hex colours, e.g. '#00ffff,#000000'")
    if any(not c for c in items):
        raise LbganimError(f"the palette {text!r} has an empty entry")
    from ..limits import MAX_INKS

    if len(items) > MAX_INKS:
        raise LbganimError(f"the palette has {len(items):,} colours, more than {MAX_INKS} pens (each "
                           "pen is its own stippling and the separation grows with their square)")
    cols = [_hex(c) for c in items]
    if len(set(cols)) != len(cols):
        raise LbganimError(f"the palette {text!r} names a colour twice")
    if "#ffffff" in cols:
        raise LbganimError("a white pen leaves no mark on white paper: remove #ffffff from the palette")
    return np.array([[int(h[i:i + 2], 16) / 255.0 for i in (1, 3, 5)] for h in cols])


# -- colour spaces ----------------------------------------------------------------------
def srgb_to_linear(c):
    c = np.asarray(c, np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c):
    c = np.clip(np.asarray(c, np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def lab(rgb_linear) -> np.ndarray:
    """CIE L*a*b* (D65) of linear sRGB (..., 3)."""
    m = np.array([[0.4124564, 0.3575761, 0.1804375],
                  [0.2126729, 0.7151522, 0.0721750],
                  [0.0193339, 0.1191920, 0.9503041]])
    xyz = np.asarray(rgb_linear, np.float64) @ m.T / np.array([0.95047, 1.0, 1.08883])
    f = np.where(xyz > (6 / 29) ** 3, np.cbrt(xyz), xyz / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])], -1)


def ciede2000(lab1, lab2) -> np.ndarray:
    """CIEDE2000 colour difference (Sharma, Wu and Dalal 2005) of L*a*b* arrays (..., 3)."""
    L1, a1, b1 = np.moveaxis(np.asarray(lab1, np.float64), -1, 0)
    L2, a2, b2 = np.moveaxis(np.asarray(lab2, np.float64), -1, 0)
    C1, C2 = np.hypot(a1, b1), np.hypot(a2, b2)
    Cm = 0.5 * (C1 + C2)
    G = 0.5 * (1 - np.sqrt(Cm ** 7 / (Cm ** 7 + 25.0 ** 7)))
    a1p, a2p = (1 + G) * a1, (1 + G) * a2
    C1p, C2p = np.hypot(a1p, b1), np.hypot(a2p, b2)
    h1p = np.degrees(np.arctan2(b1, a1p)) % 360
    h2p = np.degrees(np.arctan2(b2, a2p)) % 360
    dLp = L2 - L1
    dCp = C2p - C1p
    dh = h2p - h1p
    dh = np.where(dh > 180, dh - 360, np.where(dh < -180, dh + 360, dh))
    dh = np.where(C1p * C2p == 0, 0.0, dh)
    dHp = 2 * np.sqrt(C1p * C2p) * np.sin(np.radians(dh / 2))
    Lm = 0.5 * (L1 + L2)
    Cmp = 0.5 * (C1p + C2p)
    hs = h1p + h2p
    hm = np.where(C1p * C2p == 0, hs,
                  np.where(np.abs(h1p - h2p) <= 180, hs / 2, np.where(hs < 360, (hs + 360) / 2, (hs - 360) / 2)))
    T = (1 - 0.17 * np.cos(np.radians(hm - 30)) + 0.24 * np.cos(np.radians(2 * hm))
         + 0.32 * np.cos(np.radians(3 * hm + 6)) - 0.20 * np.cos(np.radians(4 * hm - 63)))
    dtheta = 30 * np.exp(-(((hm - 275) / 25) ** 2))
    Rc = 2 * np.sqrt(Cmp ** 7 / (Cmp ** 7 + 25.0 ** 7))
    Sl = 1 + 0.015 * (Lm - 50) ** 2 / np.sqrt(20 + (Lm - 50) ** 2)
    Sc = 1 + 0.045 * Cmp
    Sh = 1 + 0.015 * Cmp * T
    Rt = -np.sin(np.radians(2 * dtheta)) * Rc
    return np.sqrt((dLp / Sl) ** 2 + (dCp / Sc) ** 2 + (dHp / Sh) ** 2 + Rt * (dCp / Sc) * (dHp / Sh))


# -- separation -------------------------------------------------------------------------
def separate_cmyk(rgb, gcr: float = 1.0) -> np.ndarray:
    """float32 (4, H, W) coverages of cyan, magenta, yellow, black for sRGB (H, W, 3).

    Black takes ``gcr`` of the common darkness 1 - max(R, G, B) (linear light); then
    each colour ink solves its channel exactly: R = (1 - c)(1 - k).
    """
    lin = srgb_to_linear(rgb)
    k = gcr * (1.0 - lin.max(axis=-1))
    rest = 1.0 - k
    with np.errstate(divide="ignore", invalid="ignore"):
        cmy = np.where(rest[..., None] > 1e-9, 1.0 - lin / rest[..., None], 0.0)
    out = np.concatenate([np.moveaxis(cmy, -1, 0), k[None]], 0)
    return np.ascontiguousarray(np.clip(out, 0.0, 1.0), dtype=np.float32)


def separate(rgb, inks, *, ink_cost: float = 0.002, iterations: int = 60) -> np.ndarray:
    """float32 (K, H, W) coverages of any inks (K, 3 sRGB) for sRGB (H, W, 3).

    Minimises sum over channels w_c (prod_k (1 - a_k (1 - c_k)) - t_c)^2 + ink_cost * sum a_k
    over a in [0, 1]^K per pixel (linear light, w_c the eye's sensitivity, see
    :mod:`lbganim.kernels.separate`), computed once per distinct colour at 6 bits a channel.
    """
    return PaletteTable(inks, ink_cost=ink_cost, iterations=iterations)(rgb)


class PaletteTable:
    """The palette separation of :func:`separate` on a grid of 6-bit colours, each grid
    colour solved the first time it is seen and kept (the frames of a video share most of
    their colours), then corrected to each pixel's exact colour to first order (the
    grid's step, 1/63 in sRGB, is up to 0.013 of coverage)."""

    def __init__(self, inks, *, ink_cost: float = 0.002, iterations: int = 60):
        self.absorb = 1.0 - srgb_to_linear(np.asarray(inks, np.float64))
        self.cost, self.iterations = float(ink_cost), int(iterations)
        k = len(self.absorb)
        # the solved colours only (a picture has some 10^4 of the 2^18): their row, or -1
        self.slot = np.full(64 ** 3, -1, np.int64)
        self.table = np.zeros((0, k), np.float32)
        self.sens = np.zeros((0, k, 3), np.float32)
        self.grid = srgb_to_linear(np.arange(64) / 63.0)

    def __call__(self, rgb) -> np.ndarray:
        c = np.asarray(rgb, np.float64).reshape(-1, 3)
        q = np.clip(np.round(c * 63), 0, 63).astype(np.int64)
        key = (q[:, 0] * 64 + q[:, 1]) * 64 + q[:, 2]
        uniq = np.unique(key)
        new = uniq[self.slot[uniq] < 0]
        if len(new):
            tq = self.grid[np.stack([new // 4096, (new // 64) % 64, new % 64], -1)]
            a, da = _solve(tq, self.absorb, self.cost, self.iterations, sensitivity=True)
            self.slot[new] = len(self.table) + np.arange(len(new))
            self.table = np.concatenate([self.table, a.astype(np.float32)])
            self.sens = np.concatenate([self.sens, da.astype(np.float32)])
        row = self.slot[key]
        d = srgb_to_linear(np.clip(c, 0.0, 1.0)) - self.grid[q]
        a = self.table[row] + np.einsum("nkc,nc->nk", self.sens[row], d.astype(np.float32))
        h, w = np.shape(rgb)[:2]
        return np.ascontiguousarray(np.clip(a, 0.0, 1.0).T.reshape(-1, h, w), dtype=np.float32)


def _solve(target, absorb, cost, iterations, sensitivity=False):
    """Coverages (M, K) for linear targets (M, 3) and ink absorptions (K, 3): the
    perceptually weighted least squares of :mod:`lbganim.kernels.separate` (and, with
    ``sensitivity``, their derivatives (M, K, 3) by the target)."""
    from ..kernels.separate import palette_coverages

    target = np.ascontiguousarray(target, np.float64)
    out = np.empty((len(target), len(absorb)))
    sens = np.empty((len(target), len(absorb), 3))
    palette_coverages(target, np.ascontiguousarray(absorb, np.float64), float(cost), int(iterations), out, sens)
    return (out, sens) if sensitivity else out


def coverages(rgb, params: ColourParams, table: PaletteTable | None = None) -> np.ndarray:
    """float32 (K, H, W) coverage of each ink of ``params`` (``table``: a palette's kept
    separations, see :class:`PaletteTable`)."""
    if params.palette is None and params.colors == "cmyk":
        return separate_cmyk(rgb, params.gcr)
    if table is not None:
        return table(rgb)
    return separate(rgb, parse_palette(",".join(c for _, c in params.inks())), ink_cost=params.ink_cost)


#: share of the density floor each ink other than the floor's ink keeps (all of them
#: together at most :data:`TOKEN_FLOOR_TOTAL`): enough to keep its cells bounded where
#: it has nothing to print, few enough that white paper's floor dots are the floor ink's.
TOKEN_FLOOR = 0.01
TOKEN_FLOOR_TOTAL = 0.1


def floor_ink(cparams: ColourParams) -> int:
    """Index of the ink that carries the density floor: the darkest, lowest luminance
    (CIE Y of its linear sRGB colour), ties to the least chroma (CIE L*a*b*), then to
    the first; black in CMYK."""
    cols = parse_palette(",".join(c for _, c in cparams.inks()))
    lin = srgb_to_linear(cols)
    y = lin @ np.array([0.2126729, 0.7151522, 0.0721750])
    ab = lab(lin)[:, 1:]
    chroma = np.hypot(ab[:, 0], ab[:, 1])
    return int(np.lexsort((np.arange(len(cols)), np.round(chroma, 9), np.round(y, 12)))[0])


def ink_floors(cparams: ColourParams, dparams) -> np.ndarray:
    """float64 (K,) darkness floor of each ink, summing to the density epsilon: each
    ink but :func:`floor_ink`'s keeps ``TOKEN_FLOOR`` of it (at most
    ``TOKEN_FLOOR_TOTAL`` over them all), the floor ink the rest."""
    k = len(cparams.inks())
    token = min(TOKEN_FLOOR, TOKEN_FLOOR_TOTAL / (k - 1)) if k > 1 else 0.0
    out = np.full(k, dparams.epsilon * token)
    out[floor_ink(cparams)] = dparams.epsilon * (1.0 - token * (k - 1))
    return out


def ink_darkness(coverage, cparams: ColourParams, dparams, k: int) -> np.ndarray:
    """The darkness map (float32 (H, W), C-contiguous) ink ``k``'s coverage is stippled
    over: raised to the density gamma, through the overlap curve (:func:`compensate`) and
    floored at its share of the density epsilon (:func:`ink_floors`).

    The floor keeps every cell bounded where an ink has nothing to print. White paper
    gets the floor dots of one black stipple, nearly all in the darkest ink: one floor
    per ink was a speckle of every colour, and even an equal share of one floor made
    three quarters of a CMYK stipple's dots on white paper cyan, magenta and yellow."""
    rho = np.power(coverage, np.float32(dparams.gamma)) if dparams.gamma != 1.0 else coverage
    rho = compensate(rho) if cparams.overlap else rho
    floor = np.float32(ink_floors(cparams, dparams)[k])
    return np.ascontiguousarray(np.maximum(rho, floor), dtype=np.float32)


#: coverage that LBG dots reach (rendered, overlaps counted once) for a flat darkness:
#: measured with 2.5 px dots on 64 x 64 patches (4 px dots agree within 0.02). Beyond
#: about 0.7 the dots of a cell-sized ink overlap and coverage falls behind the darkness.
_DARKNESS = np.array([0.0, 0.3, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 1.0, 1.1, 1.2, 1.4, 1.7])
_COVERAGE = np.array([0.0, 0.3098, 0.5253, 0.6175, 0.7103, 0.779, 0.8375, 0.8625, 0.8818, 0.9116,
                      0.9378, 0.9676, 1.0])


def compensate(coverage) -> np.ndarray:
    """The darkness to stipple so the dots cover ``coverage`` (the measured curve inverted)."""
    a = np.asarray(coverage, np.float32)
    return np.interp(a, _COVERAGE, _DARKNESS).astype(np.float32)


# -- drawing ----------------------------------------------------------------------------
def _rgb(hexcolour: str) -> np.ndarray:
    return parse_palette(hexcolour)[0]


def reflectance(coverage, inks) -> np.ndarray:
    """Linear (H, W, 3) reflectance of ink coverages (K, H, W) under the filter model."""
    absorb = 1.0 - srgb_to_linear(np.asarray(inks, np.float64))
    out = np.ones(np.shape(coverage)[1:] + (3,))
    for a, ab in zip(coverage, absorb):
        out *= 1.0 - np.asarray(a, np.float64)[..., None] * ab
    return out


# -- gamut ------------------------------------------------------------------------------
#: mean CIEDE2000 between a picture and the reflectance of its separation (before any
#: stippling) above which the inks are said not to reproduce it. Measured on hopper, a
#: road and two street frames, a grey and a yellow ramp: CMYK 0.00, a CMY or CMYK palette
#: 0.0-0.8, red/green/blue/black pens 0.2-1.5 (the yellow ramp 26), muted tab10 pens with
#: black 0.2-4.7; black alone 10-14 on colour photographs (0.0-0.6 on grey or near-grey
#: pictures), cyan/magenta/black 0.5-6.3 (the yellow ramp 51), brown and black 11.
#: A stipple itself scores 3-5 (README), so above 5 the inks at least double that.
GAMUT_WARN = 5.0


def gamut_error(image, cparams: ColourParams, table: PaletteTable | None = None,
                max_side: int = 256) -> float:
    """Mean CIEDE2000 of ``image`` against the best reproduction its inks allow (the
    reflectance of the separation under the filter model), on a copy at most
    ``max_side`` pixels on its longer side."""
    import cv2

    rgb = to_rgb(image)
    h, w = rgb.shape[:2]
    if max(h, w) > max_side:
        f = max_side / max(h, w)
        rgb = cv2.resize(rgb, (max(1, round(w * f)), max(1, round(h * f))), interpolation=cv2.INTER_AREA)
    inks = parse_palette(",".join(c for _, c in cparams.inks()))
    out = reflectance(coverages(rgb, cparams, table), inks)
    return float(ciede2000(lab(srgb_to_linear(rgb)), lab(out)).mean())


def gamut_warning(image, cparams: ColourParams, table: PaletteTable | None = None) -> str | None:
    """One line saying that the inks cannot reproduce ``image`` well, or None."""
    err = gamut_error(image, cparams, table)
    if err <= GAMUT_WARN:
        return None
    names = ",".join(c for _, c in cparams.inks())
    return (f"the inks {names} cannot reproduce this picture's colours: the best separation "
            f"is off by a mean CIEDE2000 of {err:.1f} (over {GAMUT_WARN:g}) before stippling; "
            f"add inks of the missing hues or use --colors cmyk")


