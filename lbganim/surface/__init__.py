"""LBG on surfaces (paper section 5): curvature-adaptive sampling and remeshing of
triangle meshes and height fields. Needs the ``surface`` extra (trimesh, scipy).

>>> from lbganim.surface import remesh_file          # doctest: +SKIP
>>> out = remesh_file("bunny.ply", points=4750)      # doctest: +SKIP
>>> out.V, out.F, out.points.xyz                     # doctest: +SKIP
"""
from .params import SurfaceParams

__all__ = ["SurfaceParams"]
