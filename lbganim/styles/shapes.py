"""Shapes a dot can be drawn as, in unit coordinates: centred on their area centroid, of
area pi/4 (a disk of diameter 1), so a dot of diameter d is the shape scaled by d and
keeps its ink exactly.

A shape is a list of closed contours (float64 (K, 2), the last vertex not repeating the
first; counter-clockwise outlines, clockwise holes) that the raster fills with the
non-zero rule, and the SVG path data of the same outline (``d``, in the same units).
The polygons are exact for the straight-sided glyphs; the dash's round ends are
polygons scaled to the exact area, its SVG path uses true arcs of the exact area.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import LbganimError

#: area of every unit shape: a disk of diameter 1
UNIT_AREA = math.pi / 4
#: segments of a dash's half-circle end in the raster polygon
CAP_SEGMENTS = 10

BUILTIN = ("square", "triangle", "star", "cross", "hexagon", "ring")
#: the built-in ring's hole, in outer radii (where there is room, :mod:`.fit`)
RING_HOLE = 0.45


@dataclass(frozen=True)
class Shape:
    name: str
    contours: tuple  # of float64 (K, 2)
    d: str  # SVG path data of the outline, unit coordinates
    ratio: float = 0.0  # a dash's length over width (0: not a dash)

    @property
    def radius(self) -> float:
        """Largest distance of a vertex from the centre (the reach of a unit shape)."""
        return max(float(np.hypot(*c.T).max()) for c in self.contours)

    def area(self) -> float:
        return sum(polygon_area(c) for c in self.contours)


def polygon_area(c) -> float:
    """Signed shoelace area (positive counter-clockwise in x-right, y-up terms)."""
    x, y = np.asarray(c, np.float64).T
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _centroid(contours):
    a = cx = cy = 0.0
    for c in contours:
        x, y = c.T
        x1, y1 = np.roll(x, -1), np.roll(y, -1)
        cr = x * y1 - x1 * y
        a += 0.5 * cr.sum()
        cx += ((x + x1) * cr).sum() / 6.0
        cy += ((y + y1) * cr).sum() / 6.0
    return np.array([cx / a, cy / a]), a


def _path_d(contours) -> str:
    def f(v):
        s = f"{v:.5f}".rstrip("0").rstrip(".")
        return "0" if s in ("-0", "") else s

    return " ".join("M" + " L".join(f"{f(x)},{f(y)}" for x, y in c.tolist()) + " Z" for c in contours)


def normalised(name: str, contours, d: str | None = None) -> Shape:
    """The contours centred on their centroid and scaled to area pi/4 (outlines made
    counter-clockwise overall)."""
    contours = [np.asarray(c, np.float64) for c in contours]
    centre, a = _centroid(contours)
    if not abs(a) > 1e-12:
        raise LbganimError(f"glyph {name!r} has zero area")
    if a < 0:
        contours = [c[::-1] for c in contours]
        a = -a
    k = math.sqrt(UNIT_AREA / a)
    contours = tuple(np.ascontiguousarray((c - centre) * k) for c in contours)
    return Shape(name, contours, d if d is not None else _path_d(contours))


def _regular(n, phase=math.pi / 2, r=1.0):
    t = phase + 2 * math.pi * np.arange(n) / n
    return np.column_stack([r * np.cos(t), r * np.sin(t)])


def builtin(name: str) -> Shape:
    """One of :data:`BUILTIN`, drawn upright (angle 0)."""
    if name == "square":
        c = [np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], np.float64)]
    elif name == "triangle":
        c = [_regular(3)]
    elif name == "hexagon":
        c = [_regular(6, phase=0.0)]
    elif name == "star":
        outer = _regular(5)
        inner = _regular(5, phase=math.pi / 2 + math.pi / 5, r=0.382)
        c = [np.stack([outer, inner], axis=1).reshape(-1, 2)]
    elif name == "cross":
        a, b = 1.0, 1.0 / 3.0
        c = [np.array([[b, -a], [b, -b], [a, -b], [a, b], [b, b], [b, a], [-b, a], [-b, b],
                       [-a, b], [-a, -b], [-b, -b], [-b, -a]], np.float64)]
    elif name == "ring":
        return ring(RING_HOLE)
    else:
        raise LbganimError(f"unknown glyph {name!r} (choose from {', '.join(BUILTIN)})")
    return normalised(name, c)


def ring(hole: float = RING_HOLE) -> Shape:
    """A 32-gon with a hole of ``hole`` outer radii wound the other way (0: no hole)."""
    outer = _regular(32, phase=0.0)
    c = [outer, hole * outer[::-1]] if hole > 0 else [outer]
    return normalised("ring", c)


def dash(ratio: float) -> Shape:
    """A stroke with round ends along x, length / width = ``ratio`` (1: a disk), area pi/4.

    The SVG path is the exact stadium (two arcs); the raster polygon has
    :data:`CAP_SEGMENTS` segments per end and is scaled to the same area.
    """
    ratio = max(float(ratio), 1.0)
    w = math.sqrt(UNIT_AREA / (ratio - 1.0 + math.pi / 4))  # w^2 (r - 1) + pi w^2 / 4 = pi / 4
    r = 0.5 * w
    h = 0.5 * (ratio * w - w)  # half the straight part
    t = np.linspace(-math.pi / 2, math.pi / 2, CAP_SEGMENTS + 1)
    right = np.column_stack([h + r * np.cos(t), r * np.sin(t)])
    left = np.column_stack([-h - r * np.cos(t), -r * np.sin(t)])
    poly = np.vstack([right, left])
    poly *= math.sqrt(UNIT_AREA / polygon_area(poly))

    def f(v):
        return f"{v:.5f}".rstrip("0").rstrip(".")

    if h > 0:
        d = (f"M{f(-h)},{f(-r)} L{f(h)},{f(-r)} A{f(r)},{f(r)} 0 0 1 {f(h)},{f(r)} "
             f"L{f(-h)},{f(r)} A{f(r)},{f(r)} 0 0 1 {f(-h)},{f(-r)} Z")
    else:
        d = f"M{f(-r)},0 A{f(r)},{f(r)} 0 1 1 {f(r)},0 A{f(r)},{f(r)} 0 1 1 {f(-r)},0 Z"
    return Shape("dash", (np.ascontiguousarray(poly),), d, ratio)


def _inside(pt, c) -> bool:
    """Whether point ``pt`` is inside polygon ``c`` (crossing test)."""
    x0, y0 = c[:, 0], c[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    px, py = pt
    with np.errstate(divide="ignore", invalid="ignore"):
        cross = ((y0 > py) != (y1 > py)) & (px < (x1 - x0) * (py - y0) / (y1 - y0) + x0)
    return bool(np.count_nonzero(cross) % 2)


def even_odd_wound(contours) -> list:
    """The contours wound so that the non-zero rule fills what the even-odd rule does: a
    contour inside an even number of the others one way, inside an odd number the other
    (contours that do not cross each other)."""
    out = []
    for i, c in enumerate(contours):
        depth = sum(_inside(c[0], o) for j, o in enumerate(contours) if j != i)
        want = 1.0 if depth % 2 == 0 else -1.0
        out.append(c if polygon_area(c) * want >= 0 else c[::-1])
    return out


def _z(p) -> complex:
    return complex(float(p.x), float(p.y))


def read_glyph(path) -> Shape:
    """A one-path SVG symbol as a unit shape (curves flattened to polygons).

    One-line errors: not an SVG, no path, several paths, a path that is not closed or of
    zero area.
    """
    p = Path(path)
    what = f"glyph file {str(path)!r}"
    if not p.is_file():
        raise LbganimError(f"{what} does not exist")
    try:
        import svgelements as se
    except ImportError:  # pragma: no cover - the plotter extra brings it
        raise LbganimError("glyph files need the svgelements package (pip install 'lbganim[plotter]')")
    try:
        doc = se.SVG.parse(str(p))
    except Exception as e:  # a parse error of any kind: not an SVG this reader understands
        raise LbganimError(f"{what} is not an SVG file ({type(e).__name__})") from None
    if not isinstance(doc, se.SVG):
        raise LbganimError(f"{what} is not an SVG file")
    shapes = [e for e in doc.elements() if isinstance(e, se.Shape) and not isinstance(e, se.SVG)]
    if not shapes:
        raise LbganimError(f"{what} has no path")
    if len(shapes) > 1:
        raise LbganimError(f"{what} has {len(shapes)} paths (a glyph is one path)")
    path_ = se.Path(shapes[0])
    contours = []
    for sub in path_.as_subpaths():
        sp = se.Path(sub)
        segs = [s for s in sp if not isinstance(s, se.Move)]
        if not segs:
            continue
        z0 = _z(segs[0].start)
        closed = isinstance(segs[-1], se.Close) or abs(_z(segs[-1].end) - z0) < 1e-9 * max(1.0, abs(z0))
        if not closed:
            raise LbganimError(f"{what}: its path is not closed")
        pts = []
        for s in segs:
            if isinstance(s, (se.Line, se.Close)):
                pts.append(_z(s.end))
            else:
                pts.extend(_z(s.point(t)) for t in np.linspace(0, 1, 17)[1:])
        c = np.array([[z.real, z.imag] for z in pts])
        if len(c) >= 3:
            contours.append(c)
    if not contours:
        raise LbganimError(f"{what}: its path is not closed")
    if str(shapes[0].values.get("fill-rule", "nonzero")).strip().lower() == "evenodd":
        contours = even_odd_wound(contours)
    a = sum(polygon_area(c) for c in contours)
    span = max(np.ptp(np.vstack(contours), axis=0).max(), 1e-300)
    if not abs(a) > 1e-9 * span * span:
        raise LbganimError(f"{what}: its path has zero area")
    return normalised(f"glyph:{p.stem}", contours)  # never the built-in ring's name
