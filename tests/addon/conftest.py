"""Fixtures for the add-on tests.

- ``core``: the add-on's bpy-free package ``addon/core``, imported as ``cdray_addon.core`` without
  running the add-on's ``__init__`` (no Blender needed).
- ``bpy``: the ``bpy`` module (tests using it are skipped, with the reason, where it is missing).
- ``addon``: the add-on enabled through Blender's own extension machinery, from the source tree:
  a local extension repository whose ``cdray`` entry is a link to ``addon/`` (once per session,
  disabled at the end). ``addon`` is the add-on's package (``bl_ext.cdray_dev.cdray``).
- ``scene``: an empty factory-startup file for each test (``read_homefile``: unlike
  ``read_factory_settings`` it keeps the preferences, and with them the enabled add-on).

Blender writes its user files to ``BLENDER_USER_RESOURCES``; tools/test.sh points it at a
throwaway folder, and so does this file when it is unset.
"""

from __future__ import annotations

import atexit
import importlib
import os
import shutil
import sys
import tempfile
import types
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ADDON_DIR = ROOT / "addon"
DATA = ROOT.parent / "shared" / "data"
DEV_REPO = "cdray_dev"
ADDON_MODULE = f"bl_ext.{DEV_REPO}.cdray"

if "BLENDER_USER_RESOURCES" not in os.environ:
    _resources = tempfile.mkdtemp(prefix="cdray-blender-")
    os.environ["BLENDER_USER_RESOURCES"] = _resources
    atexit.register(shutil.rmtree, _resources, True)

if str(Path(__file__).parent) not in sys.path:
    sys.path.insert(0, str(Path(__file__).parent))


def import_addon_core():
    """``cdray_addon.core`` from addon/core, without the add-on's bpy modules."""
    if "cdray_addon" not in sys.modules:
        pkg = types.ModuleType("cdray_addon")
        pkg.__path__ = [str(ADDON_DIR)]
        sys.modules["cdray_addon"] = pkg
    core = importlib.import_module("cdray_addon.core")
    for name in ("cache", "camera", "importing", "labels", "paths", "placement", "source", "stamp"):
        importlib.import_module(f"cdray_addon.core.{name}")
    return core


@pytest.fixture(scope="session")
def core():
    return import_addon_core()


def import_bpy_or_skip():
    try:
        import bpy
    except ImportError as exc:
        pytest.skip(f"needs the bpy package (Blender as a Python module): {exc}")
    return bpy


@pytest.fixture(scope="session")
def bpy():
    return import_bpy_or_skip()


def _repo_dir() -> Path:
    d = Path(tempfile.mkdtemp(prefix="cdray-dev-repo-"))
    link = d / "cdray"
    try:
        link.symlink_to(ADDON_DIR, target_is_directory=True)
    except OSError:  # no symlinks here: a copy does as well
        shutil.copytree(ADDON_DIR, link, ignore=shutil.ignore_patterns("__pycache__", "wheels"))
    return d


def enable_dev_addon(bpy):
    """Enable the add-on from the source tree; returns its package."""
    repos = bpy.context.preferences.extensions.repos
    if not any(r.module == DEV_REPO for r in repos):
        repos.new(name="cdray dev", module=DEV_REPO, custom_directory=str(_repo_dir()), source="USER")
    if ADDON_MODULE not in bpy.context.preferences.addons:
        result = bpy.ops.preferences.addon_enable(module=ADDON_MODULE)
        assert result == {"FINISHED"}, result
    return sys.modules[ADDON_MODULE]


def disable_dev_addon(bpy):
    if ADDON_MODULE in bpy.context.preferences.addons:
        bpy.ops.preferences.addon_disable(module=ADDON_MODULE)


@pytest.fixture(scope="session")
def addon(bpy):
    module = enable_dev_addon(bpy)
    yield module
    disable_dev_addon(bpy)


@pytest.fixture
def scene(bpy, addon):
    """An empty file with the add-on enabled (re-enabled if a test disabled it) and an empty cache."""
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
