"""Build the polyprims Blender extension zips with Blender's own extension tool.

``blender_ext.py`` (shipped inside the bpy wheel as ``bl_pkg/cli/blender_ext.py``) does the packaging; this
script only prepares its input: a staging copy of the add-on whose manifest lists the bundled wheels, and the
wheels themselves, downloaded with ``pip download --only-binary=:all: --platform ... --python-version ...``
for every platform and for both Python versions that Blender uses (3.11 for Blender 4.2-5.0, 3.13 for 5.1+).
NumPy is never bundled: Blender ships its own.

Usage::

    python tools/build_extension.py                  # all four platforms, the wheels the core needs -> dist/
    python tools/build_extension.py --full           # scikit-image's whole declared closure (adds pillow, ...)
    python tools/build_extension.py --no-wheels      # one zip without wheels (tests: deps come from the venv)

The committed ``blender_manifest.toml`` stays valid without wheels; the generated copy lives in the staging
folder only.
"""

from __future__ import annotations

import argparse
import glob
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: Blender platform -> pip ``--platform`` tags, listed in full (pip does not expand them to older tags).
#: Linux: Blender 4.2+ needs glibc 2.28; macOS: the newest tags first, then older ones.
PLATFORMS = {
    "linux-x64": [f"manylinux_2_{minor}_x86_64" for minor in range(28, 16, -1)] + ["manylinux2014_x86_64"],
    "windows-x64": ["win_amd64"],
    "macos-arm64": ["macosx_12_0_arm64", "macosx_11_0_arm64"],
    "macos-x64": ["macosx_11_0_x86_64"] + [f"macosx_10_{minor}_x86_64" for minor in range(15, 8, -1)],
}

#: Python version -> the pinned requirements used as pip constraints (the versions the tests ran with).
PYTHONS = {
    "3.11": ROOT / "requirements" / "py311.txt",
    "3.13": ROOT / "requirements" / "py313.txt",
}

#: Import name -> distribution, for every third-party module the add-on may import. The default build
#: bundles exactly the distributions that ``polyprims/`` and ``operators/`` import (found by reading their
#: import statements, function-level ones included), plus the helpers those need at run time. An import
#: missing from this table stops the build with a message, so nothing is left out silently.
IMPORT_TO_DIST = {
    "skimage": "scikit-image",
    "manifold3d": "manifold3d",
    "scipy": "scipy",
    "flint": "python-flint",
    "networkx": "networkx",
    "PIL": "pillow",
    "imageio": "imageio",
    "tifffile": "tifffile",
    "lazy_loader": "lazy-loader",
    "packaging": "packaging",
}
RUNTIME_HELPERS = {"scikit-image": ["lazy-loader", "packaging"]}

#: Provided by Blender itself (its bundled Python has NumPy).
BLENDER_PROVIDED = {
    "bpy",
    "bmesh",
    "mathutils",
    "bpy_extras",
    "addon_utils",
    "gpu",
    "gpu_extras",
    "bl_math",
    "bl_ui",
    "bl_operators",
    "rna_prop_ui",
    "idprop",
    "aud",
    "freestyle",
    "numpy",
}

#: Never bundled: Blender ships NumPy (and a second copy would shadow it).
NEVER = {"numpy"}

#: Top-level entries of the repository copied into the staging folder (the manifest's build excludes
#: still apply on top of this).
STAGE_ENTRIES = ["blender_manifest.toml", "__init__.py", "polyprims", "operators", "examples", "LICENSE"]


def third_party_imports(packages=("polyprims", "operators")) -> dict[str, list[str]]:
    """Top-level names of the non-stdlib, non-Blender modules imported in ``packages`` -> files importing them."""
    import ast

    found: dict[str, list[str]] = {}
    for package in packages:
        for path in sorted((ROOT / package).rglob("*.py")):
            tree = ast.parse(path.read_text(), filename=str(path))
            for node in ast.walk(tree):
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names = [node.module]
                else:
                    continue
                for name in names:
                    top = name.split(".")[0]
                    if top in sys.stdlib_module_names or top in BLENDER_PROVIDED or top in packages:
                        continue
                    found.setdefault(top, []).append(str(path.relative_to(ROOT)))
    return found


def bundled_distributions() -> list[str]:
    """Return the distributions the default build bundles: those the add-on imports, and their run-time helpers."""
    imports = third_party_imports()
    unknown = sorted(set(imports) - set(IMPORT_TO_DIST))
    if unknown:
        raise SystemExit(
            "build_extension: no distribution known for "
            + ", ".join(f"{name} (imported in {', '.join(sorted(set(imports[name])))})" for name in unknown)
            + "; add it to IMPORT_TO_DIST in tools/build_extension.py"
        )
    dists = {IMPORT_TO_DIST[name] for name in imports}
    for dist in list(dists):
        dists.update(RUNTIME_HELPERS.get(dist, ()))
    return sorted(dists)


def bundled_import_names() -> set[str]:
    """Import names of the bundled distributions (tests block the other ones)."""
    dists = set(bundled_distributions())
    return {name for name, dist in IMPORT_TO_DIST.items() if dist in dists}


def blender_ext_path() -> Path | None:
    """Path of Blender's ``blender_ext.py`` inside the installed bpy wheel, or None (bpy is not imported)."""
    spec = importlib.util.find_spec("bpy")
    if spec is None or spec.origin is None:
        return None
    hits = sorted(
        glob.glob(
            os.path.join(os.path.dirname(spec.origin), "*", "scripts", "addons_core", "bl_pkg", "cli", "blender_ext.py")
        )
    )
    return Path(hits[-1]) if hits else None


def find_blender_ext() -> Path:
    """Return :func:`blender_ext_path`, or exit with a message saying what is missing."""
    tool = blender_ext_path()
    if tool is None:
        spec = importlib.util.find_spec("bpy")
        if spec is None or spec.origin is None:
            raise SystemExit("build_extension: the bpy module is not installed in this Python (run `make venv`)")
        raise SystemExit(f"build_extension: no bl_pkg/cli/blender_ext.py below {os.path.dirname(spec.origin)}")
    return tool


def _normalise(name: str) -> str:
    return re.sub(r"[-_.]+", "_", name).lower()


def _dist_name(wheel: str) -> str:
    return _normalise(os.path.basename(wheel).split("-")[0])


def _pins(requirements: Path) -> dict[str, str]:
    pins = {}
    for line in requirements.read_text().splitlines():
        m = re.match(r"^([A-Za-z0-9_.\-]+)==(\S+)", line.strip())
        if m:
            pins[_normalise(m.group(1))] = m.group(2)
    return pins


def download_wheels(platform: str, python: str, *, cache: Path, minimal: bool) -> list[Path]:
    """Download (or reuse from ``cache``) the wheels for one Blender platform and one Python version.

    Returns the wheel paths, NumPy excluded. With ``minimal`` only ``bundled_distributions()`` are fetched
    (``--no-deps``), pinned to the versions in the requirements file for ``python``; otherwise those and their
    whole declared dependency closure.
    """
    label = "-".join(bundled_distributions()) if minimal else "full"
    dest = cache / f"{label}-cp{python.replace('.', '')}-{platform}"
    done = dest / ".complete"
    if not done.exists():
        shutil.rmtree(dest, ignore_errors=True)
        dest.mkdir(parents=True)
        cmd = [
            sys.executable,
            "-m",
            "pip",
            "download",
            "--quiet",
            "--only-binary=:all:",
            "--dest",
            str(dest),
            "--python-version",
            python,
            "--implementation",
            "cp",
            "--abi",
            f"cp{python.replace('.', '')}",
        ]
        for tag in PLATFORMS[platform]:
            cmd += ["--platform", tag]
        if minimal:
            pins = _pins(PYTHONS[python])
            cmd += ["--no-deps"] + [
                f"{name}=={pins[_normalise(name)]}" if _normalise(name) in pins else name
                for name in bundled_distributions()
            ]
        else:
            cmd += ["--constraint", str(PYTHONS[python])] + bundled_distributions()
        print(f"build_extension: pip download for {platform}, Python {python}", flush=True)
        subprocess.run(cmd, check=True)
        done.write_text("ok\n")
    return sorted(p for p in dest.glob("*.whl") if _dist_name(p.name) not in NEVER)


def deduplicate_pure(wheels: list[Path]) -> list[Path]:
    """Keep one copy of each wheel file, and of each pure-Python wheel only the newest version.

    abi3 wheels serve both Pythons; of a ``py3-none-any`` wheel Blender would pick the newest anyway.
    """
    pure: dict[str, Path] = {}
    out = []
    by_name = {w.name: w for w in wheels}
    for w in by_name.values():
        if w.name.endswith("-none-any.whl"):
            key = _dist_name(w.name)
            old = pure.get(key)
            if old is None or _version_key(w.name) > _version_key(old.name):
                pure[key] = w
        else:
            out.append(w)
    return sorted(out + list(pure.values()), key=lambda p: p.name)


def drop_covered_by_abi3(wheels: list[Path], *, pythons: list[str]) -> list[Path]:
    """Drop version-specific wheels of one platform that an abi3 wheel of the same release already covers.

    pip prefers a ``cp313-cp313`` wheel to a ``cp310-abi3`` one for Python 3.13, but the abi3 wheel (which it
    picks for 3.11) loads on every CPython from its tag on, so one copy serves both Blender Pythons.
    """
    oldest = min(tuple(int(p) for p in v.split(".")) for v in pythons)
    covered = set()
    for w in wheels:
        parts = w.name[:-4].split("-")
        if len(parts) >= 5 and parts[-2] == "abi3" and re.fullmatch(r"cp3\d+", parts[-3]):
            if (3, int(parts[-3][3:])) <= oldest:
                covered.add((_dist_name(w.name), parts[1]))

    def keep(w: Path) -> bool:
        abi = w.name[:-4].split("-")[-2]
        return abi in ("abi3", "none") or (_dist_name(w.name), w.name.split("-")[1]) not in covered

    return [w for w in wheels if keep(w)]


def _version_key(filename: str) -> tuple:
    parts = re.findall(r"\d+|[A-Za-z]+", filename.split("-")[1])
    return tuple((0, int(p)) if p.isdigit() else (-1, p) for p in parts)


def write_manifest(source: Path, dest: Path, wheels: list[str]) -> None:
    """Copy the manifest, adding ``wheels = [...]`` before the first table so that it stays top-level TOML."""
    lines = source.read_text().splitlines()
    if not wheels:
        dest.write_text("\n".join(lines) + "\n")
        return
    first_table = next(i for i, line in enumerate(lines) if line.startswith("["))
    block = ["# Generated by tools/build_extension.py.", "wheels = ["] + [f'    "{w}",' for w in wheels] + ["]", ""]
    dest.write_text("\n".join(lines[:first_table] + block + lines[first_table:]) + "\n")


def stage(staging: Path, wheels: list[Path]) -> None:
    """Fill ``staging`` with the add-on's files, the wheels in ``wheels/`` and the manifest listing them."""
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".*")
    for entry in STAGE_ENTRIES:
        src = ROOT / entry
        if src.is_dir():
            shutil.copytree(src, staging / entry, ignore=ignore)
        elif src.exists() and entry != "blender_manifest.toml":
            shutil.copy2(src, staging / entry)
    if wheels:
        (staging / "wheels").mkdir()
        for w in wheels:
            shutil.copy2(w, staging / "wheels" / w.name)
    write_manifest(
        ROOT / "blender_manifest.toml", staging / "blender_manifest.toml", [f"./wheels/{w.name}" for w in wheels]
    )


def build(
    *,
    output_dir: Path,
    platforms: list[str],
    pythons: list[str],
    wheels: bool,
    minimal: bool,
    cache: Path,
    staging: Path,
) -> list[Path]:
    """Build the zips and return their paths; prints what each stage cost and the zip sizes."""
    tool = find_blender_ext()
    t0 = time.perf_counter()
    all_wheels: list[Path] = []
    if wheels:
        for platform in platforms:
            per_platform: list[Path] = []
            for python in pythons:
                per_platform += download_wheels(platform, python, cache=cache, minimal=minimal)
            all_wheels += drop_covered_by_abi3(per_platform, pythons=pythons)
        all_wheels = deduplicate_pure(all_wheels)
    t1 = time.perf_counter()
    stage(staging, all_wheels)
    output_dir.mkdir(parents=True, exist_ok=True)
    before = set(output_dir.glob("*.zip"))
    cmd = [sys.executable, str(tool), "build", "--source-dir", str(staging), "--output-dir", str(output_dir)]
    if wheels:
        cmd.append("--split-platforms")
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL if not wheels else None)
    t2 = time.perf_counter()
    zips = sorted(set(output_dir.glob("*.zip")) - before) or sorted(output_dir.glob("*.zip"))
    if wheels:
        # blender_ext builds every platform of the manifest; drop the ones not asked for.
        keep = [z for z in zips if any(z.name.endswith(f"-{p.replace('-', '_')}.zip") for p in platforms)]
        for z in set(zips) - set(keep):
            z.unlink()
        zips = keep
    subprocess.run([sys.executable, str(tool), "validate", str(zips[0])], check=True, stdout=subprocess.DEVNULL)
    print(
        f"build_extension: wheels {t1 - t0:.1f} s, staging + build {t2 - t1:.1f} s "
        f"({len(all_wheels)} wheels, {'the set the core needs' if minimal else 'full closure'})"
    )
    for z in zips:
        with zipfile.ZipFile(z) as zf:
            bundled = [n for n in zf.namelist() if n.endswith(".whl")]
        print(f"  {z}  {z.stat().st_size / 2**20:.1f} MiB, {len(bundled)} wheels")
    return zips


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--output-dir", type=Path, default=ROOT / "dist")
    parser.add_argument("--platforms", nargs="+", choices=sorted(PLATFORMS), default=list(PLATFORMS))
    parser.add_argument("--python-versions", nargs="+", choices=sorted(PYTHONS), default=list(PYTHONS))
    parser.add_argument("--no-wheels", action="store_true", help="one zip without bundled wheels")
    parser.add_argument(
        "--full",
        action="store_true",
        help="bundle scikit-image's whole declared dependency closure (scipy, pillow, ...)",
    )
    parser.add_argument("--cache", type=Path, default=ROOT / "build" / "wheels", help="wheel download cache")
    parser.add_argument("--staging", type=Path, default=None, help="staging folder (default: a build/ subfolder)")
    args = parser.parse_args(argv)
    staging = args.staging or ROOT / "build" / ("stage-nowheels" if args.no_wheels else "stage")
    build(
        output_dir=args.output_dir,
        platforms=args.platforms,
        pythons=args.python_versions,
        wheels=not args.no_wheels,
        minimal=not args.full,
        cache=args.cache,
        staging=staging,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
