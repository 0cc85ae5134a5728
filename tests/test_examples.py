"""The bundled example scenes: they load, mean the same to polyprims as to POV-Ray, and mesh.

``examples/showcase.pov`` is the input of ``make demo``; these tests keep it valid for both readers.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import ROOT
from povray_oracle import POVRAY_SKIP_REASON, povray_available, povray_inside, povray_render

import polyprims

EXAMPLES = sorted((ROOT / "examples").glob("*.pov"))
SHOWCASE = ROOT / "examples" / "showcase.pov"
needs_povray = pytest.mark.skipif(not povray_available(), reason=POVRAY_SKIP_REASON)


def _top_level_object_statements(path):
    # The showcase writes each top-level object on one line starting with `object {`.
    return [line.strip() for line in path.read_text().splitlines() if line.startswith("object {")]


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_loads_with_only_the_expected_warnings(path):
    scene = polyprims.load(path)
    assert scene.objects
    for warning in scene.warnings:
        # Only the scene furniture is skipped (lights, background, global settings; the camera but its location).
        assert re.search(r"skipped (light_source|background|global_settings)|camera: only its location", warning), (
            warning
        )


def test_showcase_has_every_form_a_difference_and_an_intersection():
    scene = polyprims.load(SHOWCASE)
    assert sorted(scene.declared) == ["DrilledBall", "Floor", "Heart", "SaddleBall", "Tanglecube", "Torus"]
    assert len(scene.objects) == 6
    kinds = {leaf.kind for shape in scene.objects for leaf in shape.leaves()}
    assert {"quartic", "poly", "cubic", "quadric", "polynomial", "plane"} <= kinds
    ops = {shape.op for shape in scene.objects if isinstance(shape, polyprims.CSG)}
    assert {"difference", "intersection"} <= ops
    assert all(shape.pigment is not None for shape in scene.objects)
    assert all(shape.finite_bounds() is not None for shape in scene.objects)


@needs_povray
def test_showcase_inside_agrees_with_povray():
    scene = polyprims.load(SHOWCASE)
    statements = _top_level_object_statements(SHOWCASE)
    assert len(statements) == len(scene.objects)
    rng = np.random.default_rng(8)
    points, owners = [], []
    for k, shape in enumerate(scene.objects):
        lo, hi = (np.asarray(b, dtype=np.float64) for b in shape.finite_bounds())
        pad = 0.1 * (hi - lo)
        points.append(rng.uniform(lo - pad, hi + pad, size=(400, 3)))
        owners.append(k)
    pts = np.concatenate(points)
    theirs = povray_inside(statements, pts, include_path=[str(ROOT / "examples")], prelude='#include "showcase.pov"')
    for k, shape in enumerate(scene.objects):
        ours = shape.inside(pts)
        mismatch = np.flatnonzero(ours != theirs[k])
        # Random points land in POV-Ray's f < 1e-4 band around the surface with negligible probability.
        assert len(mismatch) <= 2, (statements[k], pts[mismatch[:5]])
        assert 0 < ours.sum() < len(pts)


@needs_povray
def test_povray_renders_the_showcase():
    image = povray_render(SHOWCASE.read_text(), width=32, height=18, include_path=[str(ROOT / "examples")])
    assert image.shape == (18, 32, 3)
    assert image.std() > 10, "the render is flat: the scene shows nothing"


@pytest.mark.parametrize("index", range(6))
def test_showcase_objects_mesh_closed_or_clipped(index):
    scene = polyprims.load(SHOWCASE)
    shape = scene.objects[index]
    m = polyprims.mesh(shape, resolution=40)
    assert len(m.faces) > 100
    clipped = any(leaf.clipped_by for leaf in shape.leaves()) or bool(shape.clipped_by)
    assert clipped or m.is_closed()
