"""What goes wrong is said clearly: no camera, a panoramic camera, no volume, no visible or
selected volume, every label hidden, a missing source; through the operator's poll (Blender puts
the poll message into the error), the operator's report, and the API's CastError. The cast panel
draws in every state and names only properties and operators that exist."""

from __future__ import annotations

import pytest
from test_addon_cast_helpers import add_camera, counts, import_phantom, set_resolution
from test_addon_ui import draw

pytestmark = pytest.mark.bpy


def test_no_camera_and_no_volume(bpy, scene, addon, tmp_path):
    op = bpy.ops.cdray.cast_camera
    assert not op.poll()
    with pytest.raises(RuntimeError, match="no active camera"):
        op()
    with pytest.raises(addon.api.CastError, match="no active camera"):
        addon.api.cast_camera()

    cd = bpy.data.cameras.new("cam")
    cam = bpy.data.objects.new("cam", cd)
    scene.collection.objects.link(cam)
    scene.camera = cam
    with pytest.raises(RuntimeError, match="holds no cdray volume: import one"):
        op()
    with pytest.raises(addon.api.CastError, match="holds no cdray volume"):
        addon.api.cast_camera()

    cd.type = "PANO"
    with pytest.raises(RuntimeError, match="only perspective and orthographic"):
        op()
    cd.type = "PERSP"

    obj = import_phantom(bpy, tmp_path)
    assert op.poll()
    empty = bpy.data.objects.new("not a volume", None)
    scene.collection.objects.link(empty)
    with pytest.raises(addon.api.CastError, match="not a cdray volume: not a volume"):
        addon.api.cast_camera(volume=empty)
    with pytest.raises(addon.api.CastError, match="unknown surface mode 'glossy'"):
        addon.api.cast_camera(mode="glossy")

    s = scene.cdray_cast
    s.target = "ACTIVE"
    bpy.context.view_layer.objects.active = empty
    with pytest.raises(RuntimeError, match="active object is not a cdray volume"):
        op()
    s.target = "SELECTED"
    obj.select_set(False)
    with pytest.raises(RuntimeError, match="No cdray volume is selected"):
        op()
    s.target = "VISIBLE"
    obj.hide_set(True)
    with pytest.raises(RuntimeError, match="No cdray volume is visible"):
        op()
    obj.hide_set(False)
    assert op.poll()


def test_problems_found_when_the_cast_starts(bpy, scene, addon, tmp_path):
    obj = import_phantom(bpy, tmp_path)
    add_camera(bpy, obj)
    set_resolution(scene, 32, 24)
    before = counts(bpy)
    for item in obj.cdray.labels:
        item.visible = False
    with pytest.raises(RuntimeError, match="every label is hidden"):
        bpy.ops.cdray.cast_camera()
    for item in obj.cdray.labels:
        item.visible = True

    scene.render.resolution_percentage = 1
    with pytest.raises(RuntimeError, match="0 x 0 px"):
        bpy.ops.cdray.cast_camera()
    scene.render.resolution_percentage = 100

    source = tmp_path / "phantom.nii.gz"
    source.rename(tmp_path / "moved.nii.gz")
    addon.core.cache.CACHE.clear()
    with pytest.raises(RuntimeError, match="not found"):
        bpy.ops.cdray.cast_camera()
    assert counts(bpy) == before
    (tmp_path / "moved.nii.gz").rename(source)
    assert bpy.ops.cdray.cast_camera() == {"FINISHED"}


def test_cast_panel_draws_in_every_state(bpy, scene, addon, tmp_path):
    panel = bpy.types.CDRAY_PT_cast
    log = draw(bpy, panel, bpy.context)  # nothing at all
    assert ("operator", "cdray.cast_camera") in log and ("label", "No usable camera") in log
    for prop in ("target", "mode", "algorithm", "samples", "output"):
        assert ("prop", prop) in log
    obj = import_phantom(bpy, tmp_path)
    cam = add_camera(bpy, obj)
    set_resolution(scene, 64, 48, 50)
    log = draw(bpy, panel, bpy.context)
    assert ("label", "Camera: persp, 32 x 24 px") in log
    assert not [t for k, t in log if k == "label" and "cdray" in t.lower()]  # no problem to report
    assert bpy.ops.cdray.cast_camera() == {"FINISHED"}
    log = draw(bpy, panel, bpy.context)
    assert ("label", "Points: cdray points Camera") in log

    from addon_helpers import gray_phantom, write_npy

    path = write_npy(tmp_path / "gray.npy", gray_phantom())[0]
    bpy.ops.cdray.import_volume(filepath=str(path), kind="GRAY")
    log = draw(bpy, panel, bpy.context)
    assert ("prop", "use_threshold") in log and ("prop", "threshold") in log
    scene.cdray_cast.use_threshold = True
    assert ("prop", "threshold") in draw(bpy, panel, bpy.context)
    bpy.data.objects.remove(cam)
    assert ("label", "No usable camera") in draw(bpy, panel, bpy.context)


def test_a_volume_without_labels_says_so(bpy, scene, addon, tmp_path):
    """An all-zero label volume was reported as 'every label is hidden (show some ...)'."""
    import numpy as np

    obj = import_phantom(bpy, tmp_path, data=np.zeros((4, 5, 6), np.uint8), name="empty.nii.gz")
    assert obj.cdray.kind == "LABELS" and len(obj.cdray.labels) == 0
    add_camera(bpy, obj)
    set_resolution(scene, 8, 6)
    with pytest.raises(RuntimeError, match="empty: the volume holds no label .every sample is 0."):
        bpy.ops.cdray.cast_camera()
