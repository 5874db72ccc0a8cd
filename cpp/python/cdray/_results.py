"""Typed results of the Python face: ``RenderResult`` of ``Scene.render`` and its ``PointCloud``.
(``Hits`` of ``Scene.cast`` and ``RenderStats`` are the core's own typed classes, see _core.pyi;
``Hits(...)`` made in Python has its lengths checked here.)"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import _core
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


_core_hits_init = _core.Hits.__init__


def _hits_init(
    self, hit=None, t=None, position=None, normal=None, label=None, voxel=None, steps=None, traversed=None
) -> None:
    """``cdray.Hits(hit, t, position, normal, label, voxel, steps, traversed)``: each field None or
    N entries ((N,) or, for position, normal and voxel, (N, 3)); a ValueError names the field
    whose length differs. (Installed on the core's class, so that ``Scene.cast``'s results stay
    instances of ``cdray.Hits``.)"""
    fields = dict(
        hit=hit, t=t, position=position, normal=normal, label=label, voxel=voxel, steps=steps, traversed=traversed
    )
    shapes = {k: np.shape(v) for k, v in fields.items() if v is not None}
    n = next((s[0] for s in shapes.values() if s), 0)
    for k, s in shapes.items():
        want = (n, 3) if k in ("position", "normal", "voxel") else (n,)
        if s != want:
            raise ValueError(f"Hits: {k} has shape {s}, expected {want} (every field has one entry per ray)")
    _core_hits_init(self, *fields.values())


_core.Hits.__init__ = _hits_init  # type: ignore[method-assign]
