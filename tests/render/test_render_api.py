"""The prepared scene across renders, set_labels, and bad input to Scene.render."""

from __future__ import annotations

import numpy as np
import pytest
from render_phantom import ALL_BUFFERS, BUFFERS, Phantom, assert_same_buffers, look_at, make_affine, rotation

import cdray

AFFINE = make_affine((1.0, 0.8, 1.2), rotation((1.0, 1.0, 0.0), 20.0), (3.0, 0.0, -2.0))
_IDX = np.array([[10.0, 12.0, 10.0], [20.0, 14.0, 12.0], [15.0, 26.0, 16.0]])
CENTERS = _IDX @ AFFINE[:3, :3].T + AFFINE[:3, 3]
PHANTOM = Phantom((30, 36, 26), AFFINE, CENTERS, [5.0, 6.0, 4.5], [1, 2, 3])
MID = CENTERS.mean(axis=0)


def cams():
    a = cdray.Camera(
        look_at(MID + [0.0, -40.0, 10.0], MID),
        type="ORTHO",
        ortho_scale=40.0,
        width=60,
        height=50,
        clip_start=1.0,
        clip_end=100.0,
    )
    b = cdray.Camera(
        look_at(MID + [30.0, 20.0, -25.0], MID, up=(0.0, 1.0, 0.0)),
        type="PERSP",
        lens=30.0,
        width=50,
        height=64,
        clip_start=1.0,
        clip_end=100.0,
    )
    return a, b


@pytest.mark.parametrize("mode", ["zero_order", "trilinear_center"])
def test_prepared_scene_is_reused(mode):
    sc = cdray.Scene(PHANTOM.label_volume(), mode=mode, affine=AFFINE)
    prep, core, nbytes = sc.prepare_seconds, sc.core, sc.nbytes
    a, b = cams()
    r1 = sc.render(a)
    r2 = sc.render(b, outputs=ALL_BUFFERS, samples=2)
    r3 = sc.render(a)
    assert sc.prepare_seconds == prep and sc.core is core and sc.nbytes == nbytes
    assert r1.stats.prepare_seconds == r2.stats.prepare_seconds == prep
    assert_same_buffers(r1, r3, BUFFERS, "render, other camera, render again")
    assert np.any(r2.label != 0)


def test_set_labels_reprepares_and_hides():
    vol = PHANTOM.label_volume()
    sc = cdray.Scene(vol, mode="trilinear_vertex", affine=AFFINE)
    a, b = cams()
    before = {c: sc.render(c) for c in (a, b)}
    core = sc.core
    for c in (a, b):
        assert set(np.unique(before[c].label)) == {0, 1, 2, 3}
    sc.set_labels([1, 3])
    assert sc.core is not core, "set_labels did not re-prepare"
    assert sc.labels == (1, 3)
    hidden = vol.copy()
    hidden[hidden == 2] = 0
    truth = cdray.Scene(hidden, mode="trilinear_vertex", affine=AFFINE)
    for c in (a, b):
        r = sc.render(c)
        assert 2 not in r.label
        assert r.stats.prepare_seconds == sc.prepare_seconds
        # exactly the render of a volume without label 2
        assert_same_buffers(r, truth.render(c), BUFFERS, "set_labels([1, 3]) vs a volume without label 2")
        # pixels of label 2 now show what was behind or nothing; the others are unchanged where
        # no label-2 pixel was (label 2 only ever occluded, it cannot have hidden a nearer hit)
        was2 = before[c].label == 2
        assert np.any(was2)
        assert np.all((r.label[was2] == 0) | (r.depth[was2] > before[c].depth[was2]))
        np.testing.assert_array_equal(r.label[~was2], before[c].label[~was2])
    sc.set_labels(None)
    assert sc.labels == (1, 2, 3)
    for c in (a, b):
        assert_same_buffers(sc.render(c), before[c], BUFFERS, "set_labels(None) restores")


def test_set_labels_rereads_the_source_array():
    """The source is kept by reference: set_labels re-prepares from its current contents."""
    vol = PHANTOM.label_volume()
    sc = cdray.Scene(vol, mode="zero_order", affine=AFFINE)
    a, _ = cams()
    before = sc.render(a, outputs=("label",))
    vol[vol == 3] = 0
    # the prepared scene does not change by itself ...
    np.testing.assert_array_equal(sc.render(a, outputs=("label",)).label, before.label)
    # ... re-preparing picks up the edit
    sc.set_labels([1, 2])
    assert 3 not in sc.render(a, outputs=("label",)).label


def test_set_labels_on_gray_scene_is_an_error():
    sc = cdray.Scene(PHANTOM.sdf(), mode="trilinear_vertex", threshold=0.0, affine=AFFINE)
    with pytest.raises(ValueError, match="gray"):
        sc.set_labels([1])


SCENE = cdray.Scene(PHANTOM.label_volume(), affine=AFFINE)
CAM = cams()[0]


@pytest.mark.parametrize(
    "kw, exc, words",
    [
        (dict(outputs=["depth", "colour"]), ValueError, ["colour", "shaded"]),
        (dict(outputs="normals"), ValueError, ["normals"]),
        (dict(samples=0), ValueError, ["samples", "0"]),
        (dict(samples=65), ValueError, ["samples"]),
        (dict(samples=1.5), ValueError, ["samples"]),
        (dict(threads=0), ValueError, ["threads", "0"]),
        (dict(threads=-2), ValueError, ["threads"]),
        (dict(algorithm="dda"), ValueError, ["dda", "fvt"]),
        (dict(progress=42), TypeError, ["progress"]),
        (dict(colors={1: (1.0, 0.0)}), ValueError, ["colour", "1"]),
        (dict(colors={1: (1.0, np.nan, 0.0)}), ValueError, ["colour"]),
        (dict(colors={1: (1e39, 0.0, 0.0)}), ValueError, ["colour of label 1", "0 .. 1"]),  # inf in float32
        (dict(colors={1: (-0.5, 0.0, 0.0)}), ValueError, ["colour of label 1", "0 .. 1"]),
        (dict(colors={1: (1.0, 2.0, 0.0)}), ValueError, ["colour of label 1", "0 .. 1"]),
        (dict(colors={1: ("1", 0.0, 0.0)}), TypeError, ["colour of label 1"]),
        (dict(colors={1.5: (1.0, 0.0, 0.0)}), ValueError, ["colors", "1.5"]),
        (dict(colors={2**31: (1.0, 0.0, 0.0)}), ValueError, ["colors", "0 .. 2147483647"]),
        (dict(colors={-1: (1.0, 0.0, 0.0)}), ValueError, ["colors", "-1"]),
        (dict(colors={"a": (1.0, 0.0, 0.0)}), TypeError, ["colors", "'a'"]),
        (dict(colors=[(1.0, 0.0, 0.0)]), TypeError, ["colors", "mapping", "list"]),
        (dict(ambient=np.nan), ValueError, ["ambient", "0 .. 1"]),
        (dict(ambient=np.inf), ValueError, ["ambient"]),
        (dict(ambient=-0.1), ValueError, ["ambient", "0 .. 1"]),
        (dict(ambient=1.5), ValueError, ["ambient", "0 .. 1"]),
        (dict(ambient="0.5"), TypeError, ["ambient"]),
        (dict(threads=2**31), ValueError, ["threads", "1 .. 2147483647"]),
        (dict(threads=True), TypeError, ["threads"]),
        (dict(seed=-1), ValueError, ["seed", "0 .. 18446744073709551615"]),
        (dict(seed=2**64), ValueError, ["seed", "0 .. 18446744073709551615"]),
        (dict(seed=1.5), ValueError, ["seed"]),
        (dict(samples=True), TypeError, ["samples"]),
    ],
)
def test_bad_input(kw, exc, words):
    with pytest.raises(exc) as info:
        SCENE.render(CAM, **kw)
    msg = str(info.value)
    for w in words:
        assert w in msg, f"{w!r} not in {msg!r}"


@pytest.mark.parametrize("not_a_camera", [None, "ORTHO", np.eye(4), {"type": "ORTHO"}, object()])
def test_not_a_camera(not_a_camera):
    with pytest.raises(TypeError, match="Camera"):
        SCENE.render(not_a_camera)


def test_bad_input_leaves_the_scene_usable():
    ref = SCENE.render(CAM)
    for kw in (dict(samples=0), dict(outputs=["x"]), dict(threads=0)):
        with pytest.raises(ValueError):
            SCENE.render(CAM, **kw)
    assert_same_buffers(SCENE.render(CAM), ref, BUFFERS, "after bad input")


def test_shading_options_at_their_bounds():
    """ambient 0 and 1, colours 0 and 1, integral keys of any int type are fine."""
    for ambient in (0.0, 1, np.float32(0.5)):
        res = SCENE.render(CAM, outputs=("shaded",), ambient=ambient, colors={np.int64(1): (0, 1.0, np.float32(1))})
        assert np.isfinite(res.shaded).all() and res.shaded.min() >= 0.0 and res.shaded.max() <= 1.0
    assert res.colors[1] == (0.0, 1.0, 1.0)
    # ambient 1: every hit pixel of label 1 is its colour, facing the light or not
    label = SCENE.render(CAM, outputs=("label",)).label
    np.testing.assert_array_equal(
        SCENE.render(CAM, outputs=("shaded",), ambient=1.0, colors={1: (0.0, 1.0, 0.5)}).shaded[label == 1],
        np.tile(np.float32([0.0, 1.0, 0.5, 1.0]), ((label == 1).sum(), 1)),
    )


def _scaled(scale):
    """A 4^3 cube at voxel size `scale` and a camera that sees it at the same scale."""
    v = np.zeros((8, 8, 8), np.uint8)
    v[2:6, 2:6, 2:6] = 1
    sc = cdray.Scene(v, spacing=scale)
    cam = cdray.Camera(
        look_at(np.array([30.0, -20.0, 25.0]) * scale, np.full(3, 3.5 * scale)),
        type="ORTHO",
        ortho_scale=16.0 * scale,
        clip_start=1.0 * scale,
        clip_end=100.0 * scale,
        width=16,
        height=16,
    )
    return sc, cam


@pytest.mark.parametrize("scale", [1e39, 1e-55, 1e-31])
def test_render_refuses_scenes_beyond_float32(scale):
    """The render buffers are float32: a scene whose world values overflow (inf depths and
    positions) or flush to zero is refused, pointing to cast() (float64)."""
    sc, cam = _scaled(scale)
    with pytest.raises(ValueError, match="float32.*Scene.cast"):
        sc.render(cam)
    h = sc.cast(*cam.ray(8.0, 8.0), t_max=cam.t_max)  # cast() in float64 is fine
    assert h.hit[0] and np.isfinite(h.position).all() and np.abs(h.position).max() > 0


@pytest.mark.parametrize("scale", [1e30, 1e-29])
def test_render_takes_scenes_within_float32(scale):
    sc, cam = _scaled(scale)
    res = sc.render(cam)
    hit = res.label > 0
    assert hit.any()
    assert np.isfinite(res.depth[hit]).all() and np.isfinite(res.position[hit]).all()
    assert (res.depth[hit] > 0).all() and (np.abs(res.position[hit]).max(axis=-1) > 0).all()


def test_render_refuses_a_camera_too_far_for_float32_depths():
    sc, _ = _scaled(1.0)
    far = cdray.Camera(look_at((1e39, 0.0, 0.0), (3.5, 3.5, 3.5)), type="ORTHO", ortho_scale=16.0, clip_end=2e39)
    with pytest.raises(ValueError, match="depths up to"):
        sc.render(far)
