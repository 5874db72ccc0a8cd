"""Fixtures for the add-on tests.

- ``core``: the add-on's bpy-free package ``addon/core``, imported as ``cdray_addon.core`` without
  running the add-on's ``__init__`` (no Blender needed).
- ``bpy``: the ``bpy`` module (tests using it are skipped, with the reason, where it is missing).
- ``addon``: the add-on enabled through Blender's own extension machinery, from the source tree:
  a local extension repository whose ``cdray`` entry is a link to ``addon/`` (once per session,
  disabled at the end). ``addon`` is the add-on's package (``bl_ext.cdray_dev.cdray``).
- ``scene``: an empty factory-startup file for each test (``read_homefile``: unlike
  ``read_factory_settings`` it keeps the preferences, and with them the enabled add-on), with
  the add-on enabled and its volume cache empty.

Blender writes its user files to ``BLENDER_USER_RESOURCES``; tools/test.sh points it at a
throwaway folder, and so does this file when it is unset.
"""

from __future__ import annotations

import atexit
import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest

if "BLENDER_USER_RESOURCES" not in os.environ:
    _resources = tempfile.mkdtemp(prefix="cdray-blender-")
    os.environ["BLENDER_USER_RESOURCES"] = _resources
    atexit.register(shutil.rmtree, _resources, True)

if str(Path(__file__).parent) not in sys.path:
    sys.path.insert(0, str(Path(__file__).parent))

from addon_env import DATA, disable_dev_addon, enable_dev_addon, import_addon_core  # noqa: E402


@pytest.fixture(scope="session")
def core():
    return import_addon_core()


@pytest.fixture(scope="session")
def bpy():
    try:
        import bpy
    except ImportError as exc:
        pytest.skip(f"needs the bpy package (Blender as a Python module): {exc}")
    return bpy


@pytest.fixture(scope="session")
def addon(bpy):
    module = enable_dev_addon(bpy)
    yield module
    disable_dev_addon(bpy)


@pytest.fixture
def scene(bpy, addon):
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    module = enable_dev_addon(bpy)
    module.core.cache.CACHE.clear()
    yield bpy.context.scene
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)


@pytest.fixture(scope="session")
def data_dir():
    if not DATA.is_dir():
        pytest.skip(f"the shared sample volumes are not at {DATA} (see shared/data/SOURCES.md)")
    return DATA
