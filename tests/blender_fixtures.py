"""Helpers for the Blender add-on tests: run bpy code in a fresh process with the add-on registered.

Each run gets its own ``BLENDER_USER_RESOURCES`` folder and a clean environment (no ``PYTHONPATH``),
working in the test's temporary folder, so nothing leaks between tests or into the user's Blender.

The repository root is itself the add-on package; the child process links it into a temporary folder
under the name ``polyprims_addon`` and imports it from there, so the add-on's relative imports
(``operators`` -> ``..polyprims``) resolve exactly as in an installed extension. The prelude defines
``addon``, ``core`` (the add-on's own ``polyprims`` core), ``remesh``, ``axes``, ``np`` and ``bpy``,
a helper ``ok(result)`` asserting an operator returned ``{'FINISHED'}``, ``clear_scene()``, and
``blender_arrays(obj)`` / ``volume(v, f)`` reading a mesh object's arrays and the volume they enclose.
"""

import textwrap

from conftest import ROOT, run_bpy

PRELUDE = f"""
import os, sys, tempfile
import numpy as np
_link_dir = tempfile.mkdtemp(prefix="polyprims_addon_")
os.symlink({str(ROOT)!r}, os.path.join(_link_dir, "polyprims_addon"))
sys.path.insert(0, _link_dir)
import bpy
import polyprims_addon as addon
addon.register()
from polyprims_addon import polyprims as core
from polyprims_addon.operators import axes, jobs, live, object_shapes, remesh
from polyprims_addon.operators.session import SESSION

def ok(result):
    assert result == {{"FINISHED"}}, result

def clear_scene():
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)

def blender_arrays(obj):
    # vertices (V, 3) float64 and triangles (F, 3) in the object's local Blender axes, face sources (F,)
    me = obj.data
    v = np.zeros(len(me.vertices) * 3); me.vertices.foreach_get("co", v)
    f = np.zeros(len(me.polygons) * 3, dtype=np.int32); me.polygons.foreach_get("vertices", f)
    src = np.zeros(len(me.polygons), dtype=np.int32)
    if "polyprim_source" in me.attributes:
        me.attributes["polyprim_source"].data.foreach_get("value", src)
    return v.reshape(-1, 3), f.reshape(-1, 3), src

def volume(v, f):
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6)
"""


def run_addon(code, tmp_path, *, helpers="", timeout=120):
    """Run ``code`` after the prelude and ``helpers``; returns the CompletedProcess (raises with output on failure).

    Both are dedented separately; the child prints ``BODY DONE`` last and this checks for it, so a body
    that silently never ran (swallowed into a helper by indentation) fails the test.
    """
    body = PRELUDE + textwrap.dedent(helpers) + "\n" + textwrap.dedent(code) + "\nprint('BODY DONE')\n"
    proc = run_bpy(body, user_resources=tmp_path / "blender_user", cwd=tmp_path, timeout=timeout)
    assert proc.stdout.rstrip().endswith("BODY DONE"), proc.stdout[-3000:]
    return proc
