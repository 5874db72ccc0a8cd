"""NRRD: attached and detached data, every encoding, endianness, multi-file data, orientation."""

import bz2
import gzip

import nrrd
import numpy as np
import pytest
from io_helpers import blobs, noisy, oblique_affine

LPS_TO_RAS = np.diag([-1.0, -1.0, 1.0, 1.0])


def _lps_header(affine_lps):
    return {
        "space": "left-posterior-superior",
        "space directions": affine_lps[:3, :3].T,
        "space origin": affine_lps[:3, 3],
    }


@pytest.mark.parametrize("encoding", ["raw", "gzip", "bzip2", "ascii"])
@pytest.mark.parametrize("detached", [False, True])
def test_pynrrd_written_files(cio, tmp_path, encoding, detached):
    data = noisy(dtype=np.int16)
    a_lps = oblique_affine()
    path = tmp_path / ("v.nhdr" if detached else "v.nrrd")
    nrrd.write(str(path), data, {**_lps_header(a_lps), "encoding": encoding}, detached_header=detached)
    vol = cio.load(path)
    assert vol.format == "nrrd" and vol.path == str(path)
    assert vol.shape == data.shape and vol.data.dtype == np.int16
    np.testing.assert_array_equal(vol.data, data)
    np.testing.assert_array_equal(vol.data, nrrd.read(str(path), index_order="F")[0])
    np.testing.assert_allclose(vol.affine, LPS_TO_RAS @ a_lps, atol=1e-12)
    ijk = (3, 4, 5)
    lps = a_lps @ [*ijk, 1]
    np.testing.assert_allclose(vol.index_to_world(ijk), [-lps[0], -lps[1], lps[2]], atol=1e-12)
    np.testing.assert_allclose(vol.spacing, (0.7, 1.3, 2.5))
    assert vol.kind == "gray"


@pytest.mark.parametrize("dtype", [">u2", "<u2", ">f4", ">i4", "<f8", "u1", "i1", ">u8"])
def test_endianness_and_types(cio, tmp_path, dtype):
    data = (blobs() * 3).astype(dtype)
    nrrd.write(str(tmp_path / "e.nrrd"), data, {"encoding": "gzip"})
    vol = cio.load(tmp_path / "e.nrrd")
    assert vol.data.dtype == np.dtype(dtype).newbyteorder("=")
    assert vol.data.dtype.isnative
    np.testing.assert_array_equal(vol.data, data)


def test_attached_data_is_not_copied(cio, tmp_path):
    data = blobs(shape=(20, 10, 5))
    nrrd.write(str(tmp_path / "c.nrrd"), data, {"encoding": "raw"})
    vol = cio.load(tmp_path / "c.nrrd")
    assert vol.data.flags.f_contiguous and vol.data.base is not None


def test_ras_and_las_spaces(cio, tmp_path):
    a = oblique_affine()
    data = blobs()
    for space, flip in [
        ("right-anterior-superior", [1, 1, 1]),
        ("RAS", [1, 1, 1]),
        ("left-anterior-superior", [-1, 1, 1]),
        ("LPS", [-1, -1, 1]),
        ("scanner-xyz", [1, 1, 1]),
        ("3D-right-handed", [1, 1, 1]),
    ]:
        header = {"space": space, "space directions": a[:3, :3].T, "space origin": a[:3, 3]}
        nrrd.write(str(tmp_path / "s.nrrd"), data, header)
        vol = cio.load(tmp_path / "s.nrrd")
        np.testing.assert_allclose(vol.affine, np.diag([*flip, 1]) @ a, atol=1e-12, err_msg=space)


def test_spacings_only_gives_diagonal(cio, tmp_path):
    nrrd.write(str(tmp_path / "d.nrrd"), blobs(), {"spacings": [0.5, 2.0, 3.0]})
    vol = cio.load(tmp_path / "d.nrrd")
    np.testing.assert_allclose(vol.affine, np.diag([0.5, 2.0, 3.0, 1.0]))


def test_unknown_spacing_is_one_with_a_warning(cio, tmp_path):
    """NRRD's NaN spacing (none known) on a spatial axis is taken as 1, and the volume says so
    (before: silently)."""
    nrrd.write(str(tmp_path / "n.nrrd"), blobs(), {"spacings": [np.nan, 2.0, np.nan]})
    vol = cio.load(tmp_path / "n.nrrd")
    np.testing.assert_allclose(vol.affine, np.diag([1.0, 2.0, 1.0, 1.0]))
    assert vol.warnings == ["no spacing on axis x, z (NaN in 'spacings'): taken as 1"]
    nrrd.write(str(tmp_path / "d.nrrd"), blobs(), {"spacings": [0.5, 2.0, 3.0]})
    assert cio.load(tmp_path / "d.nrrd").warnings == []


def _write_header(path, fields, tail=""):
    path.write_text("NRRD0004\n" + "".join(f"{k}: {v}\n" for k, v in fields.items()) + tail)


def test_space_with_spacings_and_a_pattern(cio, tmp_path):
    """The headsq quirk: 'space' together with 'spacings' (which pynrrd and SimpleITK refuse
    to read) and one raw slice per file named by a %d pattern."""
    data = noisy(shape=(8, 6, 5), dtype=np.int16)
    for k in range(5):
        (tmp_path / f"q.{k + 1}").write_bytes(data[:, :, k].astype("<i2").tobytes(order="F"))
    _write_header(
        tmp_path / "q.nhdr",
        {
            "dimension": 3,
            "sizes": "8 6 5",
            "spacings": "3.2 3.2 1.5",
            "endian": "little",
            "type": "short",
            "encoding": "raw",
            "space": "3D-left-handed",
            "data file": "q.%d 1 5 1",
        },
    )
    vol = cio.load(tmp_path / "q.nhdr")
    np.testing.assert_array_equal(vol.data, data)
    np.testing.assert_allclose(vol.affine, np.diag([3.2, 3.2, 1.5, 1.0]))


@pytest.mark.parametrize("encoding, pack", [("gzip", gzip.compress), ("bzip2", bz2.compress), ("raw", bytes)])
@pytest.mark.parametrize("list_line", ["LIST", "LIST 2"])
def test_data_file_list(cio, tmp_path, encoding, pack, list_line):
    data = blobs(shape=(6, 5, 8), dtype=np.uint16)
    names = [f"s{k}.part" for k in range(8)]
    for k, name in enumerate(names):
        (tmp_path / name).write_bytes(pack(data[:, :, k].astype(">u2").tobytes(order="F")))
    fields = {
        "dimension": 3,
        "sizes": "6 5 8",
        "type": "ushort",
        "endian": "big",
        "encoding": encoding,
        "data file": list_line,
    }
    _write_header(tmp_path / "l.nhdr", fields, "\n".join(names) + "\n")
    vol = cio.load(tmp_path / "l.nhdr")
    assert vol.data.dtype == np.uint16
    np.testing.assert_array_equal(vol.data, data)


def test_pattern_with_subdim_and_negative_step(cio, tmp_path):
    data = blobs(shape=(4, 3, 6))
    for k in range(6):  # slice k is in file slab<10 - 2k>
        (tmp_path / f"slab{10 - 2 * k:03d}.raw").write_bytes(data[:, :, k].tobytes(order="F"))
    _write_header(
        tmp_path / "p.nhdr",
        {"dimension": 3, "sizes": "4 3 6", "type": "uchar", "encoding": "raw", "data file": "slab%03d.raw 10 0 -2 2"},
    )
    np.testing.assert_array_equal(cio.load(tmp_path / "p.nhdr").data, data)


def test_line_skip_and_byte_skip(cio, tmp_path):
    data = blobs(shape=(5, 4, 3))
    payload = data.tobytes(order="F")
    (tmp_path / "skip.raw").write_bytes(b"junk line\nsecond\n" + b"XYZW" + payload)
    _write_header(
        tmp_path / "s.nhdr",
        {
            "dimension": 3,
            "sizes": "5 4 3",
            "type": "uint8",
            "encoding": "raw",
            "line skip": 2,
            "byte skip": 4,
            "data file": "skip.raw",
        },
    )
    np.testing.assert_array_equal(cio.load(tmp_path / "s.nhdr").data, data)
    (tmp_path / "tail.raw").write_bytes(b"\x00" * 37 + payload)
    _write_header(
        tmp_path / "t.nhdr",
        {
            "dimension": 3,
            "sizes": "5 4 3",
            "type": "uint8",
            "encoding": "raw",
            "byte skip": -1,
            "data file": "tail.raw",
        },
    )
    np.testing.assert_array_equal(cio.load(tmp_path / "t.nhdr").data, data)
    (tmp_path / "g.raw.gz").write_bytes(gzip.compress(b"HEAD" + payload))
    _write_header(
        tmp_path / "g.nhdr",
        {"dimension": 3, "sizes": "5 4 3", "type": "uint8", "encoding": "gz", "byte skip": 4, "data file": "g.raw.gz"},
    )
    np.testing.assert_array_equal(cio.load(tmp_path / "g.nhdr").data, data)


def test_singleton_list_axis_is_dropped(cio, tmp_path):
    data = blobs()
    a = oblique_affine()
    dirs = np.vstack([np.full(3, np.nan), a[:3, :3].T])
    nrrd.write(
        str(tmp_path / "one.nrrd"),
        data[None],
        {
            "space": "RAS",
            "space directions": dirs,
            "space origin": a[:3, 3],
            "kinds": ["list", "domain", "domain", "domain"],
        },
    )
    vol = cio.load(tmp_path / "one.nrrd")
    np.testing.assert_array_equal(vol.data, data)
    np.testing.assert_allclose(vol.affine, a, atol=1e-12)


def test_slicer_segmentation_fields(cio, tmp_path):
    data = blobs(labels=(1, 3))
    nrrd.write(
        str(tmp_path / "x.seg.nrrd"),
        data,
        {
            "space": "LPS",
            "space directions": np.eye(3),
            "encoding": "gzip",
            "Segment0_Name": "liver",
            "Segment0_LabelValue": "1",
            "Segment0_Color": "0.8 0.4 0.2",
            "Segment0_Layer": "0",
            "Segment1_Name": "spleen",
            "Segment1_LabelValue": "3",
            "Segment1_Color": "0.1 0.2 0.9",
            "Segment2_Name": "absent",
            "Segment2_LabelValue": "7",
            "Segment2_Color": "1 1 1",
        },
    )
    vol = cio.load(tmp_path / "x.seg.nrrd")
    assert vol.kind == "labels"
    assert vol.labels == {1: cio.LabelInfo("liver", (0.8, 0.4, 0.2)), 3: cio.LabelInfo("spleen", (0.1, 0.2, 0.9))}
