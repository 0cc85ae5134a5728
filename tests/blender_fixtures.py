"""Run Blender test bodies in a fresh process with the add-on registered, and the helpers they share.

A Blender test is two functions of a test module: the test itself, which pytest runs and which calls
``run_addon(tmp_path, body, **kwargs)``, and its body, a plain function (named ``body_*`` so pytest
does not collect it) that runs in a child process: :func:`child_main` puts this folder on ``sys.path``,
resets Blender to an empty file, links the repository into a temporary folder under the package name
``polyprims_addon`` and registers it from there (so the add-on's relative imports, ``operators`` ->
``..polyprims``, resolve exactly as in an installed extension), imports the body's module and calls the
body with ``kwargs``. Each run gets its own ``BLENDER_USER_RESOURCES`` folder and a clean environment
(no ``PYTHONPATH``), working in the test's temporary folder, so nothing leaks between tests or into the
user's Blender.

Test modules must import without bpy (the parent pytest process never loads Blender): bodies and
helpers import ``bpy`` and the add-on (``polyprims_addon.operators...``) inside the function.
"""

import importlib
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, has_bpy, run_bpy

TESTS = Path(__file__).resolve().parent

#: Marks a module of Blender tests: skipped where the bpy module is not installed.
needs_bpy = [pytest.mark.blender, pytest.mark.skipif(not has_bpy(), reason="the bpy module is not installed")]

_CHILD = """
import sys
sys.path.insert(0, {tests!r})
import blender_fixtures
blender_fixtures.child_main({target!r}, {kwargs!r})
"""


def run_addon(tmp_path, body, *, timeout=120, **kwargs):
    """Run ``body(**kwargs)`` in a fresh Blender process with the add-on registered; return the CompletedProcess.

    ``kwargs`` must be JSON values or paths (passed as strings). The child prints ``BODY DONE`` and the
    body's name last and this checks for it, so a body that never ran, or ended early, fails the test;
    a failing assertion in the body fails it with the child's traceback.
    """
    target = f"{body.__module__}:{body.__name__}"
    args = json.dumps({k: str(v) if isinstance(v, Path) else v for k, v in kwargs.items()})
    code = _CHILD.format(tests=str(TESTS), target=target, kwargs=args)
    proc = run_bpy(code, user_resources=tmp_path / "blender_user", cwd=tmp_path, timeout=timeout)
    assert proc.stdout.rstrip().endswith(f"BODY DONE {target}"), proc.stdout[-3000:]
    return proc


def reset_blender():
    """Start from an empty file: no objects, meshes or materials (the factory startup has a cube)."""
    import bpy

    bpy.ops.wm.read_homefile(use_empty=True)


def child_main(target, kwargs):
    """In the child process: reset Blender, register the add-on, run the body ``'module:function'``."""
    link_dir = tempfile.mkdtemp(prefix="polyprims_addon_")
    os.symlink(ROOT, os.path.join(link_dir, "polyprims_addon"))
    sys.path.insert(0, link_dir)
    reset_blender()
    importlib.import_module("polyprims_addon").register()
    module, name = target.split(":")
    getattr(importlib.import_module(module), name)(**json.loads(kwargs))
    print(f"BODY DONE {target}", flush=True)


# ---------------------------------------------------------------------------------------------- helpers
def ok(result):
    """Assert that an operator returned ``{'FINISHED'}``."""
    assert result == {"FINISHED"}, result


def clear_scene():
    """Remove every object."""
    import bpy

    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)


def blender_arrays(obj):
    """Return vertices (V, 3) float64, triangles (F, 3) in the object's local Blender axes, face sources (F,)."""
    me = obj.data
    v = np.zeros(len(me.vertices) * 3)
    me.vertices.foreach_get("co", v)
    f = np.zeros(len(me.polygons) * 3, dtype=np.int32)
    me.polygons.foreach_get("vertices", f)
    src = np.zeros(len(me.polygons), dtype=np.int32)
    if "polyprim_source" in me.attributes:
        me.attributes["polyprim_source"].data.foreach_get("value", src)
    return v.reshape(-1, 3), f.reshape(-1, 3), src


def volume(v, f):
    """Return the volume enclosed by triangles ``f`` over vertices ``v`` (positive for outward winding)."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6)


def select(*objs, active=None):
    """Show and select exactly ``objs``; the first (or ``active``) becomes the active object."""
    import bpy

    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    for o in objs:
        o.hide_set(False)
        o.select_set(True)
    bpy.context.view_layer.objects.active = active or objs[0]
