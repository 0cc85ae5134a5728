"""Shared pytest fixtures and helpers for the polyprims tests.

Blender tests run their bpy code in a fresh Python process (``run_bpy``): each gets a clean Blender session,
its own ``BLENDER_USER_RESOURCES`` and no state leaks into the core tests that share the pytest process.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def has_bpy() -> bool:
    """Return True when the bpy module is installed (found without importing it)."""
    return importlib.util.find_spec("bpy") is not None


def load_build_tool():
    """``tools/build_extension.py`` as a module (it is a script, not part of a package)."""
    spec = importlib.util.spec_from_file_location("build_extension", ROOT / "tools" / "build_extension.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def blender_ext_tool() -> Path | None:
    """Path of Blender's ``bl_pkg/cli/blender_ext.py`` inside the installed bpy wheel, or None."""
    return load_build_tool().blender_ext_path()


def run_python(
    code: str, *, env: dict | None = None, cwd: Path | None = None, timeout: float = 300, check: bool = True
) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh ``sys.executable`` process; on failure raise with its output.

    ``env`` entries are added to (not substituted for) the current environment; a value of None removes the
    variable. ``PYTHONPATH`` is removed unless given, so the child sees only what the code puts on sys.path.
    """
    full_env = dict(os.environ)
    full_env.pop("PYTHONPATH", None)
    for key, value in (env or {}).items():
        if value is None:
            full_env.pop(key, None)
        else:
            full_env[key] = str(value)
    proc = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        env=full_env,
        cwd=cwd or ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    if check and proc.returncode != 0:
        raise AssertionError(
            f"child process failed with exit status {proc.returncode}\n"
            f"--- stdout ---\n{proc.stdout[-6000:]}\n--- stderr ---\n{proc.stderr[-6000:]}"
        )
    return proc


def run_bpy(
    code: str,
    *,
    user_resources: Path,
    env: dict | None = None,
    cwd: Path | None = None,
    timeout: float = 300,
    check: bool = True,
) -> subprocess.CompletedProcess:
    """Run ``code`` (which should ``import bpy``) in a fresh process with its own Blender user folder.

    ``BLENDER_USER_RESOURCES`` points at ``user_resources`` so that installed extensions and preferences
    never touch the real user's Blender folders.
    """
    user_resources.mkdir(parents=True, exist_ok=True)
    return run_python(
        code, env={"BLENDER_USER_RESOURCES": user_resources, **(env or {})}, cwd=cwd, timeout=timeout, check=check
    )


@pytest.fixture(scope="session")
def blender_ext() -> Path:
    """Blender's extension tool ``blender_ext.py`` (skips where bpy is not installed)."""
    if not has_bpy():
        pytest.skip("the bpy module is not installed")
    tool = blender_ext_tool()
    if tool is None:
        pytest.skip("bpy is installed but has no bl_pkg/cli/blender_ext.py")
    return tool


@pytest.fixture(scope="session")
def extension_zip(tmp_path_factory, blender_ext) -> Path:
    """Build an extension zip from this tree by tools/build_extension.py, without bundled wheels.

    The tests' Python already has the dependencies, so installing this zip tests the packaging (manifest,
    excludes, relative imports) without downloading wheels; ``make extension`` builds the full zips.
    """
    out = tmp_path_factory.mktemp("extension")
    subprocess.run(
        [
            sys.executable,
            str(ROOT / "tools" / "build_extension.py"),
            "--no-wheels",
            "--output-dir",
            str(out / "dist"),
            "--staging",
            str(out / "stage"),
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    zips = sorted((out / "dist").glob("*.zip"))
    assert len(zips) == 1, zips
    return zips[0]


@pytest.fixture
def installed_extension(tmp_path, extension_zip):
    """Return ``run(code, zip_path=None)``: runs ``code`` in a fresh bpy process with the extension enabled.

    The code runs after ``bpy.ops.extensions.package_install_files`` installed ``zip_path`` (by default
    ``extension_zip``) into a fresh
    ``BLENDER_USER_RESOURCES`` (repository ``user_default``) and enabled it; the repository root is not on
    ``sys.path``, the working directory is the temporary folder, and the name ``MODULE`` holds the extension's
    package name (``bl_ext.user_default.polyprims``). ``before`` runs after ``import bpy``, before the install.
    """

    def run(code: str, *, zip_path: Path | None = None, before: str = "", **kwargs) -> subprocess.CompletedProcess:
        prelude = f"""
        import sys, os
        ROOT = {str(ROOT)!r}
        sys.path[:] = [p for p in sys.path if os.path.realpath(p or os.getcwd()) != os.path.realpath(ROOT)]
        import bpy
        MODULE = "bl_ext.user_default.polyprims"
        """
        install = f"""
        result = bpy.ops.extensions.package_install_files(
            filepath={str(zip_path or extension_zip)!r}, repo="user_default", enable_on_install=True)
        assert result == {{"FINISHED"}}, result
        assert MODULE in bpy.context.preferences.addons, sorted(bpy.context.preferences.addons.keys())
        mod = sys.modules[MODULE]
        assert not os.path.realpath(mod.__file__).startswith(os.path.realpath(ROOT) + os.sep), mod.__file__
        """
        body = textwrap.dedent(prelude) + textwrap.dedent(before) + textwrap.dedent(install) + textwrap.dedent(code)
        return run_python(body, env={"BLENDER_USER_RESOURCES": tmp_path / "blender_user"}, cwd=tmp_path, **kwargs)

    (tmp_path / "blender_user").mkdir()
    return run


def needs_povray():
    """Return a skip marker for tests that run the real POV-Ray."""
    return pytest.mark.skipif(
        shutil.which("povray") is None,
        reason="povray is not installed (apt-get install povray); POV-Ray oracle tests skipped",
    )
