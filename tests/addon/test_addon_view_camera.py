"""The pure camera conversions of the engine and the frames command line (``addon/core``):

- ``view_params``: a 3D viewport's view and window matrices -> a ``cdray.Camera`` that projects
  every point where Blender's own projection (``Object.calc_matrix_camera`` and the inverted
  camera matrix, and ``bpy_extras.object_utils.world_to_camera_view``) puts it, perspective and
  orthographic, off-centre, stretched; an orthographic view whose near plane is behind the eye;
- ``crop_params``: a border's camera casts exactly the rays of the full camera's pixels there;
- ``engine_passes``: the Render Result layout of the engine's passes;
- ``parse_frames`` / ``runs``: frame specs."""

from __future__ import annotations

import itertools

import numpy as np
import pytest


def test_crop_casts_the_full_cameras_rays(core):
    import cdray
    from cdray import look_at

    m = look_at((3.0, -4.0, 2.5), (0.1, 0.2, -0.3))
    rng = np.random.default_rng(5)
    for ctype, fit, aspect in itertools.product(("PERSP", "ORTHO"), ("AUTO", "HORIZONTAL", "VERTICAL"), (1.0, 1.7)):
        for width, height in ((64, 40), (30, 70)):
            params = dict(
                matrix_world=m, type=ctype, lens=35.0, sensor_width=32.0, sensor_height=21.0, sensor_fit=fit,
                shift_x=0.07, shift_y=-0.11, ortho_scale=4.5, clip_start=0.2, clip_end=40.0,
                width=width, height=height, pixel_aspect_x=1.0, pixel_aspect_y=aspect,
            )  # fmt: skip
            full = cdray.Camera(**params)
            x0, x1 = sorted(rng.choice(width + 1, 2, replace=False))
            y0, y1 = sorted(rng.choice(height + 1, 2, replace=False))
            part = cdray.Camera(**core.camera.crop_params(params, (x0, y0, x1, y1), full.effective_sensor_fit))
            assert (part.width, part.height) == (x1 - x0, y1 - y0)
            for px, py in rng.uniform(0, 1, (20, 2)) * (x1 - x0, y1 - y0):
                o, d = (np.asarray(v) for v in part.ray(px, py))
                fo, fd = (np.asarray(v) for v in full.ray(px + x0, py + y0))
                np.testing.assert_allclose(o, fo, rtol=1e-9, atol=1e-12)
                np.testing.assert_allclose(d, fd, rtol=1e-9, atol=1e-12)
    with pytest.raises(ValueError, match="not inside"):
        core.camera.crop_params(params, (0, 0, width + 1, height), "HORIZONTAL")


def test_frames_spec(core):
    from cdray_addon.core import frames

    assert frames.parse_frames("1-4") == [1, 2, 3, 4]
    assert frames.parse_frames("1..3, 7,10-14:2") == [1, 2, 3, 7, 10, 12, 14]
    assert frames.parse_frames("-2..1,3,1") == [-2, -1, 0, 1, 3]
    assert frames.runs([1, 2, 3, 7, 10, 11, 5]) == [(1, 3), (7, 7), (10, 11), (5, 5)]
    assert frames.parse_frames("-1048574,1048574") == [-1048574, 1048574]  # Blender's limits
    assert frames.check_frames([3, 2.0]) == [3, 2]
    for bad, msg in (("1.5", "integer"), (True, "integer")):
        with pytest.raises(ValueError, match=msg):
            frames.check_frames([bad])
    with pytest.raises(ValueError, match="frame -1 is outside Blender's frames 0 .. 1048574"):
        frames.check_frames([0, -1], minimum=0)
    cases = (("", "no frames"), ("4-1", "ends before"), ("1-x", "bad frame range"), ("1-9:0", "step"))
    cases += (("1-100000000", "frame 100000000 is outside"), ("-2000000..1", "frame -2000000 is outside"))
    for bad, msg in cases:
        with pytest.raises(ValueError, match=msg):
            frames.parse_frames(bad)


def test_engine_passes_layout(core):
    import importlib

    import cdray

    buffers = importlib.import_module("cdray_addon.core.buffers")
    res = cdray.RenderResult(
        width=2,
        height=1,
        colors={},
        shaded=np.array([[[0.1, 0.2, 0.3, 0.5], [0, 0, 0, 0]]], np.float32),
        depth=np.array([[2.5, np.inf]], np.float32),
        normal=np.array([[[0, 0, 1], [np.nan] * 3]], np.float32),
        label=np.array([[7, 0]], np.int32),
    )
    p = buffers.engine_passes(res)
    assert [n for n, *_ in buffers.ENGINE_PASSES] == list(p)
    assert {n: a.shape[1] for n, a in p.items()} == {n: c for n, c, *_ in buffers.ENGINE_PASSES}
    np.testing.assert_array_equal(p["Combined"], res.shaded.reshape(2, 4))
    np.testing.assert_array_equal(p["Depth"], np.array([[2.5], [1e10]], np.float32))
    np.testing.assert_array_equal(p["Normal"], [[0, 0, 1], [0, 0, 0]])
    np.testing.assert_array_equal(p["Label"], [[7], [0]])
    over = buffers.engine_passes(res, background=(1.0, 0.5, 0.0))["Combined"]
    np.testing.assert_allclose(over, [[0.6, 0.45, 0.3, 1.0], [1.0, 0.5, 0.0, 1.0]], rtol=1e-6)


def test_label_colours_fall_back_to_cdrays_gray(core):
    import importlib

    import cdray

    buffers = importlib.import_module("cdray_addon.core.buffers")
    label = np.array([[0, 3, 5], [9, 3, 0]], np.int32)
    got = buffers.label_color_buffer(label, {3: (1.0, 0.0, 0.0), 9: (0.0, 0.0, 1.0)})
    want = np.zeros((2, 3, 3), np.float32)
    want[label == 3] = (1, 0, 0)
    want[label == 9] = (0, 0, 1)
    want[label == 5] = cdray.FALLBACK_COLOR
    np.testing.assert_array_equal(got, want)


# --- against Blender's projection ----------------------------------------------------------------


def blender_pixels(P, V, points, width, height):
    """Pixel coordinates of world points by Blender's matrices (clip -> NDC -> pixels)."""
    hom = np.c_[points, np.ones(len(points))] @ (np.asarray(P) @ np.asarray(V)).T
    ndc = hom[:, :2] / hom[:, 3:4]
    return (ndc + 1.0) * 0.5 * np.array([width, height])


VIEWS = [  # camera type, sensor fit, shift, (width, height), pixel aspect
    ("PERSP", "AUTO", (0.0, 0.0), (80, 60), (1.0, 1.0)),
    ("PERSP", "VERTICAL", (0.15, -0.05), (50, 90), (1.0, 1.3)),
    ("PERSP", "HORIZONTAL", (-0.2, 0.1), (120, 64), (1.6, 1.0)),
    ("ORTHO", "AUTO", (0.1, 0.0), (64, 64), (1.0, 1.0)),
    ("ORTHO", "VERTICAL", (0.0, 0.2), (48, 96), (1.0, 2.0)),
]


@pytest.mark.bpy
@pytest.mark.parametrize("case", range(len(VIEWS)))
def test_view_camera_projects_like_blender(bpy, scene, addon, case):
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Euler, Matrix, Vector

    import cdray

    ctype, fit, shift, (w, h), (ax, ay) = VIEWS[case]
    cd = bpy.data.cameras.new("view")
    cd.type, cd.sensor_fit, (cd.shift_x, cd.shift_y) = ctype, fit, shift
    cd.lens, cd.ortho_scale, cd.clip_start, cd.clip_end = 40.0, 7.0, 0.3, 90.0
    cam = bpy.data.objects.new("view", cd)
    scene.collection.objects.link(cam)
    cam.matrix_world = Matrix.Translation((2.0, -6.0, 3.0)) @ Euler((1.1, 0.1, 0.3)).to_matrix().to_4x4()
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage, r.pixel_aspect_x, r.pixel_aspect_y = w, h, 100, ax, ay
    depsgraph = bpy.context.evaluated_depsgraph_get()
    P = cam.calc_matrix_camera(depsgraph, x=w, y=h, scale_x=ax, scale_y=ay)
    V = cam.matrix_world.normalized().inverted()
    view = cdray.Camera(**addon.core.camera.view_params(V, P, w, h))
    rng = np.random.default_rng(case)
    points = (
        np.array(cam.matrix_world.translation)
        + rng.normal(0, 1, (200, 3))
        + 6.0 * np.array(cam.matrix_world.to_3x3() @ Vector((0, 0, -1)))
    )
    # (Blender's matrices are float32: its own projection is good to about 1e-7 of the frame)
    tol = 2e-7 * max(w, h)
    np.testing.assert_allclose(view.project(points), blender_pixels(P, V, points, w, h), rtol=0, atol=tol)
    ref = np.array([tuple(world_to_camera_view(scene, cam, Vector(p)))[:2] for p in points]) * (w, h)
    np.testing.assert_allclose(view.project(points), ref, rtol=0, atol=1e-4)
    np.testing.assert_allclose(view.projection_matrix, np.array(P), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(view.depth_of(points), -(np.c_[points, np.ones(len(points))] @ np.array(V).T)[:, 2])

    if ctype == "ORTHO":  # the viewport's orthographic near plane lies behind the eye (-clip_end / 2)
        n, f = -45.0, 90.0
        Pv = np.array(P)
        Pv[2, 2], Pv[2, 3] = -2.0 / (f - n), -(f + n) / (f - n)
        moved = cdray.Camera(**addon.core.camera.view_params(V, Pv, w, h))
        np.testing.assert_allclose(moved.project(points), blender_pixels(Pv, V, points, w, h), rtol=0, atol=tol)
        behind = np.array(cam.matrix_world.translation) + 20.0 * np.array(cam.matrix_world.to_3x3() @ Vector((0, 0, 1)))
        assert moved.depth_of(behind[None])[0] > 0  # 20 units behind the eye is still in front of the camera
        np.testing.assert_allclose(moved.depth_of(points) - view.depth_of(points), -n + 1e-3, rtol=1e-6)
