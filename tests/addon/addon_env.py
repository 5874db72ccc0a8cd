"""Where things are, and how the add-on is loaded, for the add-on tests (imported by conftest.py
and by test modules; kept out of conftest.py so that ``import`` always finds this one)."""

from __future__ import annotations

import importlib
import shutil
import sys
import tempfile
import types
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ADDON_DIR = ROOT / "addon"
DATA = ROOT.parent / "shared" / "data"
DEV_REPO = "cdray_dev"
ADDON_MODULE = f"bl_ext.{DEV_REPO}.cdray"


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


def _repo_dir() -> Path:
    d = Path(tempfile.mkdtemp(prefix="cdray-dev-repo-"))
    link = d / "cdray"
    try:
        link.symlink_to(ADDON_DIR, target_is_directory=True)
    except OSError:  # no symlinks here: a copy does as well
        shutil.copytree(ADDON_DIR, link, ignore=shutil.ignore_patterns("__pycache__", "wheels"))
    return d


def enable_dev_addon(bpy):
    """Enable the add-on from the source tree (a local extension repository whose ``cdray`` entry
    links to addon/); returns its package."""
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
