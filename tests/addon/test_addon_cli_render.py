"""The command line (``python -m addon.cli``, what tools/demo.sh runs): a fresh Python opens a
sample .blend, enables the add-on from the source tree, casts its active camera, writes the PNG
(the same picture the API gives in this process) and a .blend that holds the point cloud and the
packed images and still finds its volume; bad input exits with status 2 and says why."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from addon_env import ROOT
from test_addon_cast_helpers import attribute, image_array, read_png

pytestmark = pytest.mark.bpy

SAMPLE = ROOT / "blend_samples" / "spheres.blend"


def cli(tmp_path, *args):
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "blender-user"))
    return subprocess.run(
        [sys.executable, "-m", "addon.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        cwd=ROOT,
    )


@pytest.mark.slow
def test_cli_writes_the_png_and_a_blend_with_the_point_cloud(bpy, scene, addon, tmp_path):
    png, blend = tmp_path / "out" / "s.png", tmp_path / "out" / "s.blend"
    proc = cli(
        tmp_path,
        SAMPLE,
        "--out",
        png,
        "--save-blend",
        blend,
        "--percentage",
        25,
        "--samples",
        2,
        "--mode",
        "trilinear_center",
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "[cdray] casting spheres: 100 %" in proc.stdout and f"[cdray] wrote {png}" in proc.stdout
    img = read_png(png)
    assert img.shape == (120, 160, 4)

    # the same cast in this process gives the same PNG
    assert bpy.ops.wm.open_mainfile(filepath=str(SAMPLE)) == {"FINISHED"}
    addon.core.cache.CACHE.clear()
    bpy.context.scene.render.resolution_percentage = 25
    res = addon.api.cast_camera(samples=2, mode="trilinear_center", outputs=("image", "points"))
    np.testing.assert_array_equal(read_png(res.write_png(tmp_path / "here.png")), img)
    shaded = image_array(res.images["shaded"]).copy()
    n = len(res.points.data.points)

    # the saved .blend: point cloud, packed images, and the volume still found from its new folder
    assert bpy.ops.wm.open_mainfile(filepath=str(blend)) == {"FINISHED"}
    addon.core.cache.CACHE.clear()
    cam = bpy.context.scene.camera
    ob = addon.output.find_points(cam)
    assert ob is not None and ob.name == "cdray points Camera" and len(ob.data.points) == n
    np.testing.assert_array_equal(attribute(ob.data, "label", "value", 1), res.cloud.label)
    img = addon.output.find_image(cam, "shaded")
    assert img.packed_file is not None
    np.testing.assert_array_equal(image_array(img), shaded)
    vol = addon.volumes.volume_objects(bpy.context.scene)[0]
    assert addon.volumes.source_status(vol).ok, addon.volumes.source_status(vol).message
    assert addon.volumes.source_path(vol) == str(ROOT / "blend_samples" / "spheres.nrrd")


@pytest.mark.slow
def test_cli_says_what_is_wrong(tmp_path):
    proc = cli(tmp_path, tmp_path / "nothing.blend", "--out", tmp_path / "x.png")
    assert proc.returncode == 2 and "no such .blend file" in proc.stderr
    proc = cli(tmp_path, SAMPLE, "--out", tmp_path / "x.png", "--camera", "Nope")
    assert proc.returncode == 2 and "no object named 'Nope'" in proc.stderr
    proc = cli(tmp_path, SAMPLE, "--out", tmp_path / "x.png", "--camera", "Sun")
    assert proc.returncode == 2 and "'Sun' is not a camera object" in proc.stderr
    assert not (tmp_path / "x.png").exists()


@pytest.mark.slow
def test_cli_bad_input_is_an_error_not_a_traceback(tmp_path):
    """A file that is not a .blend, a percentage Blender would clamp, and a PNG that cannot be
    written were tracebacks (or, for the percentage, a silently different resolution)."""
    proc = cli(tmp_path, ROOT / "README.md", "--out", tmp_path / "x.png")
    assert proc.returncode == 2 and "could not open" in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    for pct in ("0", "-5", "40000"):
        proc = cli(tmp_path, SAMPLE, "--out", tmp_path / "x.png", "--percentage", pct)
        assert proc.returncode == 2 and f"--percentage must be in 1 .. 32767, not {pct}" in proc.stderr, proc.stderr
    assert not (tmp_path / "x.png").exists()
    folder = tmp_path / "a_folder.png"
    folder.mkdir()
    proc = cli(tmp_path, SAMPLE, "--out", folder, "--percentage", 5)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "[cdray] error:" in proc.stderr and "a_folder.png" in proc.stderr
