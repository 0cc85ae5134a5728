"""Every scene of POV-Ray's sample distribution that POV-Ray 3.7 parses loads (issue 15).

POV-Ray's own verdicts were recorded once (``tests/povray_corpus.py``, ``tests/data/pov_corpus/``);
the corpus tests (marker ``corpus``: ``pytest -m corpus``, minutes on two cores) load every scene it
parses and compare ``inside()`` with POV-Ray's on the declared poly-family objects of the scenes that
load since issue 15. The checks on the recorded file itself are quick and always run.
"""

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

import polyprims
from polyprims.pov.directives import DEFAULT_INCLUDE_DIRS
from polyprims.shapes import Shape

from povray_corpus import SCENES, read_verdicts, scene_files
from povray_oracle import POVRAY_SKIP_REASON, points_near, povray_inside

VERDICTS = read_verdicts()
PARSED = sorted(name for name, ok in VERDICTS.items() if ok)
needs_scenes = pytest.mark.skipif(
    not scene_files(), reason="POV-Ray's sample scenes (Debian povray-examples) are not installed"
)
needs_povray = pytest.mark.skipif(shutil.which("povray") is None, reason=POVRAY_SKIP_REASON)

# Scenes that load since issue 15 (before it: 314 of the 377 POV-Ray parses) and declare objects of their own
# (not from the standard include files) that polyprims models in full; their inside() is compared with POV-Ray's.
NEWLY_LOADING = [
    "advanced/abyss.pov",
    "advanced/desk/desk.pov",
    "advanced/diffuse_back.pov",
    "advanced/grenadine/grenadine.pov",
    "advanced/whiltile.pov",
    "advanced/woodbox.pov",
    "animations/splinefollow/splinefollow.pov",
    "incdemo/glasses/glass.pov",
    "incdemo/screen.pov",
    "interior/iortest.pov",
    "interior/magglass.pov",
    "language/bounding.pov",
    "language/trace.pov",
    "language/tracevines.pov",
    "lights/phot_met_glass.pov",
]


@needs_scenes
def test_verdicts_cover_the_installed_distribution():
    assert VERDICTS, "no recorded POV-Ray verdicts: run tests/povray_corpus.py"
    assert set(VERDICTS) == set(scene_files())
    assert len(PARSED) == 377  # POV-Ray 3.7.0.10 parses 377 of the 396 scenes


@pytest.mark.corpus
@needs_scenes
@pytest.mark.parametrize("scene", PARSED)
def test_scene_povray_parses_loads(scene):
    loaded = polyprims.load(SCENES / scene)  # any PovSyntaxError fails the test
    assert all(isinstance(o, Shape) for o in loaded.objects)
    assert all(w.count(":") >= 3 for w in loaded.warnings)  # every warning names file:line:col


def _declared_poly_objects(scene):
    """Return the declared objects of a loaded scene POV-Ray can be asked about by name (fully modelled)."""
    standard = os.path.normpath(DEFAULT_INCLUDE_DIRS[0])
    return {
        name: shape
        for name, shape in scene.declared.items()
        if shape.leaves()
        and getattr(shape, "pov_unknown", None) is None
        and not os.path.normpath(scene.declared_in.get(name, "")).startswith(standard)
    }


@pytest.mark.corpus
@needs_povray
@needs_scenes
@pytest.mark.parametrize("scene", NEWLY_LOADING)
def test_newly_loading_scene_objects_match_povray(scene):
    from test_pov_conformance import near_surface

    path = SCENES / scene
    loaded = polyprims.load(path)
    objects = _declared_poly_objects(loaded)
    assert objects, f"{scene}: no declared poly-family object to compare"
    rng = np.random.default_rng(len(scene))
    chunks = [rng.uniform(-5, 5, (400, 3))]
    chunks += [points_near(shape, rng, 200) for shape in objects.values()]
    pts = np.vstack(chunks)
    theirs = povray_inside(
        [f"object {{ {name} }}" for name in objects],
        pts,
        include_path=[str(path.parent)],
        prelude=f'#include "{os.path.basename(path)}"\n',
    )
    for (name, shape), ref in zip(objects.items(), theirs, strict=True):
        keep = ~near_surface(shape, pts)
        bad = np.flatnonzero((shape.inside(pts) != ref) & keep)
        assert bad.size == 0, f"{scene} {name}: {bad.size} disagreements, first at {pts[bad[0]]}"


def test_newly_loading_list_is_recorded():
    assert all(Path(s).suffix == ".pov" for s in NEWLY_LOADING) and len(set(NEWLY_LOADING)) == len(NEWLY_LOADING)
