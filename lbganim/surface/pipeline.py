"""From an input (mesh file or height map) to sampled points and the remesh, in one call."""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import LbganimError
from . import density as D
from . import mesh as M
from .params import SurfaceParams
from .angles import lift_small_angles
from .remesh import delaunay_flips, mesh_report, restricted_delaunay, smooth_obtuse
from .sampler import SurfaceResult, SurfaceSampler

#: vertex limit of a height field (one vertex per pixel)
MAX_HEIGHT_FIELD = 4_000_000
#: greatest --height, in multiples of the height map's larger side
MAX_HEIGHT_RATIO = 10


@dataclass
class SurfaceOutput:
    """The remesh (V float64 (N, 3), F int64 (M, 3)), its points and the input."""

    V: np.ndarray
    F: np.ndarray
    points: SurfaceResult
    mesh: M.Mesh
    rho: np.ndarray
    report: dict = field(default_factory=dict)
    repaired: dict = field(default_factory=dict)


def load_input(path=None, *, height_field=None, height=None, values=None):
    """A Mesh from a mesh file, or from a height map image (``height``: the height of white,
    in pixels). ``values`` (per vertex of the file, or per pixel in row-major order) follow
    the repair. Returns the mesh, what was repaired and the values."""
    if height_field is not None:
        from .. import density as ID

        if height is None or not height > 0:
            raise LbganimError("a height field needs --height H > 0 (the height of white, in pixels)")
        grey = ID.to_grey(ID.read_image(height_field))
        # steeper than this is a field of needles: no sampling of it can follow the surface
        top = MAX_HEIGHT_RATIO * max(grey.shape)
        if not height <= top:
            raise LbganimError(f"--height {height:g} is too steep for a {grey.shape[1]}x{grey.shape[0]} "
                               f"height map (at most {top:g}, {MAX_HEIGHT_RATIO} times its larger side)")
        if grey.size > MAX_HEIGHT_FIELD:
            raise LbganimError(f"height map {height_field} has {grey.size} pixels "
                               f"(at most {MAX_HEIGHT_FIELD:,}): resize it")
        if values is not None and len(values) != grey.size:
            raise LbganimError(f"the density file has {len(values)} values for {grey.size} pixels")
        return M.height_field(grey, float(height)), {}, values
    if path is None:
        raise LbganimError("give a mesh file or --height-field IMAGE")
    return M.read_mesh(path, values)


def density_values(params: SurfaceParams):
    """The per-vertex values of a density file, or None for 'uniform' and 'curvature'."""
    if params.density in ("uniform", "curvature"):
        return None
    return D.load_vertex_values(params.density)


def make_density(mesh: M.Mesh, params: SurfaceParams, values=None) -> np.ndarray:
    """The per-vertex density named by ``params.density`` (area-mean 1); ``values``: a
    density file's values already in the mesh's vertex order."""
    if params.density == "uniform":
        return np.ones(len(mesh.V))
    if params.density == "curvature":
        # smooth over a share of the expected point spacing, whatever the input's resolution
        if params.points is not None:
            spacing = math.sqrt(2.0 * mesh.area() / (math.sqrt(3.0) * params.points))
        else:
            spacing = params.edge_length
        passes = D.smoothing_passes(mesh, params.smooth * spacing)
        return D.curvature_density(mesh, contrast=params.contrast, floor=params.floor,
                                   smooth_rings=passes, ceiling=params.ceiling)
    v = D.load_vertex_values(params.density, len(mesh.V)) if values is None else values
    if len(v) != len(mesh.V):
        raise LbganimError(f"the density file has {len(v)} values for {len(mesh.V)} vertices")
    if not np.any(v > 0):
        raise LbganimError("the density file's values are all zero")
    return D.normalise(mesh, np.maximum(v, params.floor * max(float(v.max()), 1e-300)))


def remesh(mesh: M.Mesh, params: SurfaceParams = SurfaceParams(), *, rho=None, values=None,
           callback=None, check_closed=True) -> SurfaceOutput:
    """LBG sampling of ``mesh`` and its restricted Delaunay remesh (``rho``: a ready
    density; ``values``: a density file's values, see :func:`make_density`). With
    ``check_closed``, the remesh of a closed input that is not closed is refused
    (:func:`lbganim.surface.topology.check_closed`)."""
    rho = make_density(mesh, params, values) if rho is None else rho
    st = SurfaceSampler(mesh, rho, params)
    res = st.run(callback=callback)
    F = restricted_delaunay(res.xyz, res.cells, mesh)
    if len(F) == 0:
        raise LbganimError("the points are too few to form a mesh: ask for more points")
    F = delaunay_flips(res.xyz, F)
    V = smooth_obtuse(res.xyz, F, lambda P, rows: st.project(P, res.face[rows])[0])
    V, F = lift_small_angles(V, F, lambda P, v: st.project(P, np.full(len(P), res.face[v]))[0])
    moved = np.flatnonzero(np.any(V != res.xyz, axis=1))
    if len(moved):
        # the points file holds the remesh's vertices: the few moved points follow
        V[moved], res.face[moved] = st.project(V[moved], res.face[moved])
        res.xyz[moved] = V[moved]
    rep = mesh_report(F, len(res))
    if check_closed:
        from .topology import check_closed as closed

        closed(mesh, rep, len(res))
    return SurfaceOutput(res.xyz, F, res, mesh, rho, rep)


@functools.cache
def warmup():
    """Compile (or load from numba's cache) the kernels on a tiny mesh, before a progress
    bar starts."""
    from ..warmup import announce_compile

    announce_compile(("lbganim.surface.kernels",))
    remesh(M.icosphere(1), SurfaceParams(points=12, density="uniform", relax_iterations=1),
           check_closed=False)


def save_points(path, res: SurfaceResult):
    """The surface points file (NPZ): ``xyz`` float64 (N, 3), ``id`` int64 (N,), ``face``
    int64 (N,) the input face holding each point, ``mass_ratio`` float64 (N,) each final
    cell's mass over the target mass, ``target`` (scalar)."""
    from ..io.atomic import atomic_path

    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, xyz=res.xyz, id=res.id, face=res.face,
                     mass_ratio=res.cells.mass / res.target, target=np.float64(res.target))
