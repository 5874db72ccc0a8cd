"""``python -m addon.cli FILE.blend --frames ...``: a frame range cast per frame (each PNG the
picture the API's cast of that frame gives in this process), or rendered through Blender's
pipeline with the CDRAY engine; ``#`` padded as Blender pads it (a run of n ``#`` -> n digits, none
-> four appended); the time per frame is printed; bad specs exit with status 2."""

from __future__ import annotations

import re

import numpy as np
import pytest
from addon_env import ROOT
from test_addon_cast_helpers import image_array, read_png
from test_addon_cli_render import cli

pytestmark = [pytest.mark.bpy, pytest.mark.slow]

SAMPLE = ROOT / "blend_samples" / "spheres_orbit.blend"


def test_cast_per_frame_equals_the_api_cast_of_each_frame(bpy, scene, addon, tmp_path):
    out = tmp_path / "out"
    proc = cli(tmp_path, SAMPLE, "--frames", "1-3,10", "--out", out / "f_####.png", "--percentage", 20)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert sorted(p.name for p in out.iterdir()) == ["f_0001.png", "f_0002.png", "f_0003.png", "f_0010.png"]
    m = re.search(r"wrote 4 frames .* 128 x 96 px: [0-9.]+ s, ([0-9.]+) s per frame", proc.stdout)
    assert m and float(m.group(1)) > 0, proc.stdout[-2000:]

    assert bpy.ops.wm.open_mainfile(filepath=str(SAMPLE)) == {"FINISHED"}
    addon.core.cache.CACHE.clear()
    bpy.context.scene.render.resolution_percentage = 20
    pngs = []
    for frame in (1, 2, 3, 10):
        res = addon.api.cast_camera(frame=frame, outputs=("image",))
        assert bpy.context.scene.frame_current == frame
        here = read_png(res.write_png(tmp_path / f"here_{frame}.png"))
        np.testing.assert_array_equal(read_png(out / f"f_{frame:04d}.png"), here)
        pngs.append(here)
    assert not np.array_equal(pngs[0], pngs[3])  # the camera moved
    written = addon.api.cast_frames("2..3", str(tmp_path / "api" / "g_#.png"))
    assert [p.rsplit("/", 1)[1] for p in written] == ["g_2.png", "g_3.png"]
    np.testing.assert_array_equal(read_png(written[0]), pngs[1])


def test_engine_frames_and_blenders_padding(bpy, scene, addon, tmp_path):
    out = tmp_path / "out"
    proc = cli(
        tmp_path, SAMPLE, "--frames", "2..3", "--render", "engine", "--out", out / "e_##.png", "--percentage", 10
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert sorted(p.name for p in out.iterdir()) == ["e_02.png", "e_03.png"]
    assert "s per frame" in proc.stdout
    img = bpy.data.images.load(str(out / "e_02.png"))  # (Blender's PNG: read by Blender)
    px = image_array(img)
    volume = np.abs(px[..., :3] - px[0, 0, :3]).max(axis=-1) > 0.1  # not the world's colour (the corner's)
    assert tuple(img.size) == (64, 48) and 0.02 < volume.mean() < 0.9
    proc = cli(tmp_path, SAMPLE, "--frames", "5", "--render", "engine", "--out", out / "plain", "--percentage", 10)
    assert proc.returncode == 0 and (out / "plain0005.png").is_file()  # no '#': four digits appended
    # the same rule as Blender's own frame_path, in this process
    assert bpy.ops.wm.open_mainfile(filepath=str(SAMPLE)) == {"FINISHED"}
    assert addon.api.frame_path("/x/a_###_b.png", 7) == "/x/a_007_b.png"
    assert addon.api.frame_path("/x/#/a_#.png", -3) == "/x/#/a_-3.png"


def test_bad_frames_say_what_is_wrong(tmp_path):
    proc = cli(tmp_path, SAMPLE, "--frames", "9-1", "--out", tmp_path / "f_#.png")
    assert proc.returncode == 2 and "ends before it starts" in proc.stderr
    proc = cli(tmp_path, SAMPLE, "--frames", "1", "--out", tmp_path / "f.png", "--save-blend", tmp_path / "s.blend")
    assert proc.returncode == 2 and "--save-blend" in proc.stderr


def test_bad_frame_settings_say_what_is_wrong(tmp_path):
    """Frames beyond Blender's range were clamped (frame 2000000 cast at 1048574 and written as
    2000000; negative frames rendered as frame 0, then a traceback); the engine route's --mode
    was a TypeError traceback, its --samples clamped, its --volume ignored."""
    out = tmp_path / "out"
    cases = [
        (("--frames=2000000",), "frame 2000000 is outside Blender's frames -1048574 .. 1048574"),
        (("--frames=-2..-1", "--render", "engine"), "a render's frame range starts at 0"),
        (("--frames", "1", "--render", "engine", "--mode", "bogus"), "unknown surface mode 'bogus'"),
        (("--frames", "1", "--render", "scene", "--algorithm", "x"), "unknown algorithm 'x'"),
        (("--frames", "1", "--render", "engine", "--samples", "0"), "samples must be in 1 .. "),
        (("--frames", "1", "--render", "engine", "--volume", "spheres"), "--volume casts with --render cast only"),
    ]
    for args, message in cases:
        proc = cli(tmp_path, SAMPLE, *args, "--out", out / "f_####.png", "--percentage", 5)
        assert proc.returncode == 2 and message in proc.stderr and "Traceback" not in proc.stderr, (args, proc.stderr)
    assert not out.exists()


def test_api_frames_outside_blenders_range(bpy, scene, addon, tmp_path):
    assert bpy.ops.wm.open_mainfile(filepath=str(SAMPLE)) == {"FINISHED"}
    api = addon.api
    with pytest.raises(api.CastError, match="frame 1048575 is outside"):
        api.cast_camera(frame=1048575)
    with pytest.raises(api.CastError, match="frame -1048575 is outside"):
        api.cast_frames([1, -1048575], str(tmp_path / "c_#.png"))
    with pytest.raises(api.CastError, match="starts at 0"):
        api.render_frames([-1, 0], str(tmp_path / "r_#.png"))
    assert not list(tmp_path.iterdir())


def test_engine_png_matches_the_cast_png_with_the_standard_view(bpy, scene, addon, tmp_path):
    """The engine's frames go through Blender's colour management: with the Standard view
    transform and a transparent film they are the cast's PNG (to one 8-bit step)."""
    assert bpy.ops.wm.open_mainfile(filepath=str(SAMPLE)) == {"FINISHED"}
    sc = bpy.context.scene
    sc.render.resolution_percentage = 25
    sc.view_settings.view_transform = "Standard"
    sc.render.film_transparent = True
    (engine_png,) = addon.api.render_frames([3], str(tmp_path / "e_####.png"), sc, engine="CDRAY")
    (cast_png,) = addon.api.cast_frames([3], str(tmp_path / "c_####.png"), sc)
    assert sc.render.engine == "CYCLES" and sc.render.filepath != str(tmp_path / "e_####.png")  # put back
    img = bpy.data.images.load(engine_png)
    img.colorspace_settings.is_data = True  # the stored bytes
    ours = image_array(img)[::-1].astype(np.float64) * 255.0  # (top row first, as read_png)
    cast = read_png(cast_png).astype(np.float64)
    assert (cast[..., 3] == 255).mean() > 0.05
    assert np.abs(ours - cast).max() <= 1.0 + 1e-3
