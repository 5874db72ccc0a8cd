"""Independent pure-numpy references for cdray's tests (written from docs/api.md only).

* :mod:`reference.zero_order` -- brute-force ray / voxel-box slab tests (``brute_zero_order``).
* :mod:`reference.trilinear` -- the trilinear_center / trilinear_vertex interpolants
  (``trilinear_field``) and dense-sampling first crossings (``first_crossing``).
* :mod:`reference.distance` -- chessboard distance via scipy and by brute force.
* :mod:`reference.rays` -- ray generators; :mod:`reference.checks` -- judging core hits.
"""

from .distance import chessboard_brute, chessboard_scipy
from .geometry import as_affine, normals_to_world, points_to_index, to_index, to_world
from .trilinear import TrilinearField, first_crossing, gray_background, trilinear_field
from .zero_order import ZeroOrderRef, brute_zero_order, object_mask, voxel_contact

__all__ = [
    "TrilinearField",
    "ZeroOrderRef",
    "as_affine",
    "brute_zero_order",
    "chessboard_brute",
    "chessboard_scipy",
    "first_crossing",
    "gray_background",
    "normals_to_world",
    "object_mask",
    "points_to_index",
    "to_index",
    "to_world",
    "trilinear_field",
    "voxel_contact",
]
