"""Helpers for the Blender add-on tests: run bpy code in a fresh process with the add-on registered.

Each run gets its own ``BLENDER_USER_RESOURCES`` folder and a clean environment (no ``PYTHONPATH``),
working in the test's temporary folder, so nothing leaks between tests or into the user's Blender.

The repository root is itself the add-on package; the child process links it into a temporary folder
under the name ``polyprims_addon`` and imports it from there, so the add-on's relative imports
(``operators`` -> ``..polyprims``) resolve exactly as in an installed extension. The prelude defines
``addon``, ``core`` (the add-on's own ``polyprims`` core), ``remesh``, ``axes``, ``np`` and ``bpy``,
and a helper ``ok(result)`` asserting an operator returned ``{'FINISHED'}``.
"""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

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
from polyprims_addon.operators import remesh, axes

def ok(result):
    assert result == {{"FINISHED"}}, result

def clear_scene():
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)
"""


def run_addon(code, tmp_path, *, helpers="", timeout=120):
    """Run ``code`` after the prelude and ``helpers``; returns the CompletedProcess (raises with output on failure).

    Both are dedented separately; the child prints ``BODY DONE`` last and this checks for it, so a body
    that silently never ran (swallowed into a helper by indentation) fails the test.
    """
    body = PRELUDE + textwrap.dedent(helpers) + "\n" + textwrap.dedent(code) + "\nprint('BODY DONE')\n"
    user = tmp_path / "blender_user"
    user.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(user))
    env.pop("PYTHONPATH", None)
    proc = subprocess.run([sys.executable, "-c", body], env=env, cwd=tmp_path, capture_output=True, text=True,
                          timeout=timeout)
    if proc.returncode != 0:
        raise AssertionError(f"child process failed with exit status {proc.returncode}\n"
                             f"--- stdout ---\n{proc.stdout[-6000:]}\n--- stderr ---\n{proc.stderr[-6000:]}")
    assert proc.stdout.rstrip().endswith("BODY DONE"), proc.stdout[-3000:]
    return proc
