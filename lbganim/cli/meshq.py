"""``lbganim meshq``: the quality columns of the paper's Table 1 for a mesh."""
from __future__ import annotations

import json

from ..errors import LbganimError
from . import _common as C

#: surface samples for the Hausdorff distance: beyond this the k-d tree queries take minutes
MAX_SAMPLES = 10_000_000


def add_parser(sub):
    p = sub.add_parser(
        "meshq", help="mesh quality (paper Table 1)",
        description="Prints the columns of the paper's Table 1 (after Yan et al. 2014): vertices, "
                    "Q_min and Q_avg (Q = 6/sqrt(3) A/(p h): area, half-perimeter, longest edge), "
                    "the smallest angle, the mean of each triangle's smallest angle, the largest "
                    "angle, the share of triangles with an angle under 30 degrees, the share of "
                    "vertices of valence 5-7 and, with --reference, the two-sided Hausdorff "
                    "distance in percent of the reference's bounding-box diagonal. Needs the "
                    "'surface' extra.",
        formatter_class=C.HelpFormatter)
    p.add_argument("mesh", nargs="+", help="mesh files (OFF, PLY, OBJ, STL)")
    p.add_argument("--reference", metavar="MESH", help="the original surface, for the Hausdorff distance")
    p.add_argument("--samples", type=int, default=200_000,
                   help="random surface points per mesh for the Hausdorff distance "
                        "(besides vertices and edge midpoints)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(run=run)


def run(args) -> int:
    try:
        from ..surface.mesh import read_mesh
        from ..surface.quality import format_table, table1
    except ModuleNotFoundError as e:
        raise LbganimError(f"lbganim meshq needs the 'surface' extra "
                           f"(pip install 'lbganim[surface]'): {e.name} is missing") from None
    if not 0 <= args.samples <= MAX_SAMPLES:
        raise LbganimError(f"--samples must be in 0..{MAX_SAMPLES:,} (got {args.samples})")
    ref = read_mesh(args.reference)[0] if args.reference else None
    rows = {}
    for path in args.mesh:
        m, fixed, _ = read_mesh(path)
        for what, n in fixed.items():
            if not (what == "merged duplicate vertices" and path.lower().endswith(".stl")):
                C.warn(f"{path}: {what}: {n}")
        rows[path] = table1(m.V, m.F, ref, samples=args.samples)
    print(json.dumps(rows, indent=2) if args.json else format_table(rows))
    return 0
