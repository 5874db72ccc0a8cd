"""Colours: the label palette (a colour per label id, with per-label overrides), colour lookups of
label buffers, and premultiplied -> straight alpha."""

from __future__ import annotations

import colorsys
from collections.abc import Iterable, Mapping

import numpy as np

from ._options import MAX_LABEL, integer, real

#: RGB of a label that has no colour in the table a colour lookup is given.
FALLBACK_COLOR = (0.8, 0.8, 0.8)


def default_color(label: int) -> tuple[float, float, float]:
    """A colour per label that keeps neighbouring ids apart.

    Hues step by the golden ratio (consecutive labels land about 222 degrees apart, and no two of
    the first few dozen are close), saturation and value cycle with period 3 and 2, so labels
    whose hues do come close still differ in brightness.
    """
    label = int(label)
    hue = (label * 0.6180339887498949) % 1.0
    sat = (0.55, 0.75, 0.95)[label % 3]
    val = (0.95, 0.75)[(label // 3) % 2]
    return colorsys.hsv_to_rgb(hue, sat, val)


def palette(
    labels: Iterable[int], overrides: Mapping[int, tuple[float, float, float]] | None = None
) -> dict[int, tuple[float, float, float]]:
    """Colours for these labels: the default palette, with per-label overrides ({label: RGB},
    labels integers in 0 .. MAX_LABEL, components in 0 .. 1; further components are ignored).
    A TypeError when ``overrides`` is not a mapping, a ValueError naming the bad label or colour."""
    out = {int(l): default_color(int(l)) for l in labels}
    if overrides is None:
        return out
    if not isinstance(overrides, Mapping):
        raise TypeError(f"colors must be a mapping {{label: (r, g, b)}}, got {type(overrides).__name__}")
    for l, c in overrides.items():
        label = integer(l, "a key (label id) of colors", 0, MAX_LABEL)
        rgb = tuple(c) if isinstance(c, Iterable) and not isinstance(c, (str, bytes)) else ()
        if len(rgb) < 3:
            raise ValueError(f"colour of label {l} must be 3 floats in 0 .. 1, got {c!r}")
        r, g, b = (real(v, f"colour of label {l}", 0.0, 1.0) for v in rgb[:3])
        out[label] = (r, g, b)
    return out


def label_colors(labels, colors: Mapping[int, tuple[float, float, float]]) -> np.ndarray:
    """(..., 3) float32 colour of each label id in ``labels`` (any int array) from the table
    ``colors`` ({label: RGB}); ``FALLBACK_COLOR`` for labels the table lacks (0, a miss, included)."""
    labels = np.asarray(labels, dtype=np.int64)
    keys = np.array(sorted(colors), dtype=np.int64)
    out = np.empty(labels.shape + (3,), dtype=np.float32)
    out[...] = FALLBACK_COLOR
    if len(keys):
        lut = np.array([colors[int(k)][:3] for k in keys], dtype=np.float32).reshape(-1, 3)
        idx = np.clip(np.searchsorted(keys, labels), 0, len(keys) - 1)
        known = keys[idx] == labels
        out[known] = lut[idx[known]]
    return out


def unpremultiply(rgba) -> np.ndarray:
    """Straight-alpha copy (float64) of premultiplied RGBA (..., 4) such as ``shaded``: colour
    divided by alpha where alpha > 0, black where it is 0."""
    f = np.asarray(rgba, dtype=np.float64)
    if f.ndim < 1 or f.shape[-1] != 4:
        raise ValueError(f"unpremultiply: expected RGBA values of shape (..., 4), got shape {f.shape}")
    a = f[..., 3:4]
    return np.concatenate([np.where(a > 0, f[..., :3] / np.maximum(a, 1e-12), 0.0), a], axis=-1)
