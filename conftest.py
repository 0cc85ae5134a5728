"""Repository-level pytest hook: the root folder is the Blender add-on package, not a test package.

The root ``__init__.py`` is the extension's entry point (``from . import operators``, which imports bpy).
Left alone, pytest would treat the root as a test package and import that file before every test: under
the folder's own name (``main``), pulling bpy into every core test, or as a bare ``__init__`` module, where
the relative import fails, when the clone's folder name is not a Python identifier. Collecting the root as
a plain directory avoids both. (Excluded from the extension zip by blender_manifest.toml.)
"""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent


class _RootIsAPlainDirectory:
    # Registered as a global plugin: a conftest's own hooks are not consulted for its own folder.
    @pytest.hookimpl(tryfirst=True)
    def pytest_collect_directory(self, path, parent):
        if Path(path).resolve() == ROOT:
            return pytest.Dir.from_parent(parent, path=Path(path))
        return None


def pytest_configure(config):
    """Register the plugin that collects the root folder as a plain directory."""
    config.pluginmanager.register(_RootIsAPlainDirectory(), "polyprims-root-is-a-plain-directory")
