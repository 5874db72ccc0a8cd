"""App handlers: keep stored source paths pointing at the same files when a .blend is saved elsewhere.

Blender remaps the relative paths of its own data (images, libraries) on *Save As*; a string
property is not one of them, so ``save_pre`` does the same for volume objects, and ``save_post``
puts the old paths back when the save was a copy (the open file stayed where it was).
Disabling the add-on removes the handlers and empties the volume cache.
"""

import bpy

from . import volumes
from .core import cache, paths

_pending = {}  # object name -> stored path before save_pre changed it


@bpy.app.handlers.persistent
def cdray_save_pre(filepath, *_args):
    _pending.clear()
    old = bpy.data.filepath
    make_relative = bpy.context.preferences.filepaths.use_relative_paths
    for obj in volumes.volume_objects():
        if obj.library is not None or not obj.cdray.filepath:
            continue
        stored = obj.cdray.filepath
        try:
            new = paths.remap(stored, old, filepath, make_relative)
        except ValueError:
            continue
        if new != stored:
            _pending[obj.name] = stored
            obj.cdray.filepath = new


@bpy.app.handlers.persistent
def cdray_save_post(filepath, *_args):
    try:
        if bpy.path.abspath(bpy.data.filepath) != bpy.path.abspath(filepath):  # saved a copy
            for name, stored in _pending.items():
                obj = bpy.data.objects.get(name)
                if obj is not None and volumes.is_volume(obj):
                    obj.cdray.filepath = stored
    finally:
        _pending.clear()


_HANDLERS = ((bpy.app.handlers.save_pre, cdray_save_pre), (bpy.app.handlers.save_post, cdray_save_post))

classes = ()


def register():
    for handler_list, fn in _HANDLERS:
        for old in [h for h in handler_list if getattr(h, "__name__", "") == fn.__name__]:
            handler_list.remove(old)  # a copy left by a module reload
        handler_list.append(fn)


def unregister():
    for handler_list, fn in _HANDLERS:
        for old in [h for h in handler_list if getattr(h, "__name__", "") == fn.__name__]:
            handler_list.remove(old)
    cache.CACHE.clear()
