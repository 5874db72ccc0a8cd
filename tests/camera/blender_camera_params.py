"""The add-on's Blender camera conversion (``addon/core/camera.py``), for the camera tests.

``addon/core`` needs no Blender; it is imported here as ``cdray_addon.core`` without running the
add-on's ``__init__`` (which registers Blender classes).
"""

import sys
import types
from pathlib import Path

_ADDON = Path(__file__).resolve().parents[2] / "addon"
if "cdray_addon" not in sys.modules:
    _pkg = types.ModuleType("cdray_addon")
    _pkg.__path__ = [str(_ADDON)]
    sys.modules["cdray_addon"] = _pkg

from cdray_addon.core.camera import camera_params_from_blender, render_size  # noqa: E402

__all__ = ["camera_params_from_blender", "render_size"]
