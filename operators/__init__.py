"""The Blender layer of polyprims: properties, operators, menus, panel, handlers and POV-Ray I/O.

Everything that touches bpy lives in this package; the repository root ``__init__.py`` delegates to
``register()`` and ``unregister()`` here. The numerical work is all in the core package
``polyprims`` (imported relatively as ``..polyprims``).
"""

import importlib

_MODULES = (
    "properties",
    "jobs",
    "live",
    "remesh",
    "add_menu",
    "panel",
    "bounds",
    "boolean",
    "tree_objects",
    "io_import",
    "io_export",
)


def _modules():
    """Import the submodules and return them in registration order.

    They are imported here, not at the top, so that importing the package needs no bpy.
    """
    return [importlib.import_module(f"{__name__}.{name}") for name in _MODULES]


def register():
    """Register every class, then ``Object.polyprim``, menus, handlers (in that order)."""
    import bpy

    mods = _modules()
    for mod in mods:
        for cls in getattr(mod, "CLASSES", ()):
            bpy.utils.register_class(cls)
    for mod in mods:
        for hook in ("register_properties", "register_menus", "register_handlers"):
            if hasattr(mod, hook):
                getattr(mod, hook)()


def unregister():
    """Undo ``register`` in reverse order."""
    import bpy

    mods = _modules()
    for mod in reversed(mods):
        for hook in ("unregister_handlers", "unregister_menus", "unregister_properties"):
            if hasattr(mod, hook):
                getattr(mod, hook)()
    for mod in reversed(mods):
        for cls in reversed(getattr(mod, "CLASSES", ())):
            bpy.utils.unregister_class(cls)
