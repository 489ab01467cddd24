"""The remesh of a closed surface must be closed too: the check after the remesh.

Where the points are too few for the surface's shape (a torus of 15 points, a thin
handle crossed by one cell) the restricted Delaunay dual leaves holes, points that no
triangle uses, or another Euler characteristic; that remesh is refused with the reason
instead of being written as if it were the surface.
"""
from __future__ import annotations

from ..errors import LbganimError


def check_closed(mesh, report: dict, n_points: int) -> None:
    """Refuse the remesh of a watertight ``mesh`` (a :class:`~lbganim.surface.mesh.Mesh`)
    whose ``report`` (:func:`~lbganim.surface.remesh.mesh_report`) shows boundary or
    non-manifold edges, unused points or an Euler characteristic other than the input's.
    Open inputs are not checked."""
    if not mesh.watertight:
        return
    chi = mesh.euler()
    wrong = []
    if report["boundary_edges"]:
        wrong.append(f"{report['boundary_edges']} boundary edges")
    if report["nonmanifold_edges"]:
        wrong.append(f"{report['nonmanifold_edges']} edges of more than two triangles")
    if report["unused_points"]:
        wrong.append(f"{report['unused_points']} points in no triangle")
    if report["euler"] != chi:
        wrong.append(f"Euler characteristic {report['euler']} (the input's is {chi})")
    if wrong:
        raise LbganimError(f"the remesh of {n_points} points is not closed as the input is "
                           f"({', '.join(wrong)}): the points are too few for the surface's "
                           "shape; ask for more points (--points) or a shorter --edge-length")
