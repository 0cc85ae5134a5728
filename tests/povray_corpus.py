"""POV-Ray's sample distribution as a corpus: which scenes real POV-Ray parses, recorded once.

The verdicts live in ``tests/data/pov_corpus/povray-<version>.txt`` (one ``path<TAB>parses|fails``
line per scene, the path relative to the scenes folder), made by running this file::

    .venv/bin/python tests/povray_corpus.py            # writes the file for the installed POV-Ray

Each scene is run headless at 1x1 pixel with quality 0 (``povray +W1 +H1 -D -F +Q0 -GA``) in a fresh
temporary folder, with the scene's own folder on the library path (``+L``), as a user would render it
from there; a scene "parses" when POV-Ray exits with status 0 (a 1x1 render takes a fraction of a
second after the parse). Scenes that need files the distribution lacks (a TrueType font, an image)
and the animation frames that fail at frame 0 are recorded as failing.
"""

import os
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

__all__ = ["SCENES", "VERDICTS", "scene_files", "read_verdicts", "povray_version"]

SCENES = next(
    (Path(p) for p in ("/usr/share/povray-3.7/scenes", "/usr/share/doc/povray/examples") if Path(p).is_dir()),
    Path("/usr/share/povray-3.7/scenes"),
)
VERDICTS = Path(__file__).parent / "data" / "pov_corpus"


def scene_files():
    """Every ``.pov`` file of the installed distribution, as paths relative to :data:`SCENES`, sorted."""
    if not SCENES.is_dir():
        return []
    root = SCENES.resolve()
    return sorted(str(p.relative_to(root)) for p in root.rglob("*.pov"))


def read_verdicts(version="3.7.0.10"):
    """``{relative path: True if POV-Ray parses it}`` from the recorded file (empty if there is none)."""
    path = VERDICTS / f"povray-{version}.txt"
    if not path.exists():
        return {}
    verdicts = {}
    for line in path.read_text().splitlines():
        if line and not line.startswith("#"):
            name, verdict = line.split("\t")
            verdicts[name] = verdict == "parses"
    return verdicts


def povray_version():
    """Return the installed POV-Ray's version, e.g. ``"3.7.0.10"`` (None without POV-Ray)."""
    if shutil.which("povray") is None:
        return None
    proc = subprocess.run(["povray", "--version"], capture_output=True, text=True)
    out = proc.stdout + proc.stderr
    first = next((line for line in out.splitlines() if line.startswith("POV-Ray")), "")
    return first.split()[1].replace(".unofficial", "") if first else None


def _parses(relative):
    scene = SCENES / relative
    with tempfile.TemporaryDirectory(prefix="polyprims-corpus-") as tmp:
        cmd = ["povray", f"+I{scene}", f"+L{scene.parent}", "+W1", "+H1", "-D", "-F", "+Q0", "-GA"]
        try:
            return subprocess.run(cmd, cwd=tmp, capture_output=True, timeout=600).returncode == 0
        except subprocess.TimeoutExpired:
            return False


def record():
    """Run POV-Ray on every scene and write the verdicts file; returns its path."""
    version = povray_version()
    if version is None:
        raise SystemExit("povray is not installed")
    files = scene_files()
    with ThreadPoolExecutor(max(1, min(2, os.cpu_count() or 1))) as pool:
        results = list(pool.map(_parses, files))
    VERDICTS.mkdir(parents=True, exist_ok=True)
    path = VERDICTS / f"povray-{version}.txt"
    lines = [
        f"# POV-Ray {version}: which scenes of {SCENES} it parses (tests/povray_corpus.py)",
        "# povray +I<scene> +L<its folder> +W1 +H1 -D -F +Q0 -GA, run in an empty temporary folder",
        f"# {sum(results)} of {len(files)} parse",
    ]
    lines += [f"{f}\t{'parses' if ok else 'fails'}" for f, ok in zip(files, results, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path


if __name__ == "__main__":
    print(record(), file=sys.stderr)
