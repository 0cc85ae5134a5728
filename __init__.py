"""Blender extension entry point of polyprims.

Blender imports this package (as ``bl_ext.<repository>.polyprims`` when installed as an extension) and calls
``register()`` / ``unregister()``. Everything bpy lives in ``operators``; the numerical core ``polyprims``
never imports bpy. Imports are relative so that the package works under any name.
"""

from . import operators


def register():
    """Register the add-on's classes, menus and handlers (delegates to ``operators.register``)."""
    operators.register()


def unregister():
    """Unregister everything ``register`` added (delegates to ``operators.unregister``)."""
    operators.unregister()
