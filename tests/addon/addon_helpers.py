"""Small volumes with a known answer, written in every format the importer reads.

Each writer takes data indexed [x, y, z] and the RAS index -> world affine the file should
carry, and writes it in the format's own convention (NRRD/MetaImage headers in LPS, NIfTI in
RAS); ``expected`` is therefore what a correct importer must give back, derived here from the
header written, not from cdray.io.
"""

from __future__ import annotations

import gzip
import zlib
from pathlib import Path

import numpy as np
from reference import geometry

LPS = np.diag([-1.0, -1.0, 1.0, 1.0])  # RAS <-> LPS (its own inverse)


def oblique_affine(spacing=(0.8, 1.25, 2.0), origin=(-12.5, 30.25, 7.0), axis=(1, 2, 3), degrees=30.0):
    """reference.geometry.oblique_affine with this suite's geometry."""
    return geometry.oblique_affine(spacing, origin, axis, degrees)


def diagonal_affine(spacing=(0.8, 1.25, 2.0), origin=(0.0, 0.0, 0.0)):
    a = np.diag([*spacing, 1.0])
    a[:3, 3] = origin
    return a


def label_phantom(shape=(24, 20, 16), dtype=np.uint8) -> np.ndarray:
    """Three boxes and a one-voxel tube with labels 1, 2, 7 and 9 (asymmetric, so a flipped or
    transposed read shows)."""
    v = np.zeros(shape, dtype=dtype)
    v[2:9, 3:10, 2:6] = 1
    v[12:20, 4:8, 5:14] = 2
    v[3:6, 13:18, 9:15] = 7
    v[1:22, 11, 1] = 9
    return v


def gray_phantom(shape=(24, 20, 16), dtype=np.uint16, seed=3) -> np.ndarray:
    """A bright ball (about 3000) in a dark noisy background (about 800)."""
    rng = np.random.default_rng(seed)
    idx = np.indices(shape).astype(np.float64)
    c = (np.asarray(shape, dtype=np.float64) - 1)[:, None, None, None] / 2
    ball = ((idx - c) ** 2).sum(axis=0) < (min(shape) / 3) ** 2
    return (np.where(ball, 3000.0, 800.0) + rng.normal(0, 100, shape)).astype(dtype)


# --- writers: each returns (path, expected RAS affine) ------------------------------------------


def write_nrrd(path, data, affine, *, encoding="gzip"):
    import nrrd

    a_lps = LPS @ affine
    header = {
        "space": "left-posterior-superior",
        "space directions": a_lps[:3, :3].T.copy(),
        "space origin": a_lps[:3, 3].copy(),
        "encoding": encoding,
    }
    nrrd.write(str(path), np.asarray(data), header, index_order="F")
    return Path(path), affine


def write_nhdr_pattern(path, data, spacing=(0.5, 0.75, 1.5)):
    """Detached NRRD header with one raw file per z slice through a ``%03d`` pattern, and
    ``spacings`` (no space: the world is the index frame scaled)."""
    path = Path(path)
    stem = path.name[: -len(".nhdr")]
    nx, ny, nz = data.shape
    typ = {"u1": "uchar", "u2": "ushort", "i2": "short", "f4": "float"}[data.dtype.str[1:]]
    path.write_text(
        "NRRD0004\ndimension: 3\n"
        f"type: {typ}\nsizes: {nx} {ny} {nz}\nspacings: {' '.join(map(str, spacing))}\n"
        f"endian: little\nencoding: raw\ndata file: {stem}.%03d 0 {nz - 1} 1\n"
    )
    for k in range(nz):
        (path.parent / f"{stem}.{k:03d}").write_bytes(
            np.ascontiguousarray(data[:, :, k].T).astype(data.dtype.newbyteorder("<")).tobytes()
        )
    return path, diagonal_affine(spacing)


def write_nifti(path, data, affine):
    import nibabel as nib

    img = nib.Nifti1Image(np.asarray(data), affine)
    img.set_sform(affine, code=1)
    img.set_qform(affine, code=1)
    nib.save(img, str(path))
    return Path(path), affine


def write_metaimage(path, data, affine, *, compressed=False):
    """MetaImage with a raw file beside (.mhd) or the data after the header (.mha); LPS physical space."""
    path = Path(path)
    a_lps = LPS @ affine
    spacing = np.linalg.norm(a_lps[:3, :3], axis=0)
    direction = a_lps[:3, :3] / spacing
    met = {"u1": "MET_UCHAR", "u2": "MET_USHORT", "i2": "MET_SHORT", "i4": "MET_INT", "f4": "MET_FLOAT"}
    blob = np.asarray(data).astype(data.dtype.newbyteorder("<")).tobytes(order="F")
    if compressed:
        blob = zlib.compress(blob)
    lines = [
        "ObjectType = Image",
        "NDims = 3",
        "BinaryData = True",
        "BinaryDataByteOrderMSB = False",
        f"CompressedData = {compressed}",
        # ITK writes the direction column by column: axis 0's direction first.
        "TransformMatrix = " + " ".join(repr(float(v)) for v in direction.T.ravel()),
        "Offset = " + " ".join(repr(float(v)) for v in a_lps[:3, 3]),
        "ElementSpacing = " + " ".join(repr(float(v)) for v in spacing),
        "DimSize = " + " ".join(str(n) for n in data.shape),
        f"ElementType = {met[data.dtype.str[1:]]}",
    ]
    if compressed:
        lines.insert(5, f"CompressedDataSize = {len(blob)}")
    if path.suffix == ".mha":
        path.write_bytes(("\n".join(lines + ["ElementDataFile = LOCAL"]) + "\n").encode() + blob)
    else:
        raw = path.with_suffix(".zraw" if compressed else ".raw")
        raw.write_bytes(blob)
        path.write_text("\n".join(lines + [f"ElementDataFile = {raw.name}"]) + "\n")
    return path, affine


def write_tiff(path, data):
    """Multi-page TIFF (pages = z, rows = y); no spacing: identity affine."""
    import tifffile

    tifffile.imwrite(str(path), np.ascontiguousarray(np.asarray(data).transpose(2, 1, 0)))
    return Path(path), np.eye(4)


def write_tiff_folder(folder, data):
    import tifffile

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(data.shape[2]):
        tifffile.imwrite(str(folder / f"slice_{k:03d}.tif"), np.ascontiguousarray(data[:, :, k].T))
    return folder, np.eye(4)


def write_npy(path, data):
    np.save(str(path), np.asarray(data))
    return Path(path), np.eye(4)


def write_npz(path, data, affine, names=None, colors=None):
    extra = {}
    if names is not None:
        ids = sorted(names)
        extra = {"label_ids": np.array(ids), "label_names": np.array([names[i] for i in ids])}
        if colors is not None:
            extra["label_colors"] = np.array([colors[i] for i in ids], dtype=np.float64)
    np.savez_compressed(str(path), data=np.asarray(data), affine=affine, **extra)
    return Path(path), affine


def write_all_formats(folder, data, affine):
    """Write ``data`` in every format; {case name: (path, expected affine)}."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    cases = {
        "nrrd_gzip": write_nrrd(folder / "vol_gz.nrrd", data, affine),
        "nrrd_raw": write_nrrd(folder / "vol_raw.nrrd", data, affine, encoding="raw"),
        "nhdr_pattern": write_nhdr_pattern(folder / "vol_slices.nhdr", data),
        "nii": write_nifti(folder / "vol.nii", data, affine),
        "nii_gz": write_nifti(folder / "vol_gz.nii.gz", data, affine),
        "mha": write_metaimage(folder / "vol.mha", data, affine),
        "mhd_raw": write_metaimage(folder / "vol_raw.mhd", data, affine),
        "mhd_zlib": write_metaimage(folder / "vol_zlib.mhd", data, affine, compressed=True),
        "tif": write_tiff(folder / "vol.tif", data),
        "tif_folder": write_tiff_folder(folder / "slices", data),
        "npy": write_npy(folder / "vol.npy", data),
        "npz": write_npz(folder / "vol.npz", data, affine),
    }
    return cases


def gzip_bytes(data: bytes) -> bytes:
    return gzip.compress(data)
