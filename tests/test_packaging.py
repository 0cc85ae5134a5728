"""Packaging tests: the manifest, the build, registration in headless Blender and the core's independence.

Blender code runs in fresh processes (see conftest.run_bpy) so that every test starts from a clean session.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
import tomllib
import zipfile
from pathlib import Path

import pytest
from conftest import ROOT, has_bpy, load_build_tool, run_bpy, run_python

needs_bpy = pytest.mark.skipif(not has_bpy(), reason="the bpy module is not installed")


# --- manifest ---------------------------------------------------------------------------------------------


def test_manifest_fields():
    manifest = tomllib.loads((ROOT / "blender_manifest.toml").read_text())
    assert manifest["id"] == "polyprims"
    assert manifest["type"] == "add-on"
    assert manifest["blender_version_min"] == "4.2.0"
    assert manifest["license"] == ["SPDX:GPL-3.0-or-later"]
    assert "files" in manifest["permissions"]
    assert "wheels" not in manifest, "the committed manifest lists no wheels; tools/build_extension.py adds them"
    assert set(manifest["platforms"]) == {"linux-x64", "windows-x64", "macos-arm64", "macos-x64"}
    excludes = manifest["build"]["paths_exclude_pattern"]
    for pattern in ["/tests/", "/bench/", "/tools/", "/out/", "__pycache__/", ".*"]:
        assert pattern in excludes


def test_manifest_passes_blenders_validator(blender_ext):
    proc = subprocess.run([sys.executable, str(blender_ext), "validate", str(ROOT)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Success" in proc.stdout


def test_validator_rejects_a_broken_manifest(blender_ext, tmp_path):
    # The negative control: the same validator call fails on a manifest whose id is not an identifier.
    text = (ROOT / "blender_manifest.toml").read_text().replace('id = "polyprims"', 'id = "poly-prims"')
    (tmp_path / "blender_manifest.toml").write_text(text)
    (tmp_path / "__init__.py").write_text("")
    proc = subprocess.run([sys.executable, str(blender_ext), "validate", str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode != 0
    assert 'key "id" invalid' in proc.stdout + proc.stderr


def test_build_copy_of_manifest_lists_wheels(tmp_path, blender_ext):
    tool = load_build_tool()
    wheels = ["./wheels/scikit_image-0.26.0-cp311-cp311-win_amd64.whl", "./wheels/packaging-26.4-py3-none-any.whl"]
    tool.write_manifest(ROOT / "blender_manifest.toml", tmp_path / "blender_manifest.toml", wheels)
    (tmp_path / "__init__.py").write_text("")
    manifest = tomllib.loads((tmp_path / "blender_manifest.toml").read_text())
    assert manifest["wheels"] == wheels
    assert manifest["id"] == "polyprims" and "files" in manifest["permissions"]
    proc = subprocess.run([sys.executable, str(blender_ext), "validate", str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_wheel_selection_drops_numpy_and_duplicate_pure_wheels(tmp_path):
    tool = load_build_tool()
    names = [
        "numpy-1.26.4-cp311-cp311-win_amd64.whl",
        "networkx-3.6.1-py3-none-any.whl",
        "networkx-3.7-py3-none-any.whl",
        "scipy-1.17.1-cp311-cp311-win_amd64.whl",
        "scipy-1.17.1-cp313-cp313-win_amd64.whl",
    ]
    dest = tmp_path / f"full-cp311-{'windows-x64'}"
    dest.mkdir()
    for name in names:
        (dest / name).write_bytes(b"")
    (dest / ".complete").write_text("ok\n")
    found = tool.download_wheels("windows-x64", "3.11", cache=tmp_path, minimal=False)
    assert [w.name for w in found if w.name.startswith("numpy")] == []
    kept = [w.name for w in tool.deduplicate_pure(found)]
    assert kept == [
        "networkx-3.7-py3-none-any.whl",
        "scipy-1.17.1-cp311-cp311-win_amd64.whl",
        "scipy-1.17.1-cp313-cp313-win_amd64.whl",
    ]
    # An abi3 wheel (cp310 on) serves both Pythons: pip's cp313-specific pick of the same release goes.
    flint = [
        tmp_path / n
        for n in [
            "python_flint-0.9.0-cp310-abi3-win_amd64.whl",
            "python_flint-0.9.0-cp313-cp313-win_amd64.whl",
            "scipy-1.17.1-cp313-cp313-win_amd64.whl",
        ]
    ]
    assert [w.name for w in tool.drop_covered_by_abi3(flint, pythons=["3.11", "3.13"])] == [
        "python_flint-0.9.0-cp310-abi3-win_amd64.whl",
        "scipy-1.17.1-cp313-cp313-win_amd64.whl",
    ]
    # ... but not when the abi3 wheel starts after the oldest Python.
    late = [tmp_path / "x-1.0-cp312-abi3-win_amd64.whl", tmp_path / "x-1.0-cp311-cp311-win_amd64.whl"]
    assert len(tool.drop_covered_by_abi3(late, pythons=["3.11", "3.13"])) == 2


# --- the built zip ----------------------------------------------------------------------------------------


def test_extension_zip_contents(extension_zip):
    with zipfile.ZipFile(extension_zip) as zf:
        names = zf.namelist()
    for required in [
        "blender_manifest.toml",
        "__init__.py",
        "polyprims/__init__.py",
        "operators/__init__.py",
        "LICENSE",
    ]:
        assert required in names
    for name in names:
        top = name.split("/")[0]
        assert top not in {"tests", "bench", "tools", "out", "build", "dist", "requirements"}, name
        assert not top.startswith("."), name
        assert "__pycache__" not in name and not name.endswith(".pyc"), name
        assert not name.endswith(".whl") or name.startswith("wheels/"), name
    assert not any(n.split("/")[-1].startswith("numpy") for n in names)


# --- the core is independent of Blender -------------------------------------------------------------------


def test_core_imports_without_bpy_in_a_fresh_process():
    proc = run_python("""
        import importlib, pkgutil, sys
        import polyprims
        for info in pkgutil.walk_packages(polyprims.__path__, "polyprims."):
            if not info.name.endswith("__main__"):
                importlib.import_module(info.name)
        bad = sorted(m for m in sys.modules if m.split(".")[0] in ("bpy", "operators", "bl_ext", "addon_utils"))
        assert not bad, bad
        print(len([m for m in sys.modules if m.startswith("polyprims")]))
        """)
    assert int(proc.stdout.split()[-1]) >= 2


def _absolute_imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            found.append(node.module or "")
    return found


def test_core_uses_relative_imports_only():
    offenders = []
    for path in sorted((ROOT / "polyprims").rglob("*.py")):
        for name in _absolute_imports(path):
            if name.split(".")[0] in {"polyprims", "operators", "bpy", "bmesh", "mathutils", "bl_ext"}:
                offenders.append(f"{path.relative_to(ROOT)}: import {name}")
    assert not offenders, offenders


# --- registration in headless Blender ---------------------------------------------------------------------


@needs_bpy
def test_register_unregister_twice_as_a_plain_package(tmp_path):
    # The repository root imported under an arbitrary package name, with the root itself off sys.path:
    # any absolute `import polyprims` / `import operators` inside the add-on would fail here.
    (tmp_path / "pp_addon_under_test").symlink_to(ROOT, target_is_directory=True)
    run_bpy(
        f"""
        import os, sys
        ROOT = {str(ROOT)!r}
        sys.path[:] = [p for p in sys.path if os.path.realpath(p or os.getcwd()) != os.path.realpath(ROOT)]
        sys.path.insert(0, {str(tmp_path)!r})
        import bpy
        import pp_addon_under_test as addon
        for _ in range(2):
            addon.register()
            addon.unregister()
        assert "polyprims" not in sys.modules and "operators" not in sys.modules, "absolute imports used"
        assert "pp_addon_under_test.operators" in sys.modules
        print("ok")
        """,
        user_resources=tmp_path / "blender_user",
    )


@needs_bpy
def test_installed_extension_enables_and_disables_twice(installed_extension):
    proc = installed_extension("""
        import addon_utils

        def fail(ex):
            raise ex

        for _ in range(2):
            addon_utils.disable(MODULE, default_set=True, handle_error=fail)
            assert MODULE not in bpy.context.preferences.addons
            addon_utils.enable(MODULE, default_set=True, handle_error=fail)
            assert MODULE in bpy.context.preferences.addons
        import importlib
        core = importlib.import_module(MODULE + ".polyprims")
        assert core.__file__.startswith(os.path.dirname(mod.__file__)), core.__file__
        assert "polyprims" not in sys.modules and "operators" not in sys.modules, "absolute imports used"
        installed = sorted(os.listdir(os.path.dirname(mod.__file__)))
        assert "tests" not in installed and "tools" not in installed, installed
        print("ok", installed)
        """)
    assert "ok" in proc.stdout


#: Drives the installed add-on's own operators: add two primitives, a boolean of them, import the showcase.
OPERATOR_CHECKS = """
for op in ("IMPORT_SCENE_OT_polyprims_pov", "MESH_OT_primitive_polyprim_add", "OBJECT_OT_polyprim_boolean"):
    assert getattr(bpy.types, op).__module__.startswith(MODULE + "."), (op, getattr(bpy.types, op).__module__)
assert bpy.ops.mesh.primitive_polyprim_add(kind="QUADRIC", resolution=24) == {"FINISHED"}
a = bpy.context.active_object
assert a.polyprim.enabled and len(a.data.polygons) > 0
assert bpy.ops.mesh.primitive_polyprim_add(kind="QUARTIC", resolution=24, location=(0.6, 0.0, 0.0)) == {"FINISHED"}
b = bpy.context.active_object
for ob in bpy.context.view_layer.objects:
    ob.select_set(ob in (a, b))
bpy.context.view_layer.objects.active = a
assert bpy.ops.object.polyprim_boolean(operation="DIFFERENCE") == {"FINISHED"}
result = bpy.context.active_object
assert result not in (a, b) and result.polyprim.kind == "CSG" and len(result.data.polygons) > 0
before = set(bpy.data.objects)
showcase = os.path.join(os.path.dirname(mod.__file__), "examples", "showcase.pov")   # the installed copy
assert bpy.ops.import_scene.polyprims_pov(filepath=showcase, resolution=24) == {"FINISHED"}
shown = [ob for ob in set(bpy.data.objects) - before if ob.type == "MESH" and not ob.hide_render]
assert len(shown) == 6 and all(len(ob.data.polygons) > 0 for ob in shown), [ob.name for ob in shown]
print("operators ok")
"""


@needs_bpy
def test_installed_extension_adds_meshes_booleans_and_imports(installed_extension):
    proc = installed_extension(OPERATOR_CHECKS)
    assert "operators ok" in proc.stdout


# --- what the minimal wheel set must cover ----------------------------------------------------------------


def test_core_meshes_without_the_unbundled_dependencies():
    # `make extension` bundles only the distributions the add-on imports (and their run-time helpers), not
    # scikit-image's whole declared closure: every core module must then import, and meshing work, with the
    # rest of that closure absent.
    tool = load_build_tool()
    absent = sorted(set(tool.IMPORT_TO_DIST) - tool.bundled_import_names()) + ["bpy"]
    code = """
        import sys
        for name in ABSENT:
            sys.modules[name] = None     # any import of these now raises ImportError
        import numpy as np
        import importlib, pkgutil
        import polyprims
        for info in pkgutil.walk_packages(polyprims.__path__, "polyprims."):
            if not info.name.endswith("__main__"):
                importlib.import_module(info.name)
        from skimage.measure import marching_cubes
        import manifold3d
        v = np.linspace(-1.0, 1.0, 24)
        x, y, z = np.meshgrid(v, v, v, indexing="ij")
        verts, faces, _, _ = marching_cubes(x**2 + y**2 + z**2 - 0.5, 0.0)
        solid = manifold3d.Manifold.sphere(1.0, 32) - manifold3d.Manifold.cube((1.0, 1.0, 1.0))
        assert len(faces) > 0 and solid.volume() > 0
        if hasattr(polyprims, "mesh") and hasattr(polyprims, "Poly"):
            sphere = polyprims.Poly.from_terms({(2, 0, 0): 1.0, (0, 2, 0): 1.0, (0, 0, 2): 1.0, (0, 0, 0): -1.0})
            m = polyprims.mesh(sphere, bounds=((-2, -2, -2), (2, 2, 2)), resolution=24)
            assert len(m.faces) > 0
            print("meshed", len(m.faces))
        print("ok")
        """
    proc = run_python(f"ABSENT = {absent!r}\n" + textwrap.dedent(code))
    assert "ok" in proc.stdout


@needs_bpy
@pytest.mark.skipif(sys.platform != "linux", reason="builds and installs the linux-x64 zip")
def test_linux_zip_with_bundled_wheels_installs_and_works_alone(installed_extension, tmp_path):
    # The Linux zip exactly as `make extension` builds it (both Pythons; the wheels are cached in build/wheels).
    # Inside Blender, every bundled package must come from the zip's own wheels, and the packages the zip
    # leaves out must not be needed.
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "tools" / "build_extension.py"),
            "--platforms",
            "linux-x64",
            "--output-dir",
            str(tmp_path / "dist"),
            "--staging",
            str(tmp_path / "stage"),
        ],
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0 and "pip download" in proc.stdout + proc.stderr and "HTTP" in proc.stderr:
        pytest.skip(f"could not download wheels: {proc.stderr[-400:]}")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (zip_path,) = sorted((tmp_path / "dist").glob("*linux_x64.zip"))
    with zipfile.ZipFile(zip_path) as zf:
        wheels = [n for n in zf.namelist() if n.endswith(".whl")]
    assert wheels and not any(n.startswith("wheels/numpy") for n in wheels), wheels
    tool = load_build_tool()
    bundled = tool.bundled_import_names()
    finder = f"BUNDLED = {bundled!r}\nABSENT = {set(tool.IMPORT_TO_DIST) - bundled!r}\n" + textwrap.dedent("""
        import importlib, importlib.machinery
        user = os.environ["BLENDER_USER_RESOURCES"]

        class OnlyFromTheExtension:
            # Blender's own Python has NumPy but none of these: take them from the installed wheels only.
            bundled = BUNDLED
            absent = ABSENT

            def find_spec(self, name, path=None, target=None):
                top = name.split(".")[0]
                if top in self.absent:
                    raise ImportError(f"{name} is not bundled")
                if name in self.bundled:
                    spec = importlib.machinery.PathFinder.find_spec(name, [p for p in sys.path if p.startswith(user)])
                    if spec is None:
                        raise ImportError(f"{name} is not in the extension's wheels")
                    return spec
                return None

        sys.meta_path.insert(0, OnlyFromTheExtension())
        """)
    result = installed_extension(
        textwrap.dedent("""
        import importlib
        import numpy as np
        import skimage, manifold3d
        from skimage.measure import marching_cubes
        assert skimage.__file__.startswith(user) and manifold3d.__file__.startswith(user)
        core = importlib.import_module(MODULE + ".polyprims")
        v = np.linspace(-1.0, 1.0, 16)
        x, y, z = np.meshgrid(v, v, v, indexing="ij")
        assert len(marching_cubes(x**2 + y**2 + z**2 - 0.5, 0.0)[1]) > 0
        if hasattr(core, "mesh") and hasattr(core, "Poly"):
            sphere = core.Poly.from_terms({(2, 0, 0): 1.0, (0, 2, 0): 1.0, (0, 0, 2): 1.0, (0, 0, 0): -1.0})
            print("meshed", len(core.mesh(sphere, bounds=((-2, -2, -2), (2, 2, 2)), resolution=16).faces))
        print("ok", skimage.__version__)
        """)
        + OPERATOR_CHECKS,
        zip_path=zip_path,
        before=finder,
    )
    assert "ok" in result.stdout and "operators ok" in result.stdout


# --- the one-command set-up -------------------------------------------------------------------------------


def _venv_sh(*args, cwd):
    return subprocess.run(
        ["bash", str(ROOT / "tools" / "venv.sh"), *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=300
    )


def test_venv_script_reports_a_missing_interpreter(tmp_path):
    (tmp_path / "req.txt").write_text("# nothing\n")
    proc = _venv_sh(tmp_path / "v", tmp_path / "req.txt", "3.99", "python3.99", "/nonexistent/python", cwd=tmp_path)
    assert proc.returncode == 3
    assert "no working Python 3.99" in proc.stderr
    assert not (tmp_path / "v").exists()


def test_venv_script_creates_reuses_and_refreshes_on_a_requirements_change(tmp_path):
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    base = getattr(sys, "_base_executable", sys.executable)
    req = tmp_path / "req.txt"
    req.write_text("# empty environment\n")
    venv = tmp_path / "v"
    first = _venv_sh(venv, req, version, "python0-missing", base, cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    assert first.stdout.strip().splitlines()[-1] == f"{venv}/bin/python"
    assert "creating" in first.stderr and "installing" in first.stderr
    again = _venv_sh(venv, req, version, base, cwd=tmp_path)
    assert again.returncode == 0 and again.stderr == "", again.stderr  # up to date: nothing to do
    req.write_text("# changed\n")
    changed = _venv_sh(venv, req, version, base, cwd=tmp_path)
    assert changed.returncode == 0, changed.stderr
    assert "installing" in changed.stderr and "creating" not in changed.stderr
