"""Helpers shared by the cdray.io tests: affines, synthetic volumes, a MetaImage writer."""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np
from reference import geometry
from reference.geometry import rotation  # noqa: F401 (the io tests take it from here)

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT.parent / "shared" / "data"


def oblique_affine(spacing=(0.7, 1.3, 2.5), origin=(-12.5, 30.25, 7.0), axis=(1, 2, 3), degrees=35.0):
    """reference.geometry.oblique_affine with this suite's geometry."""
    return geometry.oblique_affine(spacing, origin, axis, degrees)


def blobs(shape=(13, 11, 9), labels=(1, 2, 5), dtype=np.uint8, seed=0) -> np.ndarray:
    """A label volume of a few solid boxes (regions, so it is guessed as labels), [x, y, z]."""
    rng = np.random.default_rng(seed)
    out = np.zeros(shape, dtype=dtype)
    for value in labels:
        lo = rng.integers(0, [max(1, n // 2) for n in shape])
        hi = lo + rng.integers(2, [max(3, n // 2 + 1) for n in shape])
        out[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]] = value
    return out


def noisy(shape=(13, 11, 9), dtype=np.uint16, seed=1) -> np.ndarray:
    """A gray-level volume: a bright ball in a dark noisy background."""
    rng = np.random.default_rng(seed)
    idx = np.indices(shape).astype(np.float64)
    centre = (np.asarray(shape, dtype=np.float64) - 1)[:, None, None, None] / 2
    ball = ((idx - centre) ** 2).sum(axis=0) < (min(shape) / 3) ** 2
    values = np.where(ball, 3000.0, 800.0) + rng.normal(0, 120, shape)
    return values.astype(dtype)


_MET = {
    "u1": "MET_UCHAR",
    "i1": "MET_CHAR",
    "u2": "MET_USHORT",
    "i2": "MET_SHORT",
    "u4": "MET_UINT",
    "i4": "MET_INT",
    "f4": "MET_FLOAT",
    "f8": "MET_DOUBLE",
    "i8": "MET_LONG_LONG",
}


def write_metaimage(
    path,
    data,
    *,
    spacing=(1.0, 1.0, 1.0),
    offset=(0.0, 0.0, 0.0),
    direction=None,
    msb=False,
    compressed=False,
    layout="auto",
    extra=(),
    element_type=None,
):
    """Write ``data`` ([x, y, z]) as MetaImage. ``direction``: ITK's D (column i = axis i, LPS).

    ``layout``: "auto" (LOCAL for .mha, one data file for .mhd), "list" or "pattern" (one file per z).
    TransformMatrix is written as ITK writes it: the direction of axis 0, then axis 1, then axis 2.
    """
    path = Path(path)
    data = np.asarray(data)
    dtype = data.dtype.newbyteorder(">" if msb else "<")
    direction = np.eye(3) if direction is None else np.asarray(direction, dtype=np.float64)

    def blob_of(a):
        return a.astype(dtype).tobytes(order="F")

    pack = zlib.compress if compressed else bytes
    lines = [
        "ObjectType = Image",
        f"NDims = {data.ndim}",
        "BinaryData = True",
        f"BinaryDataByteOrderMSB = {msb}",
        f"CompressedData = {compressed}",
        "TransformMatrix = " + " ".join(repr(float(v)) for v in direction.T.ravel()),
        "Offset = " + " ".join(repr(float(v)) for v in offset),
        "ElementSpacing = " + " ".join(repr(float(v)) for v in spacing),
        "DimSize = " + " ".join(str(n) for n in data.shape),
        *extra,
        f"ElementType = {element_type or _MET[data.dtype.str[1:]]}",
    ]
    stem = path.name.rsplit(".", 1)[0]
    if layout == "auto" and path.suffix == ".mha":
        header = "\n".join(lines + ["ElementDataFile = LOCAL"]) + "\n"
        path.write_bytes(header.encode() + pack(blob_of(data)))
    elif layout == "auto":
        (path.parent / f"{stem}.raw").write_bytes(pack(blob_of(data)))
        path.write_text("\n".join(lines + [f"ElementDataFile = {stem}.raw"]) + "\n")
    else:
        names = [f"{stem}_{k:03d}.raw" for k in range(data.shape[2])]
        for k, name in enumerate(names):
            (path.parent / name).write_bytes(pack(blob_of(data[:, :, k])))
        tail = (
            ["ElementDataFile = LIST", *names]
            if layout == "list"
            else [f"ElementDataFile = {stem}_%03d.raw 0 {data.shape[2] - 1} 1"]
        )
        path.write_text("\n".join(lines + tail) + "\n")
    return path
