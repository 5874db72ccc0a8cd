"""LabelVolume, LabelInfo, VolumeError and the voxel statistics they offer."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from os import PathLike
from typing import Literal

import numpy as np

#: Largest volume any reader accepts (voxels).
MAX_VOXELS = 2**34
#: Default memory budget (bytes of samples) for choosing an OME-Zarr pyramid level.
DEFAULT_MAX_BYTES = 2 << 30
#: Largest label id (int32, the core's label type): label volumes hold ids 0 .. MAX_LABEL.
MAX_LABEL = 2**31 - 1
#: Volume axes (index -> world column lengths) the core accepts, in world units per voxel.
VOXEL_SIZE_RANGE = (1e-60, 1e60)

#: File (or folder) name ending -> format name: what ``load`` reads by name. Folders are read by
#: what they hold as well (``format_of``): Zarr metadata, TIFF slices or DICOM files.
FORMATS = {
    ".nrrd": "nrrd",
    ".nhdr": "nrrd",
    ".nii": "nifti",
    ".nii.gz": "nifti",
    ".mha": "metaimage",
    ".mhd": "metaimage",
    ".tif": "tiff",
    ".tiff": "tiff",
    ".npy": "npy",
    ".npz": "npz",
    ".dcm": "dicom",
    ".zarr": "ome-zarr",
}
#: Zarr metadata files (v3 ``zarr.json``; v2 ``.zarray``, ``.zattrs``, ``.zgroup``): a folder
#: holding one is a Zarr hierarchy.
ZARR_METADATA = ("zarr.json", ".zarray", ".zattrs", ".zgroup")
#: The endings of a TIFF slice in a folder of slices.
TIFF_SUFFIXES = tuple(s for s, f in FORMATS.items() if f == "tiff")
#: Endings that are one suffix of a volume file's name, longest first (``.seg.nrrd``, a Slicer
#: segmentation, before ``.nrrd``): what ``volume_stem`` strips.
VOLUME_SUFFIXES = tuple(sorted({*FORMATS, ".seg.nrrd"}, key=len, reverse=True))


def volume_stem(name: str) -> str | None:
    """A volume file's name without its suffix (``ct.nii.gz`` -> ``ct``), None if not a volume name."""
    low = name.lower()
    for suffix in VOLUME_SUFFIXES:
        if low.endswith(suffix) and len(name) > len(suffix):
            return name[: -len(suffix)]
    return None


def is_zarr_folder(path: str | PathLike) -> bool:
    """True for a folder named ``*.zarr`` or holding Zarr metadata (``ZARR_METADATA``)."""
    path = os.fspath(path)
    if not os.path.isdir(path):
        return False
    name = os.path.basename(os.path.normpath(path)).lower()
    return name.endswith(".zarr") or any(os.path.isfile(os.path.join(path, m)) for m in ZARR_METADATA)


def check_affine(affine) -> np.ndarray:
    """``affine`` as a 4x4 float64 index -> world matrix, or ValueError naming what is wrong with it.

    The rules are the core's (``cpp/core/src/scene.cpp``): finite, last row ``0 0 0 1``, the 3x3
    part invertible (|det| above 1e-12 x the product of its column lengths) with every voxel axis
    of a length in ``VOXEL_SIZE_RANGE``."""
    try:
        a = np.array(affine, dtype=np.float64) + 0.0  # + 0.0: no negative zeros
    except (TypeError, ValueError):
        raise ValueError("affine is not a 4x4 matrix of numbers") from None
    if a.shape != (4, 4):
        raise ValueError(f"affine has shape {a.shape}, not (4, 4)")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"affine has non-finite entries:\n{a}")
    if not np.array_equal(a[3], [0.0, 0.0, 0.0, 1.0]):
        raise ValueError(f"affine's last row is {a[3]}, not 0 0 0 1")
    lengths = np.hypot.reduce(a[:3, :3], axis=0)  # no overflow or underflow of the squares
    singular = f"singular affine (the voxel axes do not span 3-D space):\n{a}"
    if not lengths.min() > 0:
        raise ValueError(singular)
    lo, hi = VOXEL_SIZE_RANGE
    for k, n in enumerate(lengths):
        if not lo <= n <= hi:
            raise ValueError(
                f"affine: voxel axis {k} has length {n:g}, outside the supported voxel size {lo:g} .. {hi:g}"
            )
    if not abs(np.linalg.det(a[:3, :3])) > 1e-12 * float(np.prod(lengths)):  # in range: no overflow
        raise ValueError(singular)
    return a


#: Voxels per slab when a statistic walks the array in pieces (bounded temporary memory).
_SLAB_VOXELS = 1 << 22
#: Integer ranges up to this size are counted with np.bincount, wider ones with np.unique.
_BINCOUNT_RANGE = 1 << 20


class VolumeError(ValueError):
    """A file that cannot be read as a 3-D volume. The message names the file and the problem."""


def volume_error(path: str | PathLike, problem: str) -> VolumeError:
    return VolumeError(f"{path}: {problem}")


@dataclass(frozen=True)
class LabelInfo:
    """Name and colour of one label; ``color`` is RGB floats in 0..1, or None when unknown."""

    name: str
    color: tuple[float, float, float] | None = None


@dataclass(eq=False)
class LabelVolume:
    """A volume read from a file.

    ``data`` is indexed ``[x, y, z]`` in native byte order; ``affine`` (4x4 float64) maps the index
    point ``(i, j, k, 1)`` to RAS world coordinates; ``kind`` is ``"labels"`` or ``"gray"``;
    ``labels`` maps every nonzero label present to its LabelInfo (empty for gray volumes).
    ``data`` may be a read-only memory map of the file (uncompressed NIfTI, NRRD, MetaImage, NPY).

    ``notes``: what the reader chose and the user may want to know (the pyramid level and its voxel
    size, the other series in a DICOM folder); ``warnings``: what looks wrong but was accepted
    (uneven slice gaps within tolerance, gantry tilt, overlapping segments). ``options``: the read
    options as resolved (e.g. the pyramid level chosen by the memory budget, the DICOM series UID):
    ``load(path, **options)`` reads the same volume again.
    """

    data: np.ndarray
    affine: np.ndarray
    kind: str
    labels: dict[int, LabelInfo] = field(default_factory=dict)
    path: str = ""
    format: str = ""
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    options: dict = field(default_factory=dict)
    _counts: dict[int, int] | None = field(default=None, repr=False)

    @property
    def shape(self) -> tuple[int, int, int]:
        nx, ny, nz = self.data.shape
        return (int(nx), int(ny), int(nz))

    @property
    def spacing(self) -> tuple[float, float, float]:
        """Length in world units of one index step along each axis."""
        sx, sy, sz = np.linalg.norm(self.affine[:3, :3], axis=0)
        return (float(sx), float(sy), float(sz))

    @property
    def origin(self) -> tuple[float, float, float]:
        """World position of sample (0, 0, 0)."""
        ox, oy, oz = self.affine[:3, 3]
        return (float(ox), float(oy), float(oz))

    def index_to_world(self, ijk) -> np.ndarray:
        """World positions of index points: ``(3,)`` or ``(N, 3)`` in, the same shape out."""
        p = np.asarray(ijk, dtype=np.float64)
        return p @ self.affine[:3, :3].T + self.affine[:3, 3]

    def _mapping(self):
        import mmap

        base = self.data
        while isinstance(base, np.ndarray) and base.base is not None:
            base = base.base
        return base if isinstance(base, mmap.mmap) else None

    @property
    def memory_mapped(self) -> bool:
        """True when ``data`` is a view of a memory-mapped file (not a copy in memory)."""
        return self._mapping() is not None

    def release_pages(self) -> int:
        """Hand the resident pages of memory-mapped ``data`` back to the kernel: they stop counting
        in this process's memory and are read from the file again when touched (the mapping is
        read-only, so nothing is lost). Call it once the samples were used (a scene prepared
        from them). Returns the bytes of the mapping advised; 0 for data in memory or where the
        system has no ``madvise``."""
        import mmap

        m = self._mapping()
        advice = getattr(mmap, "MADV_DONTNEED", None)
        if m is None or advice is None or not hasattr(m, "madvise"):
            return 0
        try:
            m.madvise(advice)
        except (OSError, ValueError):
            return 0
        return len(m)

    def spill(self, folder=None) -> int:
        """Move samples held in memory into an unnamed temporary file (in ``folder``, default the
        system's temporary folder) and memory-map it read-only in their place: the same array, but
        its pages are the file's, which :meth:`release_pages` can hand back, as for a raw source
        mapped directly. The file has no name and vanishes with the mapping. Returns the bytes
        moved (0 when ``data`` is a memory map already)."""
        import tempfile

        if self.memory_mapped:
            return 0
        data = self.data
        order: Literal["C", "F"] = "F" if data.flags.f_contiguous and not data.flags.c_contiguous else "C"
        with tempfile.TemporaryFile(dir=folder) as fh:
            if data.flags.c_contiguous or data.flags.f_contiguous:
                flat = data.reshape(-1, order=order).data.cast("B")
                for start in range(0, len(flat), 64 << 20):
                    fh.write(flat[start : start + (64 << 20)])
            else:
                step = max(1, (64 << 20) // max(1, data[:1].nbytes))
                for k in range(0, data.shape[0], step):
                    fh.write(np.ascontiguousarray(data[k : k + step]).data)
            fh.flush()
            mapped = np.memmap(fh, dtype=data.dtype, mode="r", shape=data.shape, order=order)
        self.data = mapped.view(np.ndarray)
        return int(data.nbytes)

    def label_counts(self) -> dict[int, int]:
        """Voxel count of every value present (0 included), for integer data (counted once)."""
        if self._counts is None:
            self._counts = label_counts(self.data)
        return dict(self._counts)

    def otsu_threshold(self, bins: int = 256) -> float:
        """Otsu's threshold on a ``bins``-bin histogram of the samples (skimage's value for float data)."""
        return otsu_threshold(self.data, bins)


def slabs(data: np.ndarray):
    """Yield 1-D pieces of ``data`` (views where the layout allows), together covering every sample once."""
    if data.size == 0:
        return
    axis = int(np.argmax([abs(s) if n > 1 else 0 for s, n in zip(data.strides, data.shape, strict=True)]))
    n = data.shape[axis]
    step = max(1, _SLAB_VOXELS // max(1, data.size // n))
    index = [slice(None)] * data.ndim
    for start in range(0, n, step):
        index[axis] = slice(start, start + step)
        yield data[tuple(index)].ravel(order="K")


def label_counts(data: np.ndarray) -> dict[int, int]:
    data = np.asarray(data)
    if data.dtype == np.bool_:
        data = data.view(np.uint8)
    if data.dtype.kind not in "ui":
        raise ValueError(f"label_counts() needs integer data, not {data.dtype}")
    if data.size == 0:
        return {}
    lo, hi = int(data.min()), int(data.max())
    if hi - lo >= _BINCOUNT_RANGE:
        values, counts = np.unique(data, return_counts=True)
        return {int(v): int(c) for v, c in zip(values, counts, strict=True)}
    total = np.zeros(hi - lo + 1, dtype=np.int64)
    for piece in slabs(data):
        if piece.dtype.kind == "u":
            if lo:
                piece = piece - piece.dtype.type(lo)  # no wrap: every sample >= lo
            if piece.dtype.itemsize >= 8:
                piece = piece.astype(np.intp)  # bincount will not cast uint64 itself
        elif lo:
            piece = piece.astype(np.intp) - lo
        total += np.bincount(piece, minlength=total.size)
    present = np.flatnonzero(total)
    return {int(v) + lo: int(total[v]) for v in present}


def otsu_threshold(data: np.ndarray, bins: int = 256) -> float:
    """Otsu (1979): the cut of a ``bins``-bin histogram over [min, max] that maximises the
    between-class variance. Returns the centre of the last bin of the lower class, the value
    skimage.filters.threshold_otsu(nbins=bins) gives for float data (NaN samples are ignored)."""
    data = np.asarray(data)
    if data.dtype == np.bool_:
        data = data.view(np.uint8)
    if data.dtype.kind not in "uif":
        raise ValueError(f"otsu_threshold() needs numeric data, not {data.dtype}")
    if data.dtype.kind == "f":
        lo, hi = float(np.nanmin(data)), float(np.nanmax(data))
    else:
        lo, hi = float(data.min()), float(data.max())
    if not (np.isfinite(lo) and np.isfinite(hi)):
        raise ValueError("otsu_threshold() needs finite samples")
    if lo == hi:
        return lo
    hist = np.zeros(bins, dtype=np.int64)
    for piece in slabs(data):
        hist += np.histogram(piece, bins=bins, range=(lo, hi))[0]
    edges = np.linspace(lo, hi, bins + 1)
    centers = 0.5 * (edges[:-1] + edges[1:])
    w0 = np.cumsum(hist)[:-1].astype(np.float64)  # weight of the lower class for cut after bin k
    total = float(hist.sum())
    w1 = total - w0
    s0 = np.cumsum(hist * centers)[:-1]
    mean_all = float((hist * centers).sum()) / total
    with np.errstate(divide="ignore", invalid="ignore"):
        # between-class variance w0 w1 (m0 - m1)^2 / total^2, written with the lower class only
        between = (mean_all * w0 - s0) ** 2 / (w0 * w1)
    between[(w0 == 0) | (w1 == 0)] = -1.0
    k = int(np.argmax(between))
    return float(centers[k])
