"""The real volumes in ../shared/data (see SOURCES.md there); skipped where the folder is absent."""

import numpy as np
import pytest

pytestmark = pytest.mark.data

FROG_LABELS = {*range(1, 18), 20, 21, 23, 24, 25, 26, 27, 29}


@pytest.fixture(scope="module")
def frog_nrrd(cio, data_dir):
    return cio.load(data_dir / "frog_tissues.nrrd")


def test_frog_nrrd(frog_nrrd):
    vol = frog_nrrd
    assert vol.shape == (500, 470, 136) and vol.data.dtype == np.uint8 and vol.kind == "labels"
    assert set(vol.labels) == FROG_LABELS
    np.testing.assert_allclose(vol.spacing, (1, 1, 1.5))
    # diagonal LPS space directions -> RAS: x and y negated
    np.testing.assert_allclose(vol.affine, np.diag([-1.0, -1.0, 1.5, 1.0]))
    counts = vol.label_counts()
    assert counts[21] == 4 and sum(counts.values()) == 500 * 470 * 136


def test_frog_metaimage_is_the_complete_volume(cio, data_dir, frog_nrrd):
    """frogtissue.mhd states CompressedDataSize = 260020, but its zlib stream is 262087 bytes and
    inflates to exactly DimSize. The stream is read to its end. The NRRD copy (from pyvista's
    frog_tissues.vti) equals what the stated size alone inflates to, 30963285 bytes, zero-filled
    after: the same volume except 2670 voxels of label 13 in its last slices (z 131..135)."""
    vol = cio.load(data_dir / "metaimage" / "frogtissue.mhd")
    assert vol.format == "metaimage" and vol.kind == "labels" and vol.shape == frog_nrrd.shape
    np.testing.assert_allclose(vol.affine, frog_nrrd.affine)
    assert vol.labels == frog_nrrd.labels
    full, cut = vol.data.ravel(order="F"), frog_nrrd.data.ravel(order="F")
    stated = 30963285
    np.testing.assert_array_equal(full[:stated], cut[:stated])
    assert not cut[stated:].any()
    assert np.count_nonzero(full[stated:]) == 2670 and set(np.unique(full[stated:])) == {0, 13}


def test_head_mr_metaimage_is_gray(cio, data_dir):
    vol = cio.load(data_dir / "metaimage" / "HeadMRVolume.mhd")
    assert vol.shape == (48, 62, 42) and vol.data.dtype == np.uint8
    assert vol.kind == "gray"  # uint8 with few values, but noisy: not labels
    np.testing.assert_allclose(vol.spacing, (4, 4, 4))


def test_totalsegmentator_ct_and_segmentation(cio, data_dir):
    ct = cio.load(data_dir / "totalseg_example_ct.nii.gz")
    seg = cio.load(data_dir / "totalseg_example_seg.nii.gz")
    assert ct.shape == seg.shape == (122, 101, 112)
    assert ct.data.dtype == np.int32 and ct.kind == "gray"
    assert (int(ct.data.min()), int(ct.data.max())) == (-1207, 3382)
    assert seg.data.dtype == np.uint8 and seg.kind == "labels" and len(seg.labels) == 58
    np.testing.assert_allclose(ct.affine, seg.affine, atol=1e-6)
    np.testing.assert_allclose(ct.spacing, (3, 3, 3), atol=1e-6)
    np.testing.assert_allclose(ct.origin, (-177.95632935, 11.31900024, 94.30175781), atol=1e-5)
    assert min(seg.label_counts().values()) == 3


def test_snow_tiff_and_otsu(cio, data_dir):
    vol = cio.load(data_dir / "snow_microct.tif")
    assert vol.shape == (100, 100, 100) and vol.data.dtype == np.uint16 and vol.kind == "gray"
    np.testing.assert_allclose(vol.affine, np.eye(4))
    t = vol.otsu_threshold()
    assert t == pytest.approx(22707, abs=1.0)
    assert (vol.data >= t).mean() == pytest.approx(0.59, abs=0.01)


def test_headsq_detached_nrrd_with_pattern(cio, data_dir):
    """quarter.nhdr has 'space: 3D-left-handed' with 'spacings' and 'data file: quarter.%d 1 93 1';
    pynrrd 1.1.3 reads this header but not its data (it opens a file named 'quarter.%d 1 93 1')."""
    vol = cio.load(data_dir / "headsq" / "quarter.nhdr")
    assert vol.shape == (64, 64, 93) and vol.data.dtype == np.int16 and vol.kind == "gray"
    np.testing.assert_allclose(vol.affine, np.diag([3.2, 3.2, 1.5, 1.0]))
    first = np.fromfile(data_dir / "headsq" / "quarter.1", "<i2").reshape(64, 64).T
    last = np.fromfile(data_dir / "headsq" / "quarter.93", "<i2").reshape(64, 64).T
    np.testing.assert_array_equal(vol.data[:, :, 0], first)
    np.testing.assert_array_equal(vol.data[:, :, 92], last)
