"""NRRD reader: ``.nrrd`` (attached data) and ``.nhdr`` (detached data files).

pynrrd parses and types the header fields; the data is decoded here (``_decode``) because pynrrd
1.1 cannot read multi-file data (``data file: LIST`` or ``data file: <format> <min> <max> <step>``,
e.g. VTK's headsq ``quarter.%d 1 93 1``), reads whatever follows the header without a size check and
inflates without a bound. Raw data in one file is memory-mapped (``opts.mmap``).
Orientation: ``space directions`` (+ ``space origin``) give the affine,
else ``spacings`` a diagonal one (real headers may carry ``space`` together with ``spacings``; the
spacings are used then). World coordinates are converted to RAS: LPS flips x and y, LAS flips x;
spaces without an anatomical meaning (``scanner-xyz``, ``3D-right-handed``, ``3D-left-handed``) are
taken as they are.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from . import _decode
from ._colortable import slicer_segments
from ._volume import volume_error

_MAX_HEADER_BYTES = 8 << 20
_MAX_LINE = 1 << 20

_TYPES = {
    "i1": ("signed char", "int8", "int8_t"),
    "u1": ("uchar", "unsigned char", "uint8", "uint8_t"),
    "i2": ("short", "short int", "signed short", "signed short int", "int16", "int16_t"),
    "u2": ("ushort", "unsigned short", "unsigned short int", "uint16", "uint16_t"),
    "i4": ("int", "signed int", "int32", "int32_t"),
    "u4": ("uint", "unsigned int", "uint32", "uint32_t"),
    "i8": ("longlong", "long long", "long long int", "signed long long", "signed long long int", "int64", "int64_t"),
    "u8": ("ulonglong", "unsigned long long", "unsigned long long int", "uint64", "uint64_t"),
    "f4": ("float",),
    "f8": ("double",),
}
_TYPE_OF = {name: code for code, names in _TYPES.items() for name in names}
_ENCODING_OF = {
    "raw": "raw",
    "gzip": "gzip",
    "gz": "gzip",
    "bzip2": "bzip2",
    "bz2": "bzip2",
    "ascii": "ascii",
    "text": "ascii",
    "txt": "ascii",
}
# sign of each world axis when converting the NRRD space to RAS; None: no anatomical meaning
_TO_RAS = {
    "right-anterior-superior": (1, 1, 1),
    "ras": (1, 1, 1),
    "left-anterior-superior": (-1, 1, 1),
    "las": (-1, 1, 1),
    "left-posterior-superior": (-1, -1, 1),
    "lps": (-1, -1, 1),
    "scanner-xyz": None,
    "3d-right-handed": None,
    "3d-left-handed": None,
}


def _split_header(path: Path):
    """Header lines (magic first), the data file field (or None), the LIST names and the data offset."""
    lines, data_file, names = [], None, []
    with open(path, "rb") as fh:
        magic = fh.readline(64)
        if not magic.startswith(b"NRRD"):
            raise volume_error(path, "not a NRRD file (no NRRD magic line)")
        lines.append(magic.decode("ascii", "replace").strip())
        ended = False
        while fh.tell() <= _MAX_HEADER_BYTES:
            raw = fh.readline(_MAX_LINE)
            if not raw:
                break
            if not raw.endswith(b"\n") and len(raw) == _MAX_LINE:
                raise volume_error(path, "garbled NRRD header (a line longer than 1 MiB)")
            line = raw.decode("utf-8", "replace").rstrip("\r\n")
            if data_file == "LIST":
                if line.strip():
                    names.append(line.strip())
                continue
            if not line.strip():
                ended = True
                break
            if line.startswith("#"):
                continue
            m = re.match(r"(data ?file):(?!=)(.*)", line)
            if m:
                data_file = m.group(2).strip()
                if data_file.split()[:1] == ["LIST"]:
                    names.append(data_file)  # the first entry keeps LIST and its optional subdim
                    data_file = "LIST"
                continue
            lines.append(line)
        else:
            raise volume_error(path, "garbled NRRD header (no end within 8 MiB)")
        offset = fh.tell()
    return lines, data_file, names, offset, ended


def _parse(path: Path, lines: list[str]) -> dict:
    import nrrd

    try:
        return nrrd.read_header(lines)
    except (nrrd.NRRDError, ValueError, TypeError, IndexError, KeyError) as exc:
        raise volume_error(path, f"bad NRRD header: {exc}") from None


def _data_files(path: Path, data_file, names, offset, ended, sizes):
    """``[(file, offset)]`` holding the data and the dimension of the piece in each file."""
    dim = len(sizes)
    base = path.parent
    if data_file is None:
        if not ended:
            raise volume_error(path, "NRRD header has neither attached data (a blank line) nor a data file")
        return [(path, offset)], dim
    if data_file == "LIST":
        parts = names[0].split()
        if not names[1:]:
            raise volume_error(path, "'data file: LIST' names no files")
        subdim = int(parts[1]) if len(parts) > 1 and parts[1].isdigit() else dim - 1
        return [(base / n, 0) for n in names[1:]], subdim
    if "%" in data_file and len(data_file.split()) >= 4:
        files, subdim = _decode.pattern_files(path, base, data_file, sizes, dim - 1)
        return [(f, 0) for f in files], subdim
    return [(base / data_file, 0)], dim


def _spatial_axes(header: dict, sizes: list[int]) -> list[int]:
    """The 3 spatial axes when there are no space directions: by ``kinds``, else the non-singleton ones."""
    dim = len(sizes)
    if dim == 3:
        return [0, 1, 2]
    kinds = [str(k).lower() for k in header.get("kinds", [])]
    if len(kinds) == dim:
        axes = [i for i in range(dim) if kinds[i] in ("domain", "space")]
        if len(axes) == 3:
            return axes
    axes = [i for i in range(dim) if sizes[i] > 1]
    return axes if len(axes) == 3 else [0, 1, 2]


def _geometry(path: Path, header: dict, sizes: list[int], warnings: list[str]) -> tuple[np.ndarray, list[int]]:
    """Affine (in RAS) and the indices of the spatial axes."""
    dim = len(sizes)
    dirs = header.get("space directions")
    space = str(header.get("space", "")).strip().lower()
    if space and space not in _TO_RAS:
        raise volume_error(path, f"unsupported NRRD space {header['space']!r}")
    sdim = header.get("space dimension", 3 if space else None)
    if sdim not in (None, 3):
        raise volume_error(path, f"space dimension {sdim} is not 3")
    affine = np.eye(4)
    if dirs is not None:
        dirs = np.asarray(dirs, dtype=np.float64)
        if dirs.ndim != 2 or dirs.shape != (dim, 3):
            raise volume_error(path, f"space directions have shape {dirs.shape}, expected ({dim}, 3)")
        spatial = [i for i in range(dim) if not np.all(np.isnan(dirs[i]))]
        if len(spatial) != 3:
            raise volume_error(path, f"{len(spatial)} spatial axes in space directions, need 3")
        affine[:3, :3] = dirs[spatial].T
    else:
        spatial = _spatial_axes(header, sizes)
        spacings = np.asarray(header.get("spacings", np.ones(dim)), dtype=np.float64)
        if spacings.shape != (dim,):
            raise volume_error(path, f"{spacings.size} spacings for {dim} axes")
        spacings = spacings[spatial]
        unknown = [k for k in range(3) if not np.isfinite(spacings[k])]
        if unknown:  # NRRD's NaN: no spacing known for that axis
            warnings.append(
                f"no spacing on axis {', '.join('xyz'[k] for k in unknown)} (NaN in 'spacings'): taken as 1"
            )
        affine[:3, :3] = np.diag(np.where(np.isfinite(spacings), spacings, 1.0))
    if "space origin" in header:
        org = np.asarray(header["space origin"], dtype=np.float64)
        if org.shape != (3,):
            raise volume_error(path, f"space origin {org} is not a 3-vector")
        affine[:3, 3] = org
    flip = _TO_RAS.get(space)
    if flip is not None:
        affine[:3] *= np.asarray(flip, dtype=np.float64)[:, None]
    return affine, spatial


def read(path: Path, opts) -> dict:
    lines, data_file, names, offset, ended = _split_header(path)
    header = _parse(path, lines)
    for field in ("dimension", "type", "encoding", "sizes"):
        if field not in header:
            raise volume_error(path, f"NRRD header is missing the required field '{field}'")
    dim, sizes = int(header["dimension"]), [int(n) for n in np.atleast_1d(header["sizes"])]
    if len(sizes) != dim:
        raise volume_error(path, f"dimension {dim} but {len(sizes)} sizes")
    count = _decode.check_voxels(path, sizes)
    if dim < 3:
        raise volume_error(path, f"{dim}-D data of sizes {sizes} is not a 3-D volume")
    code = _TYPE_OF.get(str(header["type"]).strip().lower())
    if code is None:
        raise volume_error(path, f"unsupported NRRD type {header['type']!r}")
    encoding = _ENCODING_OF.get(str(header["encoding"]).strip().lower())
    if encoding is None:
        raise volume_error(path, f"unsupported NRRD encoding {header['encoding']!r}")
    dtype = np.dtype(code)
    if dtype.itemsize > 1 and encoding != "ascii":
        endian = str(header.get("endian", "")).strip().lower()
        if endian not in ("little", "big"):
            raise volume_error(path, "NRRD header needs 'endian: little' or 'endian: big' for multi-byte samples")
        dtype = dtype.newbyteorder("<" if endian == "little" else ">")
    warnings: list[str] = []
    affine, spatial = _geometry(path, header, sizes, warnings)
    others = [i for i in range(dim) if i not in spatial]
    if any(sizes[i] != 1 for i in others):
        raise volume_error(path, f"{dim}-D data of sizes {sizes} is not a 3-D volume")
    files, subdim = _data_files(path, data_file, names, offset, ended, sizes)
    if not 1 <= subdim <= dim:
        raise volume_error(path, f"bad data file sub-dimension {subdim}")
    per_file = int(np.prod(sizes[:subdim], dtype=np.int64))
    if per_file * len(files) != count:
        raise volume_error(
            path, f"{len(files)} data files of {per_file} samples each do not make the {count} samples of sizes {sizes}"
        )
    flat = _decode.read_files(
        path,
        files,
        dtype=dtype,
        count=count,
        encoding=encoding,
        line_skip=int(header.get("line skip", header.get("lineskip", 0))),
        byte_skip=int(header.get("byte skip", header.get("byteskip", 0))),
        mmap=opts.mmap,
        progress=opts.progress,
    )
    data = flat.reshape(sizes[::-1]).T  # x fastest in the file -> [x, y, z] (Fortran-ordered view)
    if others:
        data = data.reshape([sizes[i] for i in spatial], order="F")
    table = slicer_segments(header)
    return {
        "data": data,
        "affine": affine,
        "table": table,
        "hint": "labels" if table else None,
        "format": "nrrd",
        "warnings": warnings,
    }
