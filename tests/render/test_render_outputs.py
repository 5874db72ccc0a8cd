"""Outputs on demand and anti-aliasing (samples > 1).

* Outputs not asked for are None, and the ones asked for are exactly those of a full render.
* samples = n: `shaded` is the mean of n x n sub-pixel rays (checked by casting
  `camera.rays(samples=n)` and shading each in numpy), the other buffers still come from the
  centre ray, and on a smooth phantom it differs from samples = 1 only near silhouettes.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from render_phantom import (
    ALL_BUFFERS,
    BUFFERS,
    Phantom,
    assert_same_buffers,
    look_at,
    make_affine,
    rotation,
    shade_reference,
)

import cdray

AFFINE = make_affine((0.9, 1.1, 0.8), rotation((2.0, -1.0, 1.0), 33.0), (-4.0, 6.0, 1.0))
_IDX = np.array([[13.0, 12.0, 15.0], [27.0, 24.0, 18.0]])
CENTERS = _IDX @ AFFINE[:3, :3].T + AFFINE[:3, 3]
PHANTOM = Phantom((40, 36, 34), AFFINE, CENTERS, [7.0, 8.5], [4, 9])
MID = CENTERS.mean(axis=0)
LABEL_SCENE = cdray.Scene(PHANTOM.label_volume(), mode="zero_order", affine=AFFINE)
GRAY_SCENE = cdray.Scene(PHANTOM.sdf(), mode="trilinear_vertex", threshold=0.0, affine=AFFINE)

CAMS = {
    "ortho": cdray.Camera(
        look_at(MID + [30.0, 25.0, -28.0], MID, up=(0.0, 1.0, 0.3)),
        type="ORTHO",
        ortho_scale=45.0,
        width=75,
        height=58,
        clip_start=1.0,
        clip_end=150.0,
    ),
    "persp": cdray.Camera(
        look_at(MID + [-20.0, 35.0, 20.0], MID),
        type="PERSP",
        lens=32.0,
        width=64,
        height=70,
        shift_x=0.05,
        clip_start=1.0,
        clip_end=150.0,
    ),
}

SUBSETS = [(n,) for n in ALL_BUFFERS] + [("depth", "label"), ("shaded", "steps"), ("normal", "position", "depth")]


@pytest.mark.parametrize("cam_name", list(CAMS))
def test_outputs_on_demand(cam_name):
    cam = CAMS[cam_name]
    for sc in (LABEL_SCENE, GRAY_SCENE):
        full = sc.render(cam, outputs=ALL_BUFFERS)
        for subset in SUBSETS:
            r = sc.render(cam, outputs=subset)
            for n in ALL_BUFFERS:
                if n in subset:
                    assert_same_buffers(r, full, (n,), f"outputs={subset}")
                else:
                    assert getattr(r, n) is None, f"{n} returned though outputs={subset}"
        # a single name as a string, duplicates, and nothing at all
        r = sc.render(cam, outputs="label")
        assert_same_buffers(r, full, ("label",), "outputs='label'")
        assert r.depth is None and r.shaded is None
        r = sc.render(cam, outputs=("depth", "depth"))
        assert_same_buffers(r, full, ("depth",), "duplicate outputs")
        r = sc.render(cam, outputs=())
        assert all(getattr(r, n) is None for n in ALL_BUFFERS)
        assert r.stats.rays_cast == 0, "no output asked for, yet rays were cast"
        # the default outputs: everything but steps
        r = sc.render(cam)
        assert_same_buffers(r, full, BUFFERS, "default outputs")
        assert r.steps is None


def test_point_cloud_needs_its_outputs():
    r = LABEL_SCENE.render(CAMS["ortho"], outputs=("depth", "label"))
    with pytest.raises(ValueError, match="position"):
        r.point_cloud()


def _shade_samples(sc, cam, samples, jitter, seed, ambient=0.15):
    """Mean premultiplied RGBA of the samples x samples rays of every pixel, via cast + numpy."""
    o, d = cam.rays(samples=samples, jitter=jitter, seed=seed)
    H, W, S = o.shape[:3]
    hits = sc.cast(o.reshape(-1, 3), d.reshape(-1, 3), t_max=cam.t_max)
    normal = np.where(hits.hit[:, None], hits.normal, np.nan).reshape(H, W * S, 3)
    label = hits.label.reshape(H, W * S)
    colors = {int(l): cdray.default_color(int(l)) for l in sc.labels}
    rgba = shade_reference(normal, label, d.reshape(H, W * S, 3), colors, ambient)
    return rgba.reshape(H, W, S, 4).mean(axis=2)


@pytest.mark.parametrize("jitter,seed", [(False, 0), (True, 0), (True, 12345)])
@pytest.mark.parametrize("samples", [2, 3])
@pytest.mark.parametrize("cam_name", list(CAMS))
def test_samples_average_the_sub_pixel_rays(cam_name, samples, jitter, seed):
    cam = CAMS[cam_name]
    for sc in (LABEL_SCENE, GRAY_SCENE):
        r = sc.render(cam, outputs=ALL_BUFFERS, samples=samples, jitter=jitter, seed=seed)
        ref = _shade_samples(sc, cam, samples, jitter, seed)
        np.testing.assert_allclose(r.shaded, ref, rtol=0, atol=3e-6)
        # alpha is the covered fraction of the samples; premultiplied colour <= alpha
        k = samples * samples
        np.testing.assert_allclose(r.shaded[..., 3] * k, np.round(r.shaded[..., 3] * k), atol=1e-5)
        assert r.shaded.min() >= 0.0 and r.shaded.max() <= 1.0
        assert np.all(r.shaded[..., :3] <= r.shaded[..., 3:] + 1e-6)
        # the other buffers come from the centre ray: the same as with samples = 1
        one = sc.render(cam, outputs=ALL_BUFFERS)
        assert_same_buffers(r, one, ("depth", "position", "normal", "label", "steps"), f"samples={samples}")


def _near_silhouette(label):
    """Pixels whose 3 x 3 neighbourhood (of centre rays) holds more than one label or hit state."""
    H, W = label.shape
    p = np.pad(label, 1, mode="edge")
    near = np.zeros((H, W), bool)
    for dy, dx in itertools.product((0, 1, 2), repeat=2):
        near |= p[dy : dy + H, dx : dx + W] != label
    return near


@pytest.mark.parametrize("cam_name", list(CAMS))
def test_samples_differ_only_near_silhouettes(cam_name):
    cam = CAMS[cam_name]
    one = GRAY_SCENE.render(cam, outputs=("shaded", "label"))
    two = GRAY_SCENE.render(cam, outputs=("shaded", "label"), samples=2)
    assert two.shaded.min() >= 0.0 and two.shaded.max() <= 1.0
    near = _near_silhouette(one.label)
    diff = np.abs(two.shaded - one.shaded).max(axis=2)
    # somewhere on the silhouette anti-aliasing changes the image ...
    assert np.any(diff[near] > 0.1)
    assert np.any((two.shaded[..., 3] > 0) & (two.shaded[..., 3] < 1))
    # ... away from it alpha stays 0 or 1 as before, and the colour changes only by the shading
    # variation inside one pixel: it stays within the range of the centre-ray colours of the
    # 3 x 3 neighbourhood (the sub-pixel rays lie between those centres), and is small on the
    # whole (smooth spheres; larger only close to the limb where the normal turns fast)
    far = ~near
    np.testing.assert_array_equal(two.shaded[far, 3], one.shaded[far, 3])
    H, W = one.label.shape
    p = np.pad(one.shaded, ((1, 1), (1, 1), (0, 0)), mode="edge")
    lo = np.full(one.shaded.shape, np.inf, dtype=np.float32)
    hi = -lo
    for dy, dx in itertools.product((0, 1, 2), repeat=2):
        lo = np.minimum(lo, p[dy : dy + H, dx : dx + W])
        hi = np.maximum(hi, p[dy : dy + H, dx : dx + W])
    assert np.all(two.shaded[far] >= lo[far] - 1e-6) and np.all(two.shaded[far] <= hi[far] + 1e-6)
    assert np.percentile(diff[far], 99) < 0.05 and np.median(diff[far]) < 0.01
    # fractional alpha only next to a silhouette
    frac = (two.shaded[..., 3] > 0) & (two.shaded[..., 3] < 1)
    assert not np.any(frac & far)


def test_jitter_seed_determinism():
    cam = CAMS["persp"]
    a = LABEL_SCENE.render(cam, outputs=("shaded",), samples=2, seed=7)
    b = LABEL_SCENE.render(cam, outputs=("shaded",), samples=2, seed=7, threads=1)
    c = LABEL_SCENE.render(cam, outputs=("shaded",), samples=2, seed=8)
    g = LABEL_SCENE.render(cam, outputs=("shaded",), samples=2, jitter=False)
    np.testing.assert_array_equal(a.shaded, b.shaded)
    assert not np.array_equal(a.shaded, c.shaded)
    assert not np.array_equal(a.shaded, g.shaded)


@pytest.mark.parametrize("cam_name", list(CAMS))
def test_rays_are_cast_only_for_what_is_asked(cam_name):
    """samples = 2: `shaded` alone needs the 4 sub-pixel rays only; any other output adds the
    centre ray. Every ray is either cast or skipped by coherence."""
    cam = CAMS[cam_name]
    n = cam.width * cam.height
    for outputs, per_pixel in ((("shaded",), 4), (("shaded", "depth"), 5), (("label",), 1), (("steps",), 1)):
        for coherence in (True, False):
            s = LABEL_SCENE.render(cam, outputs=outputs, samples=2, coherence=coherence).stats
            assert s.rays_cast + s.rays_skipped == per_pixel * n, (outputs, coherence, s)
            assert s.pixels == n


def test_unpremultiply():
    """Straight alpha from premultiplied RGBA; anything but (..., 4) values is a ValueError naming
    the shape (before: numpy's broadcast error)."""
    out = cdray.unpremultiply(np.array([[0.25, 0.5, 0.0, 0.5], [0.3, 0.3, 0.3, 0.0]]))
    np.testing.assert_array_equal(out, [[0.5, 1.0, 0.0, 0.5], [0.0, 0.0, 0.0, 0.0]])
    for bad in (np.zeros((4, 3)), np.zeros(()), np.zeros((2, 4, 5))):
        with pytest.raises(ValueError, match=r"shape \(\.\.\., 4\)"):
            cdray.unpremultiply(bad)
