"""Typed results of the Python face: ``RenderResult`` of ``Scene.render`` and its ``PointCloud``.
(``Hits`` of ``Scene.cast`` and ``RenderStats`` are the core's own typed classes, see _core.pyi.)"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._core import RenderStats
from ._palette import label_colors


@dataclass
class PointCloud:
    """Hit points of a render, one entry per hit pixel, in world space."""

    position: np.ndarray  # (N, 3) float32
    normal: np.ndarray  # (N, 3) float32
    label: np.ndarray  # (N,) int32
    color: np.ndarray  # (N, 4) float32 RGBA, straight alpha
    pixel: np.ndarray  # (N, 2) int32 (col, row), row 0 = bottom

    def __len__(self) -> int:
        return len(self.label)


@dataclass
class RenderResult:
    """Buffers of one render (None where not asked for); row 0 is the bottom row."""

    width: int
    height: int
    colors: dict[int, tuple[float, float, float]]
    shaded: np.ndarray | None = None  # (H, W, 4) float32 premultiplied RGBA, alpha 0 on a miss
    depth: np.ndarray | None = None  # (H, W) float32 Blender Z-pass depth, inf on a miss
    position: np.ndarray | None = None  # (H, W, 3) float32 world, NaN on a miss
    normal: np.ndarray | None = None  # (H, W, 3) float32 world unit normals, NaN on a miss
    label: np.ndarray | None = None  # (H, W) int32, 0 on a miss
    steps: np.ndarray | None = None  # (H, W) uint32 traversal steps of the pixel's centre ray
    stats: RenderStats = field(default_factory=RenderStats)

    def point_cloud(self) -> PointCloud:
        """The hit points with their normals, labels and colours (needs position, normal, label)."""
        missing = [n for n in ("position", "normal", "label") if getattr(self, n) is None]
        if missing:
            raise ValueError(f"point_cloud() needs the outputs {missing}; render with them in outputs=")
        assert self.label is not None and self.position is not None and self.normal is not None
        rows, cols = np.nonzero(self.label != 0)
        labels = self.label[rows, cols]
        color = np.ones((len(labels), 4), dtype=np.float32)
        color[:, :3] = label_colors(labels, self.colors)
        return PointCloud(
            position=np.ascontiguousarray(self.position[rows, cols]),
            normal=np.ascontiguousarray(self.normal[rows, cols]),
            label=labels.astype(np.int32),
            color=color,
            pixel=np.stack([cols, rows], axis=1).astype(np.int32),
        )
