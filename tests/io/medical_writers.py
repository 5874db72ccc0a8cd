"""Writers of the test files for the OME-Zarr and DICOM readers, each through the format's own
reference library: ome-zarr's writer, pydicom (a series from a known RAS affine), highdicom
(DICOM-SEG). ``expected`` values are derived here from what was written, never from cdray.io.
Shared by tests/io and tests/addon (which put this folder on sys.path)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from reference import geometry

LPS = np.diag([-1.0, -1.0, 1.0, 1.0])  # RAS <-> LPS (its own inverse)


def oblique_affine(spacing=(0.7, 0.9, 2.5), origin=(-80.25, 40.5, 12.0), axis=(1, 2, 3), degrees=25.0):
    """reference.geometry.oblique_affine with this suite's geometry."""
    return geometry.oblique_affine(spacing, origin, axis, degrees)


def label_phantom(shape=(20, 16, 10), dtype=np.uint8) -> np.ndarray:
    """Boxes with labels 1, 2 and 4 touching the first and the last slice (asymmetric)."""
    v = np.zeros(shape, dtype=dtype)
    v[2:9, 3:10, 0:4] = 1
    v[11:18, 4:8, 3:8] = 2
    v[3:6, 11:15, 6:] = 4
    return v


# --- OME-Zarr -----------------------------------------------------------------------------------


def _ome_writer():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # ome-zarr warns about its own old API on import
        from ome_zarr import writer
        from ome_zarr.format import FormatV04, FormatV05
    return writer, {"0.4": FormatV04(), "0.5": FormatV05()}


def zarr_pyramid(zyx: np.ndarray, levels: int = 3) -> list[np.ndarray]:
    """Level k keeps every 2**k-th sample along y and x (z kept), the pyramid ome-zarr's nearest
    scaler makes, so each level's expected samples are known exactly."""
    return [zyx[:, :: 2**k, :: 2**k] for k in range(levels)]


def zarr_transforms(scale_zyx, translation_zyx, levels: int = 3) -> list[list[dict]]:
    out = []
    for k in range(levels):
        s = [scale_zyx[0], scale_zyx[1] * 2**k, scale_zyx[2] * 2**k]
        out.append([{"type": "scale", "scale": s}, {"type": "translation", "translation": list(translation_zyx)}])
    return out


def expected_affine(scale_zyx, translation_zyx, level: int = 0) -> np.ndarray:
    """The [x, y, z] index -> world affine of ``level``: NGFF's axes reversed."""
    a = np.eye(4)
    s = [scale_zyx[2] * 2**level, scale_zyx[1] * 2**level, scale_zyx[0]]
    a[:3, :3] = np.diag(s)
    a[:3, 3] = translation_zyx[::-1]
    return a


def write_ome_zarr(
    path,
    image_zyx,
    *,
    version="0.4",
    scale=(2.0, 0.5, 0.25),
    translation=(10.0, -3.0, 1.5),
    labels=None,
    label_metadata=None,
    axes="zyx",
    levels=3,
):
    """An OME-Zarr image (``image_zyx`` may carry leading t / c axes named in ``axes``) with a
    ``levels``-level pyramid and scale + translation; ``labels``: {name: label array zyx} written
    as label images with ``label_metadata`` ({name: image-label dict})."""
    import zarr

    writer, formats = _ome_writer()
    fmt = formats[version]
    lead = len(axes) - 3
    group = zarr.open_group(str(path), mode="w", zarr_format=fmt.zarr_format)
    pyramid = [image_zyx[..., :, :: 2**k, :: 2**k] for k in range(levels)]
    transforms = [
        [{"type": t["type"], t["type"]: [1.0 if t["type"] == "scale" else 0.0] * lead + list(t[t["type"]])} for t in ct]
        for ct in zarr_transforms(scale, translation, levels)
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # coordinate_transformations: deprecated, still written
        writer.write_multiscale(pyramid, group, fmt=fmt, axes=axes, coordinate_transformations=transforms)
        for name, lab in (labels or {}).items():
            writer.write_multiscale_labels(
                zarr_pyramid(lab, levels),
                group,
                name,
                fmt=fmt,
                axes="zyx",
                coordinate_transformations=zarr_transforms(scale, translation, levels),
                label_metadata=(label_metadata or {}).get(name),
            )
    return Path(path)


# --- DICOM --------------------------------------------------------------------------------------


def dicom_geometry(affine_ras):
    """(ImageOrientationPatient, PixelSpacing, slice step, origin) in LPS of a RAS index affine
    whose first two columns are orthogonal (as DICOM requires)."""
    lps = LPS @ np.asarray(affine_ras, dtype=np.float64)
    sx, sy = np.linalg.norm(lps[:3, 0]), np.linalg.norm(lps[:3, 1])
    iop = np.concatenate([lps[:3, 0] / sx, lps[:3, 1] / sy])
    return iop, [float(sy), float(sx)], lps[:3, 2], lps[:3, 3]


def write_dicom_series(
    folder,
    values_xyz,
    affine_ras,
    *,
    slope=1.0,
    intercept=0.0,
    stored_dtype=np.uint16,
    bits_stored=None,
    series_uid=None,
    series_number=1,
    description="test series",
    modality="CT",
    frame_of_reference=None,
    skip=(),
    order_seed=0,
    prefix="img",
):
    """Write ``values_xyz`` (the modality values, [x = column, y = row, z = slice]) as single-frame
    slices whose stored values are ``(values - intercept) / slope``; file names in shuffled order
    (so sorting by position is tested). ``skip``: slice indices left out. Returns the file paths
    in slice order (skipped ones left out) and the (series, frame of reference) UIDs."""
    import pydicom
    from pydicom.dataset import FileMetaDataset
    from pydicom.uid import CTImageStorage, ExplicitVRLittleEndian, generate_uid

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    iop, spacing, step, origin = dicom_geometry(affine_ras)
    stored = np.round((np.asarray(values_xyz, dtype=np.float64) - intercept) / slope)
    info = np.iinfo(stored_dtype)
    assert stored.min() >= info.min and stored.max() <= info.max, "values do not fit the stored type"
    assert bits_stored is None or stored.max() < 2**bits_stored, "values do not fit BitsStored"
    stored = stored.astype(stored_dtype)
    nx, ny, nz = stored.shape
    series_uid = series_uid or generate_uid()
    frame_of_reference = frame_of_reference or generate_uid()
    study = generate_uid()
    names = np.random.default_rng(order_seed).permutation(nz)
    paths = []
    for k in range(nz):
        if k in skip:
            continue
        meta = FileMetaDataset()
        meta.MediaStorageSOPClassUID = CTImageStorage
        meta.MediaStorageSOPInstanceUID = generate_uid()
        meta.TransferSyntaxUID = ExplicitVRLittleEndian
        ds = pydicom.Dataset()
        ds.file_meta = meta
        ds.SOPClassUID = CTImageStorage
        ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
        ds.StudyInstanceUID = study
        ds.SeriesInstanceUID = series_uid
        ds.FrameOfReferenceUID = frame_of_reference
        ds.SeriesNumber = series_number
        ds.SeriesDescription = description
        ds.InstanceNumber = k + 1
        ds.Modality = modality
        ds.PatientName = "Test^Phantom"
        ds.PatientID = "cdray-test"
        ds.PatientBirthDate = "19700101"
        ds.PatientSex = "O"
        ds.StudyDate = "20240101"
        ds.StudyTime = "120000"
        ds.StudyID = "1"
        ds.AccessionNumber = "1"
        ds.ReferringPhysicianName = ""
        ds.ImageOrientationPatient = [float(v) for v in iop]
        ds.ImagePositionPatient = [float(v) for v in origin + k * step]
        ds.PixelSpacing = spacing
        ds.SliceThickness = float(np.linalg.norm(step))
        ds.Rows, ds.Columns = ny, nx
        ds.SamplesPerPixel = 1
        ds.PhotometricInterpretation = "MONOCHROME2"
        ds.BitsAllocated = 8 * np.dtype(stored_dtype).itemsize
        ds.BitsStored = bits_stored or ds.BitsAllocated
        ds.HighBit = ds.BitsStored - 1
        ds.PixelRepresentation = 1 if np.dtype(stored_dtype).kind == "i" else 0
        ds.RescaleSlope = slope
        ds.RescaleIntercept = intercept
        ds.PixelData = np.ascontiguousarray(stored[:, :, k].T).tobytes()
        path = folder / f"{prefix}{int(names[k]):04d}.dcm"
        ds.save_as(path, enforce_file_format=True)
        paths.append(path)
    return paths, series_uid, frame_of_reference


def write_dicom_seg(path, source_paths, labels_xyz, segments):
    """A DICOM-SEG (binary) written by highdicom over the source slices ``source_paths`` (in slice
    order): segment ``n`` where ``labels_xyz == n``. ``segments``: {n: (name, (r, g, b) 0..255)}."""
    import highdicom as hd
    import pydicom
    from pydicom.sr.codedict import codes

    sources = [pydicom.dcmread(p) for p in source_paths]
    mask = np.ascontiguousarray(np.asarray(labels_xyz).transpose(2, 1, 0))  # (slices, rows, columns)
    descriptions = [
        hd.seg.SegmentDescription(
            segment_number=n,
            segment_label=name,
            segmented_property_category=codes.SCT.Tissue,
            segmented_property_type=codes.SCT.Tissue,
            algorithm_type=hd.seg.SegmentAlgorithmTypeValues.MANUAL,
            display_color=hd.color.CIELabColor.from_rgb(*rgb),
        )
        for n, (name, rgb) in sorted(segments.items())
    ]
    seg = hd.seg.Segmentation(
        source_images=sources,
        pixel_array=mask,
        segmentation_type=hd.seg.SegmentationTypeValues.BINARY,
        segment_descriptions=descriptions,
        series_instance_uid=hd.UID(),
        series_number=100,
        sop_instance_uid=hd.UID(),
        instance_number=1,
        manufacturer="cdray tests",
        manufacturer_model_name="phantom",
        software_versions="0",
        device_serial_number="1",
    )
    seg.save_as(path)
    con = getattr(seg, "_db_con", None)  # highdicom's frame index (sqlite): closed, not left to the GC
    if con is not None:
        con.close()
    return Path(path)
