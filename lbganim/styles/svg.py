"""SVG of styled dots: the shape written once (``<defs>``), one ``<use>`` per dot; the line
as one path of its dots' bands."""
from __future__ import annotations

import numpy as np


def _f(v: float, digits: int = 2) -> str:
    s = f"{v:.{digits}f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def uses(shape, xy, diameter, angle, ident: str) -> tuple[str, str]:
    """(defs, body): ``shape`` (unit area pi/4) once, then each dot as
    ``<use>`` translated to its centre, turned by its angle and scaled by its diameter,
    so each drawn shape has area pi d^2 / 4 exactly."""
    defs = f'<defs><path id="{ident}" d="{shape.d}"/></defs>\n'
    deg = np.degrees(np.asarray(angle, np.float64)) % 360.0
    rows = []
    turn = shape.name != "ring"
    for (x, y), s, a in zip(np.asarray(xy).tolist(), np.asarray(diameter).tolist(), deg.tolist()):
        r = f" rotate({_f(a, 1)})" if turn and _f(a, 1) not in ("0", "360") else ""
        rows.append(f'<use xlink:href="#{ident}" transform="translate({_f(x)} {_f(y)}){r} scale({_f(s, 3)})"/>\n')
    return defs, "".join(rows)


def uses_family(shapes, index, xy, diameter, angle, ident: str) -> tuple[str, str]:
    """:func:`uses` with dot i drawn as ``shapes[index[i]]``: each shape used written
    once (``IDENT-K``), in the dots' order."""
    index = np.asarray(index, np.int64)
    used = np.unique(index).tolist()
    defs = "<defs>" + "".join(f'<path id="{ident}-{k}" d="{shapes[k].d}"/>' for k in used) + "</defs>\n"
    deg = np.degrees(np.asarray(angle, np.float64)) % 360.0
    turn = shapes[0].name != "ring"
    rows = []
    for (x, y), s, a, k in zip(np.asarray(xy).tolist(), np.asarray(diameter).tolist(), deg.tolist(),
                               index.tolist()):
        r = f" rotate({_f(a, 1)})" if turn and _f(a, 1) not in ("0", "360") else ""
        rows.append(f'<use xlink:href="#{ident}-{k}" transform="translate({_f(x)} {_f(y)}){r} '
                    f'scale({_f(s, 3)})"/>\n')
    return defs, "".join(rows)


def line_path(xy, diameter, tour) -> str:
    """The line: one filled path whose subpaths are the dots' bands (each of its ink)."""
    from .line import pieces

    verts, cstart, _ = pieces(xy, diameter, tour)
    v = verts.reshape(-1, 6, 2)
    d = " ".join("M" + " ".join(f"{_f(x)},{_f(y)}" for x, y in band.tolist()) + "Z" for band in v)
    return f'<path fill-rule="nonzero" d="{d}"/>\n'

