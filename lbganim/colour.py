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

from . import params as P
from .errors import LbganimError
from .params import option
from .image import to_rgb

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
    ink_cost: float = option(0.02, lo=0.0, hi=1.0,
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


def separate(rgb, inks, *, ink_cost: float = 0.02, iterations: int = 60) -> np.ndarray:
    """float32 (K, H, W) coverages of any inks (K, 3 sRGB) for sRGB (H, W, 3).

    Minimises sum over channels (prod_k (1 - a_k (1 - c_k)) - t)^2 + ink_cost * sum a_k
    over a in [0, 1]^K per pixel (projected Gauss-Newton, linear light), computed once
    per distinct colour at 6 bits a channel.
    """
    q = np.clip(np.round(np.asarray(rgb, np.float64).reshape(-1, 3) * 63), 0, 63).astype(np.int64)
    key = (q[:, 0] * 64 + q[:, 1]) * 64 + q[:, 2]
    uniq, inv = np.unique(key, return_inverse=True)
    tq = srgb_to_linear(np.stack([uniq // 4096, (uniq // 64) % 64, uniq % 64], -1) / 63.0)
    a = _solve(tq, 1.0 - srgb_to_linear(np.asarray(inks, np.float64)), ink_cost, iterations)
    h, w = np.shape(rgb)[:2]
    return np.ascontiguousarray(a[inv.reshape(-1)].T.reshape(-1, h, w), dtype=np.float32)


def _solve(target, absorb, cost, iterations):
    """Coverages (M, K) for linear targets (M, 3) and ink absorptions (K, 3)."""
    m, k = len(target), len(absorb)
    a = np.full((m, k), 0.0)
    # start: the darkest need, shared by the inks' absorption
    a += np.clip((1.0 - target.min(axis=1))[:, None], 0, 1) * 0.5
    lam = 1e-3
    for _ in range(iterations):
        f = 1.0 - a[:, :, None] * absorb[None]            # (M, K, 3) each ink's factor
        R = np.prod(f, axis=1)                            # (M, 3)
        r = R - target
        with np.errstate(divide="ignore", invalid="ignore"):
            J = -absorb[None] * np.where(f > 1e-12, R[:, None, :] / f, 0.0)  # dR/da (M, K, 3)
        g = np.einsum("mkc,mc->mk", J, r) + 0.5 * cost
        H = np.einsum("mkc,mlc->mkl", J, J) + lam * np.eye(k)[None]
        step = np.linalg.solve(H, g[..., None])[..., 0]
        a = np.clip(a - step, 0.0, 1.0)
    return a


def coverages(rgb, params: ColourParams) -> np.ndarray:
    """float32 (K, H, W) coverage of each ink of ``params``."""
    if params.palette is None and params.colors == "cmyk":
        return separate_cmyk(rgb, params.gcr)
    return separate(rgb, parse_palette(",".join(c for _, c in params.inks())), ink_cost=params.ink_cost)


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


def dot_coverage(res, scale=1.0, dot_scale=1.0) -> np.ndarray:
    """float32 (H', W') share of each pixel under a layer's dots (overlaps counted once)."""
    from .render import raster

    img = raster(res.xy, res.diameter, res.width, res.height, scale=scale, dot_scale=dot_scale)
    return 1.0 - img.astype(np.float32) / 255.0


def render(layers, inks, *, scale=1.0, dot_scale=1.0) -> np.ndarray:
    """uint8 (H', W', 3) sRGB picture of the layers' dots in their ink colours."""
    cov = np.stack([dot_coverage(r, scale, dot_scale) for r in layers])
    rgb = linear_to_srgb(reflectance(cov, inks))
    return (rgb * 255.0 + 0.5).astype(np.uint8)


# -- stippling --------------------------------------------------------------------------
@dataclass
class ColourResult:
    """Each ink's stipple (a :class:`~lbganim.stipple.Result`), its name, colour and coverage map."""

    layers: list
    names: list
    colours: list
    coverage: np.ndarray

    @property
    def inks(self) -> np.ndarray:
        return np.array([_rgb(c) for c in self.colours])


def stipple_colour(image, cparams: ColourParams, sparams=None, dparams=None, *,
                   callback=None) -> ColourResult:
    """Stipple an RGB image: separate into ink coverages, one LBG stipple per ink.

    Each layer is a :class:`~lbganim.stipple.Stippler` run over its coverage (floored at
    the density epsilon, raised to the density gamma) with its own seed.
    """
    from .params import DensityParams, StippleParams
    from .stipple import Stippler

    sparams = sparams or StippleParams()
    dparams = dparams or DensityParams()
    if dparams.invert:
        raise LbganimError("--invert does not apply to colour stippling (inks darken white paper)")
    rgb = to_rgb(image)
    cov = coverages(rgb, cparams)
    names, colours = zip(*cparams.inks())
    layers = []
    for k, a in enumerate(cov):
        rho = np.power(a, np.float32(dparams.gamma)) if dparams.gamma != 1.0 else a
        rho = compensate(rho) if cparams.overlap else rho
        rho = np.ascontiguousarray(np.maximum(rho, np.float32(dparams.epsilon)), dtype=np.float32)
        st = Stippler(rho, sparams.replace(seed=(sparams.seed + 7919 * k) % 2**63))
        st.run(callback=callback)
        layers.append(st)
    if cparams.multiclass:
        relax_classes(layers, cparams.multiclass)
    return ColourResult([st.result() for st in layers], list(names), list(colours), cov)


def relax_classes(stipplers, iterations: int, weight: float = 0.5) -> None:
    """Multi-class Lloyd relaxation (after Wei 2010): each dot moves to the blend of its
    own ink's cell centroid (its tone) and its cell centroid in the diagram of all inks'
    dots over the summed darkness (distance from the other inks' dots). No dot is added
    or removed, so each ink keeps its dot count and ink."""
    from .kernels.voronoi import AREA, CX, CY
    from .stipple import Stippler

    union = Stippler(np.ascontiguousarray(sum(st.rho for st in stipplers), dtype=np.float32),
                     stipplers[0].params)
    for _ in range(iterations):
        counts = [len(st.xy) for st in stipplers]
        union.set_points(np.concatenate([st.xy for st in stipplers]))
        us = union.compute_stats()
        if len(us) != sum(counts):  # set_points dropped a point outside: skip
            return
        start = 0
        for st, n in zip(stipplers, counts):
            own = st.compute_stats()
            xy = (1 - weight) * own[:, [CX, CY]] + weight * us[start:start + n][:, [CX, CY]]
            empty = (own[:, AREA] <= 0) | (us[start:start + n, AREA] <= 0)
            xy[empty] = st.xy[empty]
            st.set_points(xy, st.ids, st.next_id)
            start += n


def quality(image, result: ColourResult, *, sigma_spacings: float = 2.0) -> dict:
    """Tone error per layer and mean CIEDE2000 of input vs output, blurred.

    The blur is a Gaussian of ``sigma_spacings`` dot spacings (median nearest-neighbour
    distance of all inks' dots together); tone error per layer: mean |blurred dot
    coverage - blurred coverage map| at twice that layer's own spacing.
    """
    import cv2

    from .metrics.coherence import spacing

    rgb = to_rgb(image)
    inks = result.inks
    cov = np.stack([dot_coverage(r) for r in result.layers])
    tone = []
    for r, c, want in zip(result.layers, cov, result.coverage):
        s = max(2.0 * spacing(r.xy), 1.0) if len(r.xy) > 1 else 1.0
        tone.append(float(np.mean(np.abs(cv2.GaussianBlur(c, (0, 0), s) - cv2.GaussianBlur(want, (0, 0), s)))))
    allxy = np.concatenate([r.xy for r in result.layers])
    sig = max(sigma_spacings * spacing(allxy), 1.0)
    out = reflectance(cov, inks)
    blur = lambda x: cv2.GaussianBlur(x.astype(np.float32), (0, 0), sig).astype(np.float64)  # noqa: E731
    de = ciede2000(lab(blur(srgb_to_linear(rgb))), lab(blur(out)))
    # the same at twice the median spacing of the inks taken one at a time
    sig_ink = max(sigma_spacings * float(np.median([spacing(r.xy) for r in result.layers if len(r.xy) > 1])), 1.0)
    blur2 = lambda x: cv2.GaussianBlur(x.astype(np.float32), (0, 0), sig_ink).astype(np.float64)  # noqa: E731
    de2 = ciede2000(lab(blur2(srgb_to_linear(rgb))), lab(blur2(out)))
    return dict(tone_error=tone, ciede2000=float(de.mean()), sigma=sig, ciede2000_ink=float(de2.mean()),
                sigma_ink=sig_ink, dots=[len(r) for r in result.layers])


# -- output -----------------------------------------------------------------------------
def svg(result: ColourResult, *, dot_scale=1.0, title="lbganim colour stipple") -> str:
    """SVG text: one Inkscape layer per ink, one filled circle per dot, in pixel units.

    Inks multiply (``mix-blend-mode: multiply``) so overlaps look as on paper.
    """
    r0 = result.layers[0]
    w, h = r0.width, r0.height
    parts = [f'<?xml version="1.0" encoding="UTF-8"?>\n'
             f'<svg xmlns="http://www.w3.org/2000/svg" '
             f'xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" version="1.1" '
             f'width="{w}" height="{h}" viewBox="0 0 {w} {h}">\n<title>{title}</title>\n'
             f'<rect width="{w}" height="{h}" fill="white"/>\n']
    for k, (res, name, col) in enumerate(zip(result.layers, result.names, result.colours), 1):
        rad = np.asarray(res.diameter, np.float64) * 0.5 * dot_scale
        parts.append(f'<g inkscape:groupmode="layer" inkscape:label="{k} {name}" id="layer{k}" '
                     f'fill="{col}" style="mix-blend-mode:multiply">\n')
        parts.append("".join(f'<circle cx="{x:.3f}" cy="{y:.3f}" r="{q:.3f}"/>\n'
                             for (x, y), q in zip(res.xy.tolist(), rad.tolist())))
        parts.append("</g>\n")
    return "".join(parts) + "</svg>\n"


def save_points(path, result: ColourResult) -> None:
    """One points file for all inks: the contract's fields over all dots, plus ``ink``
    (int64 (N,), the layer of each dot) and ``inks`` (str (K,), each layer's #rrggbb).
    Ids are made unique across layers by an offset per layer (``ink_id_offset``)."""
    from .io.points import save_points as save

    xy, d, ids, ink, offsets = [], [], [], [], []
    off = 0
    for k, r in enumerate(result.layers):
        xy.append(r.xy)
        d.append(r.diameter)
        ids.append(r.id + off)
        ink.append(np.full(len(r), k, np.int64))
        offsets.append(off)
        off += int(r.next_id)
    r0 = result.layers[0]
    save(path, np.concatenate(xy), np.concatenate(d), np.concatenate(ids), r0.width, r0.height,
         next_id=off, ink=np.concatenate(ink), inks=np.array(result.colours),
         ink_id_offset=np.array(offsets, np.int64))


class ColourAnimator:
    """Coherent colour animation: one :class:`~lbganim.animate.Animator` per ink, all fed
    the same optical flow (computed once per frame from the grey frames), so every ink's
    dots travel with the content together and scene cuts are found alike in every layer.

    ``frame(index, rgb)`` returns one :class:`~lbganim.animate.FrameResult` per ink.
    """

    def __init__(self, cparams: ColourParams, stipple, density, animate, flow):
        from .animate import Animator

        if density.invert:
            raise LbganimError("--invert does not apply to colour stippling (inks darken white paper)")
        self.cp, self.dp, self.flow = cparams, density, flow
        self.names, self.colours = (list(x) for x in zip(*cparams.inks()))
        self.animators = [Animator(stipple.replace(seed=(stipple.seed + 7919 * k) % 2**63), density,
                                   animate, flow) for k in range(len(self.names))]
        self.prev_grey = None

    def frame(self, index: int, frame) -> list:
        import cv2

        from .animate import Prepared

        rgb = to_rgb(frame)
        cov = coverages(rgb, self.cp)
        grey = np.ascontiguousarray(cv2.cvtColor((rgb * 255 + 0.5).astype(np.uint8), cv2.COLOR_RGB2GRAY))
        flow = None
        if self.prev_grey is not None and getattr(self.flow, "needs_frames", True):
            flow = self.flow(self.prev_grey, grey, index - 1)
        self.prev_grey = grey
        out = []
        for a, c in zip(self.animators, cov):
            rho = np.power(c, np.float32(self.dp.gamma)) if self.dp.gamma != 1.0 else c
            rho = compensate(rho) if self.cp.overlap else rho
            rho = np.ascontiguousarray(np.maximum(rho, np.float32(self.dp.epsilon)), dtype=np.float32)
            out.append(a.frame(index, prepared=Prepared(rho, grey, flow)))
        return out
