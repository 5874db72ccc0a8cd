"""cdray: label volumes in Blender, rendered straight from the voxels.

Registers the add-on's modules in order and unregisters them in reverse; each module owns a
``classes`` tuple and its own ``register``/``unregister``. The logic that needs no Blender lives
in ``core`` (importable without bpy).
"""

from . import handlers, import_menu, operators, panels, properties

_modules = (properties, operators, panels, import_menu, handlers)


def register():
    for module in _modules:
        module.register()


def unregister():
    for module in reversed(_modules):
        module.unregister()
