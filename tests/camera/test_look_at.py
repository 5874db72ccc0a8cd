"""cdray.look_at, the public helper that places a camera: Blender's convention (the camera looks
down its local -Z, +Y up), checked by its geometry and by the camera it makes."""

from __future__ import annotations

import numpy as np
import pytest

import cdray


@pytest.mark.parametrize(
    "eye, target, up",
    [
        ((160.0, -120.0, 140.0), (38.0, 38.0, 58.0), (0.0, 0.0, 1.0)),
        ((0.0, 0.0, 10.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)),  # up parallel to the view
        ((0.0, 10.0, 0.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)),  # and along the fallback axis too
        ((1.0, 2.0, 3.0), (-4.0, 0.5, 2.0), (0.3, -0.2, 1.0)),
    ],
)
def test_look_at_is_a_rigid_camera_at_eye_facing_target(eye, target, up):
    m = cdray.look_at(eye, target, up)
    r = m[:3, :3]
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)  # orthonormal
    assert np.linalg.det(r) == pytest.approx(1.0)  # a rotation, no mirror
    np.testing.assert_array_equal(m[3], [0.0, 0.0, 0.0, 1.0])
    np.testing.assert_array_equal(m[:3, 3], eye)
    view = np.subtract(target, eye) / np.linalg.norm(np.subtract(target, eye))
    np.testing.assert_allclose(-r[:, 2], view, atol=1e-12)  # looks down local -Z
    u = np.asarray(up, float) - np.dot(up, view) * view
    if np.linalg.norm(u) > 1e-6:  # +Y is up's part across the view
        np.testing.assert_allclose(r[:, 1], u / np.linalg.norm(u), atol=1e-12)
    # the camera made from it sees the target at the image centre, at its distance
    cam = cdray.Camera(m, width=64, height=48, clip_start=0.1, clip_end=1e4)
    px = cam.project(np.array([target], float))
    np.testing.assert_allclose(px[0, :2], [32.0, 24.0], atol=1e-9)
    assert cam.depth_of(np.array([target], float))[0] == pytest.approx(np.linalg.norm(np.subtract(target, eye)))


def test_look_at_refuses_eye_at_target():
    with pytest.raises(ValueError, match="same point"):
        cdray.look_at((1.0, 2.0, 3.0), (1.0, 2.0, 3.0))


@pytest.mark.parametrize(
    "kw, word",
    [
        (dict(eye=(np.inf, 0.0, 0.0)), "eye"),
        (dict(eye=(np.nan, 0.0, 0.0)), "eye"),
        (dict(target=(0.0, -np.inf, 0.0)), "target"),
        (dict(up=(np.nan, 0.0, 0.0)), "up"),
        (dict(eye=(1.0, 2.0)), "eye"),
    ],
)
def test_look_at_refuses_non_finite_points_naming_them(kw, word):
    args = dict(eye=(10.0, 0.0, 0.0), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0)) | kw
    with pytest.raises(ValueError, match=f"{word} must be 3 finite numbers"):
        cdray.look_at(**args)


def test_look_at_refuses_complex_points():
    with pytest.raises(TypeError, match="eye"):
        cdray.look_at((1j, 0, 0), (0, 0, 0))


@pytest.mark.parametrize(
    "eye, target, up",
    [
        ((1e300, 0.0, 0.0), (-1e300, 0.0, 0.0), (0.0, 0.0, 1.0)),  # |target - eye| overflows
        ((1.7e308, 0.0, 0.0), (-1.7e308, 1e308, 0.0), (0.0, 0.0, 1.0)),  # and so does target - eye
        ((1e-300, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1e-300)),  # squares underflow
        ((3.0, 4.0, 5.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1e300)),
    ],
)
def test_look_at_at_extreme_scales_is_a_rotation(eye, target, up):
    m = cdray.look_at(eye, target, up)
    r = m[:3, :3]
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
    view = np.subtract(np.divide(target, 2), np.divide(eye, 2))
    np.testing.assert_allclose(-r[:, 2], view / np.abs(view).max() / np.linalg.norm(view / np.abs(view).max()))
    np.testing.assert_allclose(r[2, 1] >= 0, True)  # +Y leans to up (+z)
    np.testing.assert_array_equal(m[:3, 3], eye)
