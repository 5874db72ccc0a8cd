"""Volume readers for cdray: label and gray-level volumes from files, placed in RAS world space.

``load(path)`` reads NRRD (``.nrrd``, ``.nhdr``), NIfTI (``.nii``, ``.nii.gz``), MetaImage (``.mha``,
``.mhd``), TIFF stacks (``.tif``/``.tiff`` or a folder of slices), NumPy (``.npy``, ``.npz``),
OME-Zarr (a ``.zarr`` folder, NGFF 0.4 and 0.5, and its label images) and DICOM (a folder holding a
series, one slice of it, or a DICOM-SEG file) into a :class:`LabelVolume`: ``data`` indexed
[x, y, z] in the stored dtype (native byte order; bool as uint8; float16 as float32), a 4x4
index -> world ``affine`` (``world = A @ [i, j, k, 1]``, sample ``(i, j, k)`` at index point
``(i, j, k)``), the ``kind`` and the label table. Uncompressed NIfTI, NRRD, MetaImage and NPY data
is memory-mapped read-only instead of copied (``mmap=False`` reads it into memory).

Pure Python + numpy; the format libraries (pynrrd, nibabel, tifffile, zarr, pydicom) are imported
only when a file of theirs is read. Never imports ``cdray._core``.
"""

from __future__ import annotations

from os import PathLike
from pathlib import Path

from ._colortable import read_color_table, table_beside
from ._finish import MAX_GUESSED_LABELS, guess_kind
from ._finish import finish as _finish
from ._options import READ_OPTIONS, ReadOptions
from ._progress import Progress, ReadCancelled
from ._volume import (
    DEFAULT_MAX_BYTES,
    FORMATS,
    MAX_LABEL,
    MAX_VOXELS,
    TIFF_SUFFIXES,
    VOLUME_SUFFIXES,
    ZARR_METADATA,
    LabelInfo,
    LabelVolume,
    VolumeError,
    check_affine,
    is_zarr_folder,
    label_counts,
    otsu_threshold,
    volume_error,
    volume_stem,
)

__all__ = [
    "load",
    "LabelVolume",
    "LabelInfo",
    "VolumeError",
    "ReadCancelled",
    "Progress",
    "read_color_table",
    "guess_kind",
    "label_counts",
    "otsu_threshold",
    "FORMATS",
    "TIFF_SUFFIXES",
    "VOLUME_SUFFIXES",
    "volume_stem",
    "ZARR_METADATA",
    "is_zarr_folder",
    "check_affine",
    "MAX_LABEL",
    "MAX_VOXELS",
    "MAX_GUESSED_LABELS",
    "DEFAULT_MAX_BYTES",
    "READ_OPTIONS",
    "format_of",
]


def format_of(path: str | PathLike) -> str:
    """The format ``load`` reads ``path`` as: a name of ``FORMATS``' values. Folders: OME-Zarr (Zarr
    metadata or a ``.zarr`` name), TIFF slices (TIFF files in it), else DICOM; files: by name,
    else DICOM when it has the DICOM preamble. A VolumeError when it is none of these."""
    path = Path(path)
    if path.is_dir():
        if is_zarr_folder(path):
            return "ome-zarr"
        try:
            names = [p for p in path.iterdir() if p.is_file()]
        except OSError as exc:
            raise volume_error(path, f"cannot list the folder: {exc}") from None
        if any(p.suffix.lower() in TIFF_SUFFIXES for p in names):
            return "tiff"
        from ._dicom import is_dicom_file

        if any(is_dicom_file(p) for p in names):
            return "dicom"
        raise volume_error(path, "folder holds no .tif/.tiff slices, no DICOM files and no Zarr metadata")
    name = path.name.lower()
    for suffix in sorted(FORMATS, key=len, reverse=True):
        if name.endswith(suffix):
            return FORMATS[suffix]
    from ._dicom import is_dicom_file

    if path.is_file() and is_dicom_file(path):
        return "dicom"
    raise volume_error(
        path,
        f"unknown file type {path.suffix!r}; known: {', '.join(FORMATS)}, DICOM files, "
        "or a folder of TIFF slices, DICOM files or OME-Zarr",
    )


def _reader(fmt: str):
    if fmt == "nrrd":
        from ._nrrd import read
    elif fmt == "nifti":
        from ._nifti import read
    elif fmt == "metaimage":
        from ._metaimage import read
    elif fmt == "tiff":
        from ._tiff import read
    elif fmt == "npy":
        from ._numpy import read_npy as read
    elif fmt == "npz":
        from ._numpy import read_npz as read
    elif fmt == "ome-zarr":
        from ._omezarr import read
    else:
        from ._dicom import read
    return read


#: The reader each format option is for, and the options' defaults where they are not None.
_OPTION_FORMAT = {
    "level": "ome-zarr",
    "time": "ome-zarr",
    "channel": "ome-zarr",
    "label": "ome-zarr",
    "series": "dicom",
}
_OPTION_DEFAULT = {"time": 0, "channel": 0}


def _unused_options(fmt: str, **given) -> list[str]:
    """Warnings for the format options given (not at their defaults) that ``fmt`` has no use for."""
    return [
        f"{k}={v!r} ignored: it is an option of {_OPTION_FORMAT[k]} sources, this is {fmt}"
        for k, v in given.items()
        if v != _OPTION_DEFAULT.get(k) and fmt != _OPTION_FORMAT[k]
    ]


def load(
    path: str | PathLike,
    *,
    kind: str | None = None,
    color_table: str | PathLike | None = None,
    mmap: bool = True,
    level: int | None = None,
    max_bytes: int = DEFAULT_MAX_BYTES,
    time: int = 0,
    channel: int = 0,
    label: str | None = None,
    series: str | int | None = None,
    progress=None,
) -> LabelVolume:
    """Read a volume file (or a folder: TIFF slices, a DICOM series, OME-Zarr) into a :class:`LabelVolume`.

    ``kind``: ``"labels"`` or ``"gray"`` to override the guess (integer data with at most
    1024 non-negative values laid out in regions is labels; floats, negative values, many values or
    noise are gray). Float data read as labels must hold whole numbers; it becomes uint8/16/32.
    ``color_table``: a colour-table file naming the labels; by default names come from the file
    (Slicer segmentation fields, npz ``label_names``, OME-Zarr ``image-label``, DICOM-SEG segments)
    or a table beside it (``<stem>.ctbl``, ``.label``, ``.txt``, ``.lut``, ``.csv``, ``.json``).
    ``mmap``: memory-map uncompressed data (raw NIfTI, NRRD, MetaImage, NPY) read-only.

    OME-Zarr: ``level`` (pyramid level; default the finest whose samples fit ``max_bytes``),
    ``time``, ``channel`` (index on the ``t`` / ``c`` axes), ``label`` (a label image of the
    ``labels/`` group, or give its path ``<image>.zarr/labels/<name>``). DICOM: ``series`` (a
    SeriesInstanceUID or SeriesNumber; default the largest series in the folder).

    ``progress(fraction, message)`` is called now and then from this thread; returning False
    cancels (:class:`ReadCancelled`). Any problem with the file is a :class:`VolumeError`; what
    was chosen (level, series) is in the volume's ``notes``, doubts in its ``warnings``.
    """
    if kind not in (None, "labels", "gray"):
        raise ValueError(f"kind must be None, 'labels' or 'gray', not {kind!r}")
    opts = ReadOptions(
        mmap=bool(mmap),
        level=level,
        max_bytes=max_bytes,
        time=time,
        channel=channel,
        label=label,
        series=None if series is None else str(series),  # a SeriesNumber given as a number
        progress=Progress(progress, 0.0, 0.85),
    )
    path = Path(path)
    if not path.exists():
        raise volume_error(path, "no such file or folder")
    fmt = format_of(path)
    if fmt not in ("tiff", "ome-zarr", "dicom") and not path.is_file():
        raise volume_error(path, "not a file")
    try:
        found = _reader(fmt)(path, opts)
    except (VolumeError, ReadCancelled):
        raise
    except MemoryError:
        raise volume_error(path, "not enough memory to read the volume") from None
    except (OSError, EOFError) as exc:
        raise volume_error(path, f"cannot read: {exc}") from None
    table = found["table"]
    hint = found["hint"]
    if color_table is not None:
        table = read_color_table(color_table)
        hint = "labels"
    elif not table and path.is_file():
        beside = table_beside(path)
        if beside:
            table, hint = beside, "labels"
    vol = _finish(
        path,
        found["data"],
        found["affine"],
        fmt=found["format"],
        kind=kind,
        hint=hint,
        table=table,
        progress=Progress(progress, 0.85, 1.0),
    )
    vol.notes = list(found.get("notes", []))
    vol.warnings = list(found.get("warnings", [])) + _unused_options(
        fmt, level=level, time=time, channel=channel, label=label, series=series
    )
    vol.options = dict(found.get("options", {}))
    return vol
