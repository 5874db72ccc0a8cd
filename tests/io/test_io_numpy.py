"""NumPy .npy and .npz files."""

import numpy as np
import pytest
from io_helpers import blobs, noisy, oblique_affine


@pytest.mark.parametrize("order", ["C", "F"])
def test_npy_is_identity_placed(cio, tmp_path, order):
    data = np.asarray(blobs(dtype=np.int32), order=order)
    np.save(tmp_path / "v.npy", data)
    vol = cio.load(tmp_path / "v.npy")
    assert vol.format == "npy" and vol.data.dtype == np.int32
    np.testing.assert_array_equal(vol.data, data)
    np.testing.assert_allclose(vol.affine, np.eye(4))
    assert vol.data.flags[f"{order}_CONTIGUOUS"]  # loaded as stored, not reordered


def test_bool_becomes_uint8_view(cio, tmp_path):
    np.save(tmp_path / "b.npy", blobs() > 0)
    vol = cio.load(tmp_path / "b.npy")
    assert vol.data.dtype == np.uint8 and vol.kind == "labels" and set(vol.labels) == {1}


def test_npz_with_affine(cio, tmp_path):
    data, a = noisy(dtype=np.float32), oblique_affine()
    np.savez_compressed(tmp_path / "a.npz", data=data, affine=a, other=np.zeros((2, 2, 2)))
    vol = cio.load(tmp_path / "a.npz")
    np.testing.assert_array_equal(vol.data, data)
    np.testing.assert_allclose(vol.affine, a)
    assert vol.kind == "gray"


def test_npz_first_3d_array_spacing_origin_and_labels(cio, tmp_path):
    data = blobs(labels=(1, 2, 5))
    np.savez(
        tmp_path / "l.npz",
        meta=np.arange(4),
        volume=data,
        spacing=[0.5, 1.0, 2.0],
        origin=[1.0, 2.0, 3.0],
        label_ids=[1, 2, 5],
        label_names=["skin", "bone", "eye"],
        label_colors=np.array([[255, 0, 0], [0, 255, 0], [0, 0, 255]], np.uint8),
    )
    vol = cio.load(tmp_path / "l.npz")
    np.testing.assert_array_equal(vol.data, data)
    np.testing.assert_allclose(vol.affine, [[0.5, 0, 0, 1], [0, 1, 0, 2], [0, 0, 2, 3], [0, 0, 0, 1]])
    assert vol.labels == {
        1: cio.LabelInfo("skin", (1.0, 0.0, 0.0)),
        2: cio.LabelInfo("bone", (0.0, 1.0, 0.0)),
        5: cio.LabelInfo("eye", (0.0, 0.0, 1.0)),
    }


def test_npz_label_names_indexed_by_id(cio, tmp_path):
    data = blobs(labels=(1, 2))
    np.savez(
        tmp_path / "n.npz",
        data=data,
        label_names=["background", "a", "b"],
        label_colors=[[0, 0, 0], [0.5, 0.5, 0.5], [1, 1, 1]],
    )
    vol = cio.load(tmp_path / "n.npz")
    assert vol.labels == {1: cio.LabelInfo("a", (0.5, 0.5, 0.5)), 2: cio.LabelInfo("b", (1.0, 1.0, 1.0))}


def test_options_of_other_formats_are_warned_about(cio, tmp_path):
    """OME-Zarr's level / time / channel / label and DICOM's series given for a file of another
    format are ignored with a warning each (before: silently); at their defaults, no warning."""
    np.save(tmp_path / "v.npy", np.zeros((4, 4, 4), np.uint8))
    assert cio.load(tmp_path / "v.npy", time=0, channel=0).warnings == []
    vol = cio.load(tmp_path / "v.npy", level=1, time=100, label="cells", series="2")
    assert vol.warnings == [
        "level=1 ignored: it is an option of ome-zarr sources, this is npy",
        "time=100 ignored: it is an option of ome-zarr sources, this is npy",
        "label='cells' ignored: it is an option of ome-zarr sources, this is npy",
        "series='2' ignored: it is an option of dicom sources, this is npy",
    ]
