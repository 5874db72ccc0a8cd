"""cdray.Camera without Blender: geometry of rays and projections, sampling layout, validation.

The references here are independent closed forms (pinhole geometry written out in numpy); the
comparison with Blender itself is in test_camera_blender.py.
"""

import threading

import numpy as np
import pytest
from reference.geometry import random_rotation

from cdray import Camera

RNG_SEED = 20240611


def world_matrix(rng, scale=True):
    m = np.eye(4)
    s = rng.uniform(0.2, 3.0, size=3) * rng.choice([-1.0, 1.0], size=3) if scale else np.ones(3)
    m[:3, :3] = random_rotation(rng) * s  # columns = scaled axes, as Blender's LocRotScale
    m[:3, 3] = rng.uniform(-5, 5, size=3)
    return m


def random_kwargs(rng, type_=None):
    clip_start = float(rng.uniform(0.01, 2.0))
    return dict(
        type=type_ or str(rng.choice(["PERSP", "ORTHO"])),
        lens=float(rng.uniform(5, 200)),
        sensor_width=float(rng.uniform(5, 60)),
        sensor_height=float(rng.uniform(5, 60)),
        sensor_fit=str(rng.choice(["AUTO", "HORIZONTAL", "VERTICAL"])),
        shift_x=float(rng.uniform(-1, 1)),
        shift_y=float(rng.uniform(-1, 1)),
        ortho_scale=float(rng.uniform(0.1, 30)),
        clip_start=clip_start,
        clip_end=clip_start + float(rng.uniform(1, 500)),
        width=int(rng.integers(1, 400)),
        height=int(rng.integers(1, 400)),
        pixel_aspect_x=float(rng.uniform(0.3, 3)),
        pixel_aspect_y=float(rng.uniform(0.3, 3)),
    )


def random_cameras(n, seed=RNG_SEED, type_=None):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield Camera(world_matrix(rng), **random_kwargs(rng, type_))


def camera_space(cam, points):
    """World points -> camera space with the normalised matrix, computed here in numpy."""
    m = np.array(cam.matrix_world, dtype=float)
    axes = m[:3, :3] / np.linalg.norm(m[:3, :3], axis=0)
    return np.linalg.solve(axes, (np.asarray(points) - m[:3, 3]).T).T


def reference_plane(cam):
    """Closed-form view plane (x0, y0, dx, dy): camera-space x/y of pixel (px, py) is
    (x0 + px*dx, y0 + py*dy) at depth 1 (perspective) or any depth (ortho). Written directly from
    Blender's rules, independently of the C++ code path."""
    W, H = cam.width, cam.height
    ax, ay = cam.pixel_aspect_x, cam.pixel_aspect_y
    fit = cam.sensor_fit
    if fit == "AUTO":
        fit = "HORIZONTAL" if W * ax >= H * ay else "VERTICAL"
    sensor = cam.sensor_height if cam.sensor_fit == "VERTICAL" else cam.sensor_width
    span = cam.ortho_scale if cam.type == "ORTHO" else sensor / cam.lens
    # physical frame extent in "aspect pixels": W*ax by H*ay; the fitted one spans `span`
    fw, fh = W * ax, H * ay
    unit = span / (fw if fit == "HORIZONTAL" else fh)  # plane units per aspect-pixel
    full = fw if fit == "HORIZONTAL" else fh
    width, height = fw * unit, fh * unit
    cx, cy = cam.shift_x * full * unit, cam.shift_y * full * unit
    return cx - width / 2, cy - height / 2, width / W, height / H


# ---------------------------------------------------------------------------------------------
# Geometry


def test_defaults_match_blender():
    cam = Camera(np.eye(4))
    assert (cam.type, cam.lens, cam.sensor_width, cam.sensor_height, cam.sensor_fit) == (
        "PERSP",
        50.0,
        36.0,
        24.0,
        "AUTO",
    )
    assert (cam.shift_x, cam.shift_y, cam.ortho_scale, cam.clip_start, cam.clip_end) == (0.0, 0.0, 6.0, 0.1, 1000.0)
    assert (cam.width, cam.height, cam.pixel_aspect_x, cam.pixel_aspect_y) == (1920, 1080, 1.0, 1.0)
    assert cam.effective_sensor_fit == "HORIZONTAL"
    assert cam.t_max == pytest.approx(1000.0 - 0.1)
    # 50 mm on a 36 mm sensor: horizontal field of view 2*atan(18/50)
    _, d_left = cam.ray(0.0, 540.0)
    _, d_right = cam.ray(1920.0, 540.0)
    fov = np.arccos(np.dot(d_left, d_right) / np.linalg.norm(d_left) / np.linalg.norm(d_right))
    assert fov == pytest.approx(2 * np.arctan(18 / 50), rel=1e-12)


def test_properties_are_read_only():
    cam = Camera(np.eye(4))
    for name in ("lens", "type", "width", "matrix_world", "t_max", "sensor_fit"):
        with pytest.raises(AttributeError):
            setattr(cam, name, 1)


def test_matrix_world_is_a_copy_and_accepts_array_likes():
    m = np.eye(4)
    m[0, 3] = 2.0
    cam = Camera(m.tolist())
    m[0, 3] = 7.0
    np.testing.assert_array_equal(cam.matrix_world[:, 3], [2, 0, 0, 1])
    np.testing.assert_array_equal(cam.position, [2, 0, 0])
    cam2 = Camera(np.asfortranarray(np.eye(4, dtype=np.float32)))
    np.testing.assert_array_equal(cam2.matrix_world, np.eye(4))


@pytest.mark.parametrize("type_", ["PERSP", "ORTHO"])
def test_plane_matches_closed_form(type_):
    for cam in random_cameras(300, type_=type_):
        x0, y0, dx, dy = reference_plane(cam)
        px = np.array([0.0, cam.width, 0.3 * cam.width, cam.width / 2])
        py = np.array([0.0, cam.height, 0.8 * cam.height, cam.height / 2])
        for a, b in zip(px, py, strict=True):
            o, d = cam.ray(a, b)
            oc = camera_space(cam, o[None])[0]
            if type_ == "PERSP":
                xy = oc[:2] / -oc[2]
            else:
                xy = oc[:2]
            scale = max(abs(x0), abs(y0), abs(dx * cam.width), abs(dy * cam.height))
            np.testing.assert_allclose(xy, [x0 + a * dx, y0 + b * dy], rtol=0, atol=1e-12 * scale)


def test_sensor_fit_rules():
    m = np.eye(4)
    # landscape AUTO: sensor_width spans the width
    c = Camera(m, width=200, height=100, sensor_width=36, sensor_height=10, lens=36)
    assert c.effective_sensor_fit == "HORIZONTAL"
    _, d = c.ray(200, 50)
    assert d[0] == pytest.approx(0.5)
    # portrait AUTO: sensor_width (not sensor_height!) spans the height, as in Blender
    c = Camera(m, width=100, height=200, sensor_width=36, sensor_height=10, lens=36)
    assert c.effective_sensor_fit == "VERTICAL"
    _, d = c.ray(50, 200)
    assert d[1] == pytest.approx(0.5)
    # VERTICAL: sensor_height spans the height, whatever the image shape
    c = Camera(m, width=200, height=100, sensor_width=36, sensor_height=10, lens=10, sensor_fit="VERTICAL")
    _, d = c.ray(100, 100)
    assert d[1] == pytest.approx(0.5)
    # HORIZONTAL on a portrait image: sensor_width spans the width
    c = Camera(m, width=100, height=200, sensor_width=36, sensor_height=10, lens=36, sensor_fit="HORIZONTAL")
    _, d = c.ray(100, 100)
    assert d[0] == pytest.approx(0.5)
    # AUTO decides on the aspect-corrected size: 100x200 pixels of aspect 3:1 is landscape
    c = Camera(m, width=100, height=200, pixel_aspect_x=3, pixel_aspect_y=1)
    assert c.effective_sensor_fit == "HORIZONTAL"
    # a tie is horizontal
    c = Camera(m, width=100, height=200, pixel_aspect_x=2, pixel_aspect_y=1)
    assert c.effective_sensor_fit == "HORIZONTAL"


def test_pixel_aspect_shapes_pixels():
    # 100x100 pixels, each twice as tall as wide: the frame is 1:2, the fit is vertical
    c = Camera(np.eye(4), width=100, height=100, pixel_aspect_x=1, pixel_aspect_y=2, type="ORTHO", ortho_scale=4.0)
    assert c.effective_sensor_fit == "VERTICAL"
    o0, _ = c.ray(0, 0)
    o1, _ = c.ray(100, 100)
    np.testing.assert_allclose(o1 - o0, [2.0, 4.0, 0.0], atol=1e-12)


def test_shift_is_in_units_of_the_fitted_dimension():
    # ortho 200x100, HORIZONTAL fit, scale 10: shift 0.1 moves the frame by 1 world unit in x AND y
    c = Camera(np.eye(4), type="ORTHO", ortho_scale=10.0, width=200, height=100, shift_x=0.1, shift_y=0.1)
    o, _ = c.ray(100, 50)
    np.testing.assert_allclose(o, [1.0, 1.0, -0.1], atol=1e-12)
    # VERTICAL fit: the height spans ortho_scale, shifts are in units of the height
    c = Camera(
        np.eye(4),
        type="ORTHO",
        ortho_scale=10.0,
        width=200,
        height=100,
        shift_x=0.1,
        shift_y=0.1,
        sensor_fit="VERTICAL",
    )
    o, _ = c.ray(100, 50)
    np.testing.assert_allclose(o, [1.0, 1.0, -0.1], atol=1e-12)
    o, _ = c.ray(200, 100)
    np.testing.assert_allclose(o, [11.0, 6.0, -0.1], atol=1e-12)


def test_ray_project_round_trip():
    rng = np.random.default_rng(1)
    for cam in random_cameras(200):
        px = rng.uniform(-0.5, 1.5, size=20) * cam.width
        py = rng.uniform(-0.5, 1.5, size=20) * cam.height
        t = rng.uniform(0, 1, size=20) * cam.t_max
        pts = []
        for a, b, tt in zip(px, py, t, strict=True):
            o, d = cam.ray(a, b)
            pts.append(o + tt * d)
        pts = np.array(pts)
        np.testing.assert_allclose(
            cam.project(pts), np.stack([px, py], axis=1), rtol=0, atol=1e-7 * max(cam.width, cam.height)
        )
        np.testing.assert_allclose(cam.depth_of(pts), cam.clip_start + t, rtol=1e-10, atol=1e-12)


def test_depth_and_t_convention():
    """depth(origin + t*direction) == clip_start + t; camera-space dz == -1; clip planes."""
    rng = np.random.default_rng(2)
    for cam in random_cameras(200):
        px, py = rng.uniform(0, cam.width), rng.uniform(0, cam.height)
        o, d = cam.ray(px, py)
        dc = camera_space(cam, (cam.position + d)[None])[0]
        assert dc[2] == pytest.approx(-1.0, abs=1e-12)
        assert cam.depth_of(o[None])[0] == pytest.approx(cam.clip_start, rel=1e-9, abs=1e-12)
        far = o + cam.t_max * d
        assert cam.depth_of(far[None])[0] == pytest.approx(cam.clip_end, rel=1e-9)
        # depth_of agrees with the numpy camera-space transform
        q = rng.normal(size=(5, 3)) * 10
        np.testing.assert_allclose(cam.depth_of(q), -camera_space(cam, q)[:, 2], rtol=1e-10, atol=1e-10)


def test_perspective_rays_pass_through_the_camera_position():
    for cam in random_cameras(100, type_="PERSP"):
        o, d = cam.rays()
        o, d = o.reshape(-1, 3), d.reshape(-1, 3)
        # origin = position + clip_start * direction (direction has camera-space z = -1)
        np.testing.assert_allclose(
            o, cam.position + cam.clip_start * d, rtol=0, atol=1e-12 * (1 + np.abs(cam.position).max())
        )


def test_ortho_rays_are_parallel_and_along_minus_z():
    for cam in random_cameras(100, type_="ORTHO"):
        o, d = cam.rays(samples=2)
        d = d.reshape(-1, 3)
        axes = np.array(cam.matrix_camera_to_world)[:3, :3]
        np.testing.assert_allclose(d, np.broadcast_to(-axes[:, 2], d.shape), atol=1e-15)
        np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-12)
        # all origins on the near plane
        np.testing.assert_allclose(cam.depth_of(o), cam.clip_start, atol=1e-9)


def test_scale_does_not_change_the_view_but_mirroring_does():
    rng = np.random.default_rng(3)
    kw = random_kwargs(rng, "PERSP")
    m = world_matrix(rng, scale=False)
    ms = m.copy()
    ms[:3, :3] *= [2.0, 0.5, 7.0]
    a, b = Camera(m, **kw), Camera(ms, **kw)
    for px, py in [(1.3, 2.7), (0.0, 0.0), (kw["width"], kw["height"])]:
        (oa, da), (ob, db) = a.ray(px, py), b.ray(px, py)
        np.testing.assert_allclose(oa, ob, atol=1e-12)
        np.testing.assert_allclose(da, db, atol=1e-12)
    mm = m.copy()
    mm[:3, 0] *= -1.0  # negative x scale: the camera's x axis flips, the image mirrors
    c = Camera(mm, **kw)
    x0, _, dx, _ = reference_plane(a)
    pts = np.array([o + 2.0 * d for o, d in (a.ray(*rng.uniform(0, 50, 2)) for _ in range(10))])
    pa, pc = a.project(pts), c.project(pts)
    # camera-space x changes sign: px_a = (x - x0)/dx and px_c = (-x - x0)/dx
    np.testing.assert_allclose(pa[:, 0] + pc[:, 0], -2 * x0 / dx, atol=1e-7 * kw["width"])
    np.testing.assert_allclose(pa[:, 1], pc[:, 1], atol=1e-9)


def test_project_behind_perspective_camera_is_nan():
    cam = Camera(np.eye(4))
    out = cam.project([[0, 0, 1.0], [0, 0, 0.0], [0, 0, -1.0]])
    assert np.isnan(out[:2]).all() and np.isfinite(out[2]).all()
    np.testing.assert_allclose(out[2], [960, 540])
    ortho = Camera(np.eye(4), type="ORTHO")
    assert np.isfinite(ortho.project([[0, 0, 1.0]])).all()


def test_projection_matrix_maps_frame_to_ndc():
    for cam in random_cameras(100):
        P = np.array(cam.projection_matrix)
        V = np.array(cam.view_matrix)
        px = np.array([0.5, cam.width - 0.5, cam.width * 0.3])
        py = np.array([0.5, cam.height * 0.7, cam.height - 0.5])
        t = np.array([0.0, cam.t_max, cam.t_max * 0.25])
        pts = np.array(
            [o + tt * d for (o, d), tt in zip((cam.ray(a, b) for a, b in zip(px, py, strict=True)), t, strict=True)]
        )
        clip = (P @ V @ np.c_[pts, np.ones(3)].T).T
        ndc = clip[:, :3] / clip[:, 3:]
        np.testing.assert_allclose((ndc[:, 0] + 1) / 2 * cam.width, px, atol=1e-6)
        np.testing.assert_allclose((ndc[:, 1] + 1) / 2 * cam.height, py, atol=1e-6)
        np.testing.assert_allclose(ndc[:2, 2], [-1, 1], atol=1e-6)


# ---------------------------------------------------------------------------------------------
# rays(): layout and sampling


def test_rays_pixel_centres_bottom_row_first():
    cam = Camera(world_matrix(np.random.default_rng(4)), width=7, height=5, shift_x=0.2, pixel_aspect_y=1.5)
    o, d = cam.rays()
    assert o.shape == d.shape == (5, 7, 3)
    assert o.dtype == d.dtype == np.float64 and o.flags.c_contiguous
    for row in range(5):
        for col in range(7):
            ro, rd = cam.ray(col + 0.5, row + 0.5)
            np.testing.assert_array_equal(o[row, col], ro)
            np.testing.assert_array_equal(d[row, col], rd)
    pix = cam.project(o)
    cols, rows = np.meshgrid(np.arange(7), np.arange(5))
    np.testing.assert_allclose(pix[..., 0], cols + 0.5, atol=1e-9)
    np.testing.assert_allclose(pix[..., 1], rows + 0.5, atol=1e-9)
    # row 0 is the bottom: its rays point further down (-y in camera space) than the top row's
    assert camera_space(cam, o[0, 3][None])[0, 1] < camera_space(cam, o[-1, 3][None])[0, 1]
    # samples == 1 is always the pixel centre, jitter or not
    o2, _ = cam.rays(samples=1, jitter=True, seed=99)
    np.testing.assert_array_equal(o, o2)


def test_rays_regular_grid():
    cam = Camera(np.eye(4), width=3, height=2, type="ORTHO")
    n = 3
    o, d = cam.rays(samples=n, jitter=False)
    assert o.shape == d.shape == (2, 3, n * n, 3)
    pix = cam.project(o)
    cols, rows = np.meshgrid(np.arange(3), np.arange(2))
    for s in range(n * n):
        sx, sy = s % n, s // n
        np.testing.assert_allclose(pix[:, :, s, 0], cols + (sx + 0.5) / n, atol=1e-9)
        np.testing.assert_allclose(pix[:, :, s, 1], rows + (sy + 0.5) / n, atol=1e-9)


def test_rays_jittered_stratified_and_deterministic():
    cam = Camera(world_matrix(np.random.default_rng(5)), width=16, height=9)
    n = 4
    o, d = cam.rays(samples=n)
    o_again, d_again = cam.rays(samples=n)
    np.testing.assert_array_equal(o, o_again)
    np.testing.assert_array_equal(d, d_again)
    o_other, _ = cam.rays(samples=n, seed=1)
    assert not np.array_equal(o, o_other)
    pix = cam.project(o)  # (9, 16, 16, 2)
    cols = np.arange(16)[None, :, None]
    rows = np.arange(9)[:, None, None]
    s = np.arange(n * n)[None, None, :]
    # each sample inside its own stratum: [col + sx/n, col + (sx+1)/n) x [row + sy/n, ...)
    fx = (pix[..., 0] - cols) * n - s % n
    fy = (pix[..., 1] - rows) * n - s // n
    eps = 1e-7
    assert (fx > -eps).all() and (fx < 1 + eps).all()
    assert (fy > -eps).all() and (fy < 1 + eps).all()
    # the jitter is not degenerate: offsets spread over the stratum and differ between pixels
    assert 0.4 < fx.mean() < 0.6 and fx.std() > 0.2 and fy.std() > 0.2
    assert np.unique(np.round(fx, 9)).size > 0.9 * fx.size


def test_rays_from_two_threads_match_serial():
    cam = Camera(world_matrix(np.random.default_rng(6)), width=320, height=240)
    ref = cam.rays(samples=2)
    out = [None, None]

    def work(i):
        out[i] = cam.rays(samples=2)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for o in out:
        np.testing.assert_array_equal(o[0], ref[0])
        np.testing.assert_array_equal(o[1], ref[1])


def test_points_shapes():
    cam = Camera(np.eye(4))
    assert cam.project(np.zeros((0, 3))).shape == (0, 2)
    assert cam.depth_of(np.zeros((0, 3))).shape == (0,)
    assert cam.project([0.0, 0.0, -1.0]).shape == (2,)
    assert cam.depth_of([0.0, 0.0, -1.0]).shape == ()
    assert cam.project(np.zeros((2, 4, 3))).shape == (2, 4, 2)
    with pytest.raises(ValueError, match=r"\(5, 2\)"):
        cam.project(np.zeros((5, 2)))
    with pytest.raises(ValueError, match=r"\(4,\)"):
        cam.depth_of(np.zeros(4))


# ---------------------------------------------------------------------------------------------
# Validation


@pytest.mark.parametrize(
    "kw, word",
    [
        (dict(type="PANO"), "PANO"),
        (dict(type="persp"), "persp"),
        (dict(sensor_fit="FILL"), "FILL"),
        (dict(lens=0.0), "lens"),
        (dict(lens=-5.0), "lens"),
        (dict(lens=float("nan")), "lens"),
        (dict(sensor_width=0.0), "sensor_width"),
        (dict(sensor_height=-1.0), "sensor_height"),
        (dict(ortho_scale=0.0), "ortho_scale"),
        (dict(ortho_scale=-2.0, type="ORTHO"), "ortho_scale"),
        (dict(width=0), "width"),
        (dict(height=-3), "height"),
        (dict(width=2**31 - 1), "width must be an integer in 1 .. 16777216"),  # was a hang
        (dict(height=2**24 + 1), "height must be an integer in 1 .. 16777216"),
        (dict(pixel_aspect_x=0.0), "pixel_aspect_x"),
        (dict(pixel_aspect_y=-1.0), "pixel_aspect_y"),
        (dict(clip_start=0.0), "clip_start"),
        (dict(clip_start=-1.0), "clip_start"),
        (dict(clip_start=5.0, clip_end=5.0), "clip_start must be < clip_end"),
        (dict(clip_start=5.0, clip_end=1.0), "clip_start must be < clip_end"),
        (dict(clip_end=float("inf")), "clip_end"),
        (dict(shift_x=float("inf")), "shift_x"),
    ],
)
def test_bad_parameters(kw, word):
    with pytest.raises(ValueError, match=word):
        Camera(np.eye(4), **kw)


@pytest.mark.parametrize(
    "m, word",
    [
        (np.diag([0.0, 1, 1, 1]), "not invertible"),
        (np.diag([1.0, 1, 0, 1]), "not invertible"),
        (np.array([[1.0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]), "not invertible"),
        (np.zeros((4, 4)), "not affine"),
        (np.array([[1.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0.5, 1]]), "not affine"),
        (np.eye(3), r"\(3, 3\)"),
        (np.eye(4)[None], r"\(1, 4, 4\)"),
        (np.full((4, 4), np.nan), "non-finite"),
        ("abc", "float64"),
    ],
)
def test_bad_matrix(m, word):
    with pytest.raises(ValueError, match=word):
        Camera(m)


def test_coplanar_axes_are_not_invertible():
    m = np.eye(4)
    m[:3, 2] = [1.0, 1.0, 0.0]  # z axis in the x-y plane
    with pytest.raises(ValueError, match="not invertible"):
        Camera(m)


def test_parameters_are_keyword_only():
    with pytest.raises(TypeError):
        Camera(np.eye(4), "ORTHO")


def test_bad_samples():
    cam = Camera(np.eye(4), width=2, height=2)
    with pytest.raises(ValueError, match="samples"):
        cam.rays(samples=0)
    with pytest.raises(ValueError, match="too many"):
        Camera(np.eye(4), width=2**24, height=2**24).rays(samples=1000)


@pytest.mark.parametrize(
    "kw, exc, word",
    [
        (dict(width=2**31), ValueError, "width must be an integer in 1 .. 16777216"),
        (dict(height=2**40), ValueError, "height must be an integer in 1 .. 16777216"),
        (dict(width=1.5), ValueError, "width"),
        (dict(width="64"), TypeError, "width"),
        (dict(width=True), TypeError, "width"),
        (dict(height=np.bool_(True)), TypeError, "height"),
    ],
)
def test_bad_integer_parameters_name_the_range(kw, exc, word):
    with pytest.raises(exc, match=word):
        Camera(np.eye(4), **kw)


def test_integral_sizes_of_any_int_type():
    cam = Camera(np.eye(4), width=np.int64(6), height=4.0)
    assert (cam.width, cam.height) == (6, 4)


def test_complex_matrix_is_refused():
    with pytest.raises(TypeError, match="complex"):
        Camera(np.eye(4, dtype=complex))


@pytest.mark.parametrize("seed, exc", [(-1, ValueError), (2**64, ValueError), (1.5, ValueError), (True, TypeError)])
def test_bad_ray_seed(seed, exc):
    cam = Camera(np.eye(4), width=2, height=2)
    with pytest.raises(exc, match="seed must be an integer in 0 .. 18446744073709551615"):
        cam.rays(samples=2, seed=seed)
    o, _ = cam.rays(samples=2, seed=2**64 - 1)
    assert o.shape == (2, 2, 4, 3)
