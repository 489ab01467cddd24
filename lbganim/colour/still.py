"""Colour stills: every ink stippled by LBG on its own coverage map, relaxed together,
drawn subtractively (raster and SVG) and saved as one points file."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import LbganimError
from ..io.image import to_rgb
from .separation import (ColourParams, _rgb, ciede2000, coverages, ink_darkness, lab, linear_to_srgb,
                         reflectance, srgb_to_linear)


def dot_coverage(res, scale=1.0, dot_scale=1.0, style=None, layer=0) -> np.ndarray:
    """float32 (H', W') share of each pixel under a layer's dots (overlaps counted once);
    ``style``: a :class:`lbganim.styles.Style` (None: round dots)."""
    from ..render import raster

    img = raster(res.xy, res.diameter, res.width, res.height, scale=scale, dot_scale=dot_scale,
                 style=style, ids=getattr(res, "id", None), layer=layer)
    return 1.0 - img.astype(np.float32) / 255.0


def render(layers, inks, *, scale=1.0, dot_scale=1.0, style=None) -> np.ndarray:
    """uint8 (H', W', 3) sRGB picture of the layers' dots in their ink colours."""
    cov = np.stack([dot_coverage(r, scale, dot_scale, style, k) for k, r in enumerate(layers)])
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


def ink_params(sparams, k: int):
    """The stipple parameters of ink ``k``: its own seed, so the inks' dots differ."""
    return sparams.replace(seed=(sparams.seed + 7919 * k) % 2**63)


def ink_points(total: int, masses) -> list[int]:
    """``total`` dots split over the inks in proportion to their ink (``masses``, each
    ink's summed darkness), by largest remainders, at least one an ink: the counts add
    up to ``total``. Refuses fewer dots than inks."""
    m = np.maximum(np.asarray(masses, np.float64), 0.0)
    k = len(m)
    if total < k:
        raise LbganimError(f"--points {total} is fewer than the {k} inks (at least one dot an ink)")
    share = m / m.sum() if m.sum() > 0 else np.full(k, 1.0 / k)
    # one dot an ink first, the rest by share
    want = 1.0 + (total - k) * share
    n = np.floor(want).astype(np.int64)
    rest = total - int(n.sum())
    n[np.argsort(-(want - n), kind="stable")[:rest]] += 1
    return n.tolist()


def ink_layers(rgb, cparams: ColourParams, sparams, dparams):
    """(coverages, darkness maps, dot counts, names, colours) of the inks of an RGB picture,
    as :func:`stipple_colour` stipples them: each ink's darkness (:func:`~.separation.ink_darkness`),
    a dot count split by :func:`ink_points` (0s without ``sparams.points``), and every ink's
    dot count checked before any is stippled."""
    from ..limits import check_dots

    if dparams.invert:
        raise LbganimError("--invert does not apply to colour stippling (inks darken white paper)")
    cov = coverages(rgb, cparams)
    names, colours = zip(*cparams.inks())
    rho = [ink_darkness(a, cparams, dparams, k) for k, a in enumerate(cov)]
    counts = ink_points(sparams.points, [r.sum(dtype=np.float64) for r in rho]) \
        if sparams.points else [0] * len(rho)
    h, w = rho[0].shape
    for r, n, name in zip(rho, counts, names):
        check_dots(sparams.replace(points=n), w, h, float(r.sum(dtype=np.float64)), what=f"the {name} ink")
    return cov, rho, counts, list(names), list(colours)


def stipple_colour(image, cparams: ColourParams, sparams=None, dparams=None, *,
                   size_map=None, callback=None) -> ColourResult:
    """Stipple an RGB image: separate into ink coverages, one LBG stipple per ink.

    Each layer is a :class:`~lbganim.stipple.Stippler` run over its coverage (raised to the
    density gamma, floored at its share of the density epsilon, :func:`~.separation.ink_floors`)
    with its own seed. A dot count
    (``sparams.points``) is the total over the inks, split by :func:`ink_points`;
    ``size_map`` float32 (H, W) is the 'map' size model's map, shared by every ink.
    """
    from ..params import DensityParams, StippleParams
    from ..stipple import Stippler

    sparams = sparams or StippleParams()
    dparams = dparams or DensityParams()
    if sparams.size_model == "map" and size_map is None:
        raise LbganimError("size model 'map' needs a size map (stipple.size_map)")
    cov, rho, counts, names, colours = ink_layers(to_rgb(image), cparams, sparams, dparams)
    layers = []
    for k, (r, n) in enumerate(zip(rho, counts)):
        st = Stippler(r, ink_params(sparams, k).replace(points=n),
                      size_map=size_map if sparams.size_model == "map" else None)
        st.run(callback=callback)
        layers.append(st)
    if cparams.multiclass:
        relax_classes(layers, cparams.multiclass)
    return ColourResult([st.result() for st in layers], names, colours, cov)


def relax_classes(stipplers, iterations: int, weight: float = 0.5) -> None:
    """Multi-class Lloyd relaxation (after Wei 2010): each dot moves to the blend of its
    own ink's cell centroid (its tone) and its cell centroid in the diagram of all inks'
    dots over the summed darkness (distance from the other inks' dots). No dot is added
    or removed, so each ink keeps its dot count and ink."""
    from ..kernels.voronoi import AREA, CX, CY
    from ..stipple import Stippler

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

    from ..metrics.coherence import spacing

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


def blur_sigma(height, width) -> float:
    """The colour metric's blur: 1 % of the shorter side, at least 2 px."""
    return max(0.01 * min(height, width), 2.0)


def photo_error(image, result: ColourResult, *, code_values: bool = False) -> float:
    """Mean CIEDE2000 between a picture and its colour stipple, both blurred with a
    Gaussian of :func:`blur_sigma` (docs/plotters-colour.md, "How colour is measured").

    The blur averages in linear light, as ink dots seen from afar do: that is the
    contract. ``code_values``: blur the sRGB code values instead, for comparison only;
    it cannot score a stipple that is right in light well (a flat grey v is covered
    1 - lin(v) by the dots, a code-value blur wants 1 - v).
    """
    import cv2

    rgb = to_rgb(image)
    cov = np.stack([dot_coverage(r) for r in result.layers])
    out = reflectance(cov, result.inks)  # linear light
    sig = blur_sigma(*rgb.shape[:2])

    def blur(x):
        return cv2.GaussianBlur(np.asarray(x, np.float32), (0, 0), sig).astype(np.float64)

    if code_values:
        a = srgb_to_linear(np.clip(blur(rgb), 0.0, 1.0))
        b = srgb_to_linear(np.clip(blur(linear_to_srgb(out)), 0.0, 1.0))
    else:
        a, b = blur(srgb_to_linear(rgb)), blur(out)
    return float(ciede2000(lab(a), lab(b)).mean())


# -- output -----------------------------------------------------------------------------
def svg(result: ColourResult, *, dot_scale=1.0, title="lbganim colour stipple", style=None) -> str:
    """SVG text: one Inkscape layer per ink, one filled circle per dot, in pixel units.

    Inks multiply (``mix-blend-mode: multiply``) so overlaps look as on paper.
    """
    from ..render import xml_text

    r0 = result.layers[0]
    w, h = r0.width, r0.height
    parts = [f'<?xml version="1.0" encoding="UTF-8"?>\n'
             f'<svg xmlns="http://www.w3.org/2000/svg" '
             f'xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" version="1.1" '
             + ('xmlns:xlink="http://www.w3.org/1999/xlink" ' if style is not None else "") +
             f'width="{w}" height="{h}" viewBox="0 0 {w} {h}">\n<title>{xml_text(title)}</title>\n'
             f'<rect width="{w}" height="{h}" fill="white"/>\n']
    for k, (res, name, col) in enumerate(zip(result.layers, result.names, result.colours), 1):
        rad = np.asarray(res.diameter, np.float64) * 0.5 * dot_scale
        parts.append(f'<g inkscape:groupmode="layer" inkscape:label="{k} {name}" id="layer{k}" '
                     f'fill="{col}" style="mix-blend-mode:multiply">\n')
        if style is not None:  # the layer's shapes (lbganim.styles)
            parts.extend(style.svg_body(res.xy, res.diameter, w, h, ids=getattr(res, "id", None),
                                        dot_scale=dot_scale, layer=k))
            parts.append("</g>\n")
            continue
        parts.append("".join(f'<circle cx="{x:.3f}" cy="{y:.3f}" r="{q:.3f}"/>\n'
                             for (x, y), q in zip(res.xy.tolist(), rad.tolist())))
        parts.append("</g>\n")
    return "".join(parts) + "</svg>\n"


def save_points(path, result: ColourResult) -> None:
    """One points file for all inks: the contract's fields over all dots, plus ``ink``
    (int64 (N,), the layer of each dot) and ``inks`` (str (K,), each layer's #rrggbb).
    Ids are made unique across layers by an offset per layer (``ink_id_offset``)."""
    from ..io.points import save_points as save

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


def split_points(points: dict) -> list[dict]:
    """A colour points file (:func:`save_points`, or a colour video's frame) split back into
    one dict per ink: ``xy``, ``diameter``, ``id`` (the layer's own ids, its
    ``ink_id_offset`` taken off) and, for a video frame, that ink's saved animation state
    (the arrays stored as ``ink{k}_NAME``, under ``NAME``)."""
    inks = np.asarray(points["inks"])
    which = np.asarray(points["ink"])
    offsets = np.asarray(points.get("ink_id_offset", np.zeros(len(inks), np.int64)), np.int64)
    out = []
    for k in range(len(inks)):
        sel = which == k
        d = dict(xy=points["xy"][sel], diameter=points["diameter"][sel], id=points["id"][sel] - offsets[k],
                 width=points["width"], height=points["height"], colour=str(inks[k]))
        prefix = f"ink{k}_"
        d.update({key[len(prefix):]: v for key, v in points.items() if key.startswith(prefix)})
        out.append(d)
    return out


