"""``make demo`` end to end, at a tiny size: import the showcase with the add-on, save the .blend, render."""

from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import ROOT, has_bpy


@pytest.mark.skipif(not has_bpy(), reason="the bpy module is not installed")
def test_demo_imports_saves_and_renders(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "tools" / "demo.py"),
            "--out",
            str(out),
            "--width",
            "64",
            "--samples",
            "2",
            "--resolution",
            "24",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "6 rendered" in proc.stdout, proc.stdout
    for stage in ["start Blender", "import + mesh", "save .blend", "render (Cycles, CPU)", "total"]:
        assert stage in proc.stdout
    blend, png = out / "demo.blend", out / "demo.png"
    assert blend.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert str(blend.resolve()) in proc.stdout and str(png.resolve()) in proc.stdout
    # The saved file holds the imported objects, with their polyprim settings.
    check = subprocess.run(
        [
            sys.executable,
            "-c",
            f"""
import bpy
bpy.ops.wm.open_mainfile(filepath={str(blend)!r})
meshes = [ob for ob in bpy.data.objects if ob.type == "MESH" and not ob.hide_render]
assert len(meshes) == 6, [ob.name for ob in meshes]
assert all(len(ob.data.polygons) > 0 for ob in meshes)
assert bpy.context.scene.camera is not None
print("ok")
""",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env={**__import__("os").environ, "BLENDER_USER_RESOURCES": str(tmp_path / "user")},
    )
    assert check.returncode == 0 and "ok" in check.stdout, check.stdout[-2000:] + check.stderr[-2000:]
