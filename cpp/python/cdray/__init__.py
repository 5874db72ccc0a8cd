"""cdray: render label-volume surfaces straight from the voxels with chessboard-distance traversal.

The compiled core is ``cdray._core``; this package is its Python face (docs/api.md,
docs/architecture.md): ``Scene`` (``_scene``), the typed results (``_results``), the accepted
modes, algorithms, outputs, limits and argument checks (``_options``), the label palette
(``_palette``), ``Camera`` (the core's, its arguments checked first) and ``look_at``
(``_camera``); the file readers are ``cdray.io``.
"""

from . import phantoms
from ._camera import Camera, look_at
from ._core import Cancelled, Hits, RenderStats
from ._options import ALGORITHMS, CAST_OUTPUTS, DEFAULT_OUTPUTS, GRAY_MODES, MAX_LABEL, MAX_SAMPLES, MODES, OUTPUTS
from ._palette import FALLBACK_COLOR, default_color, label_colors, palette, unpremultiply
from ._results import PointCloud, RenderResult
from ._scene import Scene, chessboard_distance

__all__ = [
    "ALGORITHMS",
    "CAST_OUTPUTS",
    "DEFAULT_OUTPUTS",
    "FALLBACK_COLOR",
    "GRAY_MODES",
    "MAX_LABEL",
    "MAX_SAMPLES",
    "MODES",
    "OUTPUTS",
    "Camera",
    "Cancelled",
    "Hits",
    "RenderStats",
    "PointCloud",
    "RenderResult",
    "Scene",
    "chessboard_distance",
    "default_color",
    "label_colors",
    "look_at",
    "palette",
    "phantoms",
    "unpremultiply",
]
__version__ = "0.1.0"
