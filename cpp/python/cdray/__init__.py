"""cdray: render label-volume surfaces straight from the voxels with chessboard-distance traversal.

The compiled core is ``cdray._core``; this package is its Python face. See docs/api.md.
"""

from ._core import Camera, Cancelled
from ._scene import ALGORITHMS, MODES, Hits, Scene, chessboard_distance

__all__ = ["ALGORITHMS", "MODES", "Camera", "Cancelled", "Hits", "Scene", "chessboard_distance"]
__version__ = "0.1.0"
