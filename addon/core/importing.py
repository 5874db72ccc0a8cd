"""Reading a volume for import, with every check made before any Blender data is created.

``read_for_import`` either returns everything the object will hold or raises ``VolumeError``
(a ``ValueError``) whose message names the file and the problem; the operator reports that
message and leaves the scene as it was. It may run on a worker thread (``core.import_job``):
``progress(fraction, message)`` returning False cancels it (``cdray.io.ReadCancelled``).

Sources: files, folders of TIFF slices, DICOM series folders (a DICOM slice file imports its
series: the source becomes its folder + the series UID), OME-Zarr folders. ``options`` are
``cdray.io.load``'s (``level``, ``max_bytes``, ``time``, ``channel``, ``label``, ``series``); the
ones the reader resolved are recorded in the stamp, so the object reads the same volume again.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from cdray.io import FORMATS, READ_OPTIONS

from . import cache as _cache
from . import labels as _labels
from . import placement, stamp

if TYPE_CHECKING:
    from cdray.io import LabelVolume

#: The import operator's kind choices -> cdray.io.load's ``kind``.
KINDS = {"AUTO": None, "LABELS": "labels", "GRAY": "gray"}

#: File name endings offered by the importer (folders of TIFF slices or DICOM files and OME-Zarr
#: folders are accepted too).
EXTENSIONS = tuple(FORMATS)


def import_error_message(path: str, exc: BaseException) -> str:
    """What the importer reports when ``path`` cannot be read: the reader's message names the file
    (as ``pathlib`` writes it: no trailing slash); prefix it only when it does not."""
    message = str(exc)
    named = {path, os.fspath(os.path.normpath(path))} if path else set()
    return message if any(p and p in message for p in named) else f"Cannot import {path}: {message}"


def volume_error(path, problem: str) -> ValueError:
    import cdray.io

    return cdray.io.VolumeError(f"{path}: {problem}")


@dataclass(eq=False)
class ImportedVolume:
    """A volume read and checked, with what its Blender object will store."""

    path: str  # absolute source path (file or folder)
    name: str  # object name
    volume: LabelVolume
    unit_scale: float
    matrix_world: np.ndarray  # 4x4 float64
    stamp: stamp.SourceStamp
    rows: list = field(default_factory=list)  # [LabelRow], labels only
    otsu: float | None = None  # gray only
    value_range: tuple[float, float] = (0.0, 0.0)
    placement_warnings: list = field(default_factory=list)  # what the object's transform cannot hold

    @property
    def notes(self) -> list:
        """What the reader chose (pyramid level, series) and its doubts, as report lines."""
        return list(self.volume.notes)

    @property
    def warnings(self) -> list:
        return list(self.volume.warnings) + list(self.placement_warnings)

    @property
    def kind(self) -> str:
        return self.volume.kind


def object_name(path: str) -> str:
    path = os.path.normpath(path)
    base = os.path.basename(path)
    if os.path.isdir(path):
        return base[: -len(".zarr")] if base.lower().endswith(".zarr") and len(base) > 5 else base
    return stamp.stem(base)


def value_range(data: np.ndarray) -> tuple[float, float]:
    if data.dtype.kind == "f":
        return float(np.nanmin(data)), float(np.nanmax(data))
    return float(data.min()), float(data.max())


def _check_options(options) -> dict:
    options = dict(options or {})
    bad = sorted(set(options) - set(READ_OPTIONS))
    if bad:
        raise ValueError(f"unknown import options {bad}; known: {', '.join(READ_OPTIONS)}")
    return {k: v for k, v in options.items() if v is not None}


def read_for_import(
    path,
    kind: str | None = None,
    unit_scale: float = placement.DEFAULT_UNIT_SCALE,
    *,
    options: dict | None = None,
    progress=None,
) -> ImportedVolume:
    """Read ``path`` (a volume file or folder) as ``kind`` (None: guess, "labels", "gray") with
    the read ``options`` and prepare what the import creates. Raises ``cdray.io.VolumeError``,
    or ``cdray.io.ReadCancelled`` when ``progress`` returned False."""
    import cdray.io

    path = os.path.normpath(os.path.abspath(os.fspath(path)))
    if kind not in (None, "labels", "gray"):
        raise ValueError(f"kind must be None, 'labels' or 'gray', not {kind!r}")
    if not (np.isfinite(unit_scale) and unit_scale > 0):
        raise volume_error(path, f"the import scale must be a positive number, not {unit_scale!r}")
    options = _check_options(options)
    report = cdray.io.Progress(progress)
    sig = stamp.signature(path)
    try:
        volume = cdray.io.load(path, kind=kind, progress=report.part(0.0, 0.85), **options)
    except ImportError as exc:  # a reader's library missing from this Python
        raise volume_error(
            path, f"cannot read this format here: the Python package {exc.name or exc} is not installed"
        ) from None
    if volume.format == "dicom" and os.path.isfile(path):  # a slice: the source is its series' folder
        path = os.path.dirname(path)
        sig = stamp.signature(path)
    if sig is None:
        raise volume_error(path, "no such file or folder")
    _cache.spill_large(volume)  # large volumes read into memory: memory-mapped from a temporary file
    recorded = dict(volume.options)  # what the reader used, resolved (level, series UID); {} for plain files
    hashing = report.part(0.85, 1.0)
    digest = stamp.data_hash(volume.data, volume.affine, progress=lambda f: hashing(f, "checking the data"))
    matrix = placement.object_matrix(volume.affine, unit_scale)
    record = stamp.SourceStamp(sig.size, sig.mtime_ns, sig.files, digest, recorded)
    name = object_name(path)
    if options.get("label"):
        name = f"{name} {options['label']}"
    out = ImportedVolume(
        path=path,
        name=name,
        volume=volume,
        unit_scale=float(unit_scale),
        matrix_world=matrix,
        stamp=record,
        value_range=value_range(volume.data),
    )
    sheared = placement.shear_warning(matrix)
    if sheared:
        out.placement_warnings.append(sheared)
    if volume.kind == "labels":
        out.rows = _labels.rows_of(volume)
    else:
        out.otsu = float(volume.otsu_threshold())
    volume.release_pages()  # a memory-mapped source stays on disk until a cast reads it
    return out
