"""POV-Ray's sample scenes load; our inside() agrees with real POV-Ray's; dumps round-trips and POV-Ray reads it.

POV-Ray runs are batched: one run per scene file for all of its objects and points.
"""

import glob
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

import polyprims
from polyprims.shapes import CSG, Poly

from povray_oracle import POVRAY_SKIP_REASON, points_near, povray_inside, povray_render

needs_povray = pytest.mark.skipif(shutil.which("povray") is None, reason=POVRAY_SKIP_REASON)

DATA = Path(__file__).parent / "data" / "pov"
OWN_SCENES = ["transforms", "csg", "macros_loops", "primitives"]
SAMPLES = Path("/usr/share/doc/povray/examples")
POV_INCLUDE = Path("/usr/share/povray-3.7/include")
SHAPESQ = [
    "Bicorn",
    "Crossed_Trough",
    "Cubic_Cylinder",
    "Cubic_Saddle_1",
    "Devils_Curve",
    "Folium",
    "Glob_5",
    "Twin_Glob",
    "Helix",
    "Helix_1",
    "Hyperbolic_Torus_40_12",
    "Lemniscate",
    "Quartic_Loop_1",
    "Monkey_Saddle",
    "Parabolic_Torus_40_12",
    "Piriform",
    "Quartic_Paraboloid",
    "Quartic_Cylinder",
    "Steiner_Surface",
    "Torus_40_12",
    "Witch_Hat",
    "Sinsurf",
]
SHAPESQ_PRELUDE = '#include "shapes.inc"\n#include "shapesq.inc"\n'
needs_includes = pytest.mark.skipif(
    not (POV_INCLUDE / "shapesq.inc").exists(),
    reason="POV-Ray's include files (shapes.inc, shapesq.inc) are not installed",
)


def sample_files():
    files = sorted(glob.glob(str(SAMPLES / "objects" / "quartic" / "*.pov")))
    files += [str(SAMPLES / p) for p in ("objects/primitiv.pov", "advanced/pawns.pov", "portfolio/allobjects.pov")]
    return [f for f in files if os.path.exists(f)]


def all_leaves(shape):
    """Every Poly under ``shape``, clipping shapes included."""
    found = [shape] if isinstance(shape, Poly) else [leaf for c in shape.children for leaf in all_leaves(c)]
    return found + [leaf for c in shape.clipped_by for leaf in all_leaves(c)]


def near_surface(shape, points, eps=2e-3):
    """Points within a thin band of any leaf surface: |f| < eps or |f|/|grad f| < eps (object space)."""
    band = np.zeros(len(points), dtype=bool)
    for leaf in all_leaves(shape):
        q = leaf.to_object(points)
        p = leaf.polynomial
        if p.degree <= 1:  # a plane: f is linear, its gradient constant
            c = p.coeffs
            normal = np.array([c[1, 0, 0], c[0, 1, 0], c[0, 0, 1]]) if p.order >= 1 else np.zeros(3)
            f = np.abs(q @ normal + c[0, 0, 0])
            g = np.linalg.norm(normal)
        else:
            f = np.abs(p.evaluate(q))
            g = np.linalg.norm(p.gradient(q), axis=1)
        band |= (f < eps) | (f < eps * g)
    return band


def compare_with_povray(shapes, sdl_objects, points, **oracle):
    """Assert full agreement with POV-Ray's inside() away from the band; return per-shape checked counts."""
    theirs = povray_inside(sdl_objects, points, **oracle)
    checked = []
    for shape, ref, label in zip(shapes, theirs, sdl_objects, strict=False):
        keep = ~near_surface(shape, points)
        ours = shape.inside(points)
        bad = np.flatnonzero((ours != ref) & keep)
        assert bad.size == 0, f"{label}: {bad.size} disagreements, first at {points[bad[0]]}"
        checked.append(int(keep.sum()))
    return checked


# -- loading the sample distribution ------------------------------------------------------------------


@pytest.mark.skipif(not sample_files(), reason="POV-Ray's sample scenes (Debian povray-examples) are not installed")
@pytest.mark.parametrize("path", sample_files(), ids=os.path.basename)
def test_sample_scene_loads(path):
    scene = polyprims.load(path)
    if "quartic" in path or "pawns" in path or "primitiv" in path:
        assert scene.objects, "a poly-family sample scene must give objects"
        assert all(isinstance(leaf, Poly) for o in scene.objects for leaf in o.leaves())
    assert any("skipped" in w for w in scene.warnings)  # camera, lights... each named with its location
    assert all(w.count(":") >= 3 for w in scene.warnings)


@pytest.mark.skipif(not (SAMPLES / "portfolio/allobjects.pov").exists(), reason="allobjects.pov is not installed")
def test_allobjects_every_frame_loads():
    # allobjects.pov draws one object type per animation frame; frame_number picks it
    kinds = {}
    for frame in range(1, 28):
        scene = polyprims.load(SAMPLES / "portfolio/allobjects.pov", constants={"frame_number": frame})
        kinds[frame] = sorted({leaf.kind for o in scene.objects for leaf in o.leaves()})
    assert kinds[5] == ["cubic"] and kinds[16] == ["poly"] and kinds[18] == ["quadric"] and kinds[19] == ["quartic"]
    assert kinds[14] == ["plane"] and "quadric" in kinds[21]  # frame 21: spheres


@needs_includes
def test_all_22_shapesq_shapes_load():
    base = set(polyprims.loads('#include "shapes.inc"').declared)
    scene = polyprims.loads(SHAPESQ_PRELUDE)
    names = [n for n in scene.declared if n not in base]
    assert names == SHAPESQ
    assert all(scene.declared[n].name == n for n in names)


# -- agreement with POV-Ray's inside() ---------------------------------------------------------------


def top_level_object_texts(path):
    """Source text of each top-level object statement of a scene file (found with our own tokenizer)."""
    from polyprims.pov.lexer import tokenize
    from polyprims.pov.objects import MODELLED_OBJECTS, SKIPPED_OBJECTS

    text = Path(path).read_text(encoding="utf-8", errors="replace")
    starts = np.concatenate(
        [[0], np.flatnonzero(np.frombuffer(text.encode("utf-32-le"), dtype=np.uint32) == ord("\n")) + 1]
    )
    offset = lambda tok: int(starts[tok.line - 1]) + tok.col - 1  # noqa: E731
    toks = tokenize(text, str(path))
    spans, depth, i = [], 0, 0
    while i < len(toks):
        t = toks[i]
        if t.is_sym("{"):
            depth += 1
        elif t.is_sym("}"):
            depth -= 1
        elif (
            depth == 0
            and t.kind == "identifier"
            and t.value in MODELLED_OBJECTS | SKIPPED_OBJECTS
            and i + 1 < len(toks)
            and toks[i + 1].is_sym("{")
            and not (i and toks[i - 1].is_sym("="))
        ):
            level, j = 0, i + 1
            while True:
                level += toks[j].is_sym("{") - toks[j].is_sym("}")
                if level == 0:
                    break
                j += 1
            if t.value not in SKIPPED_OBJECTS:
                spans.append(text[offset(t) : offset(toks[j]) + 1])
            i = j
        i += 1
    return spans


SCENE_SAMPLES = [f for f in sample_files() if "allobjects" not in f]


@needs_povray
@pytest.mark.skipif(not SCENE_SAMPLES, reason="POV-Ray's sample scenes (Debian povray-examples) are not installed")
def test_sample_scene_objects_match_povray():
    # every top-level object of every sample scene, in one POV-Ray run: each scene is included in turn and
    # its objects are declared right after it
    rng = np.random.default_rng(7)
    shapes, texts, preludes, labels, chunks = [], [], [], [], [rng.uniform(-6, 6, (600, 3))]
    for path in SCENE_SAMPLES:
        scene = polyprims.load(path)
        found = top_level_object_texts(path)
        assert len(found) == len(scene.objects), f"{path}: every top-level object statement gives one shape"
        for k, (shape, text) in enumerate(zip(scene.objects, found, strict=False)):
            shapes.append(shape)
            texts.append(text)
            preludes.append(f'#include "{path}"\n' if k == 0 else "")
            labels.append(f"{os.path.basename(path)} object {k}")
            chunks.append(points_near(shape, rng, 150))
    pts = np.vstack(chunks)
    theirs = povray_inside(
        texts, pts, include_path=sorted({str(Path(p).parent) for p in SCENE_SAMPLES}), object_preludes=preludes
    )
    for shape, ref, label in zip(shapes, theirs, labels, strict=False):
        keep = ~near_surface(shape, pts)
        bad = np.flatnonzero((shape.inside(pts) != ref) & keep)
        assert bad.size == 0, f"{label}: {bad.size} disagreements, first at {pts[bad[0]]}"
        assert keep.mean() > 0.5, label
    assert len(shapes) >= 25


@needs_povray
@needs_includes
def test_shapesq_inside_matches_povray():
    scene = polyprims.loads(SHAPESQ_PRELUDE)
    rng = np.random.default_rng(20)
    pts = np.vstack([rng.uniform(-3, 3, (2500, 3)), rng.normal(0, 0.7, (1500, 3))])
    shapes = [scene.declared[n] for n in SHAPESQ]
    checked = compare_with_povray(shapes, [f"object {{ {n} }}" for n in SHAPESQ], pts, prelude=SHAPESQ_PRELUDE)
    assert min(checked) > 3500  # the band removes few points


@needs_povray
@pytest.mark.parametrize("name", OWN_SCENES)
def test_own_scenes_inside_matches_povray(name):
    scene = polyprims.load(DATA / f"{name}.pov")
    names = list(scene.declared)
    assert len(names) >= 6
    rng = np.random.default_rng(len(name))
    pts = np.vstack([rng.uniform(-2.5, 2.5, (2500, 3)), rng.normal(0, 0.8, (1500, 3))])
    shapes = [scene.declared[n] for n in names]
    checked = compare_with_povray(
        shapes, [f"object {{ {n} }}" for n in names], pts, include_path=[DATA], prelude=f'#include "{name}.pov"\n'
    )
    assert min(checked) > 3000


# -- dumps ------------------------------------------------------------------------------------------------


def assert_same_tree(a, b):
    assert type(a) is type(b)
    assert a.inverse == b.inverse and a.pigment == b.pigment
    np.testing.assert_array_equal(a.transform, b.transform)
    assert len(a.clipped_by) == len(b.clipped_by)
    for ca, cb in zip(a.clipped_by, b.clipped_by, strict=False):
        assert_same_tree(ca, cb)
    if a.bounded_by is not None:
        assert_same_tree(a.bounded_by, b.bounded_by)
    if isinstance(a, Poly):
        assert (a.kind, a.order, a.sturm) == (b.kind, b.order, b.sturm)
        if a.kind == "plane":  # planes are stored normalised; normalising again may move the last bit
            np.testing.assert_allclose(a.polynomial.coeffs, b.polynomial.coeffs, rtol=0, atol=4e-16)
        else:
            np.testing.assert_array_equal(a.polynomial.coeffs, b.polynomial.coeffs)
    else:
        assert isinstance(a, CSG) and a.op == b.op and len(a.children) == len(b.children)
        for ca, cb in zip(a.children, b.children, strict=False):
            assert_same_tree(ca, cb)


def _scenes_for_dumps():
    scenes = {name: polyprims.load(DATA / f"{name}.pov") for name in OWN_SCENES}
    if (POV_INCLUDE / "shapesq.inc").exists():
        scenes["shapesq"] = polyprims.loads(SHAPESQ_PRELUDE)
    return scenes


def test_dumps_round_trips_exactly():
    for label, scene in _scenes_for_dumps().items():
        text = polyprims.dumps(scene)
        again = polyprims.loads(text, filename=f"{label}-dumped.pov")
        assert list(again.declared) == list(scene.declared), label
        for name in scene.declared:
            assert_same_tree(scene.declared[name], again.declared[name])
        assert len(again.objects) == len(scene.objects)
        for a, b in zip(scene.objects, again.objects, strict=False):
            assert_same_tree(a, b)
        assert polyprims.dumps(again) == text  # a fixed point


@needs_povray
def test_povray_reads_dumps_with_the_same_inside():
    scene = polyprims.load(DATA / "csg.pov")
    names = list(scene.declared)
    dumped = [polyprims.dumps(scene.declared[n]).split("\n", 3)[3] for n in names]
    rng = np.random.default_rng(5)
    pts = rng.uniform(-2.5, 2.5, (3000, 3))
    originals = povray_inside(
        [f"object {{ {n} }}" for n in names], pts, include_path=[DATA], prelude='#include "csg.pov"\n'
    )
    again = povray_inside(dumped, pts)
    for n, a, b in zip(names, originals, again, strict=False):
        keep = ~near_surface(scene.declared[n], pts)
        assert np.array_equal(a[keep], b[keep]), n


@needs_povray
@pytest.mark.parametrize(
    "name, include, scale", [("Torus_40_12", SHAPESQ_PRELUDE, 0.05), ("Diff_Many", '#include "csg.pov"\n', 1.0)]
)
def test_povray_renders_dumps_like_the_original(name, include, scale):
    if "shapesq" in include and not (POV_INCLUDE / "shapesq.inc").exists():
        pytest.skip("shapesq.inc is not installed")
    scene = polyprims.loads(include, include_path=[DATA])
    dumped = polyprims.dumps(scene.declared[name]).split("\n", 3)[3]
    stage = (
        "camera { location <0, 3, -6> look_at 0 angle 50 }\n"
        "light_source { <5, 10, -10> rgb 1 }\nbackground { rgb <0, 0, 0.3> }\n"
    )
    mods = f"scale {scale} rotate <20, 30, 0> pigment {{ rgb 1 }}"
    original = povray_render(
        f"#version 3.7;\n{include}{stage}object {{ {name} {mods} }}\n", 48, 36, include_path=[DATA]
    )
    copy = povray_render(f"#version 3.7;\n{stage}object {{ {dumped} {mods} }}\n", 48, 36)
    assert original.std() > 5, "the object must be visible"
    same = np.all(original == copy, axis=2).mean()
    assert same > 0.99 and np.abs(original.astype(int) - copy).mean() < 1.0


def _coefficient_list(rng, count, constant):
    values = np.where(rng.random(count) < 0.3, rng.uniform(-1, 1, count), 0.0)
    values[-1] = constant
    return "<" + ", ".join(f"{c:.3f}" for c in values) + ">"


def random_object_sdl(rng, depth=0):
    """SDL text of a random object: a primitive or CSG, random transforms in random order, random inverse."""

    def vec(scale=1.0, lo=None):
        v = rng.uniform(-scale, scale, 3) if lo is None else rng.uniform(lo, scale, 3)
        return "<" + ", ".join(f"{c:.4f}" for c in v) + ">"

    if depth < 2 and rng.random() < 0.4:
        op = rng.choice(["union", "intersection", "difference", "merge"])
        body = " ".join(random_object_sdl(rng, depth + 1) for _ in range(rng.integers(2, 4)))
    else:
        kind = rng.choice(["sphere", "box", "torus", "cylinder", "cone", "quadric", "plane", "quartic", "poly3"])
        op = {"poly3": "cubic"}.get(kind, kind)
        r = rng.uniform(0.3, 1.0)
        body = {
            "sphere": f"{vec(0.5)}, {r:.4f}",
            "box": f"{vec(1.0, 0.2)}, {vec(-0.2, -1.0)}",
            "torus": f"{r:.4f}, {r * rng.uniform(0.1, 0.6):.4f}",
            "cylinder": f"{vec(1)}, {vec(1)}, {r * 0.6:.4f}" + (" open" if rng.random() < 0.3 else ""),
            "cone": f"{vec(1)}, {r * 0.7:.4f}, {vec(1)}, {r * 0.2:.4f}",
            "quadric": f"{vec(1)}, {vec(0.5)}, {vec(0.3)}, {-r:.4f}",
            "plane": f"{vec(1)}, {rng.uniform(-0.5, 0.5):.4f}",
            "quartic": _coefficient_list(rng, 35, -r),
            "poly3": _coefficient_list(rng, 20, -r),
        }[kind]
    mods = []
    for _ in range(rng.integers(0, 4)):
        m = rng.choice(["translate", "rotate", "scale", "matrix"])
        if m == "translate":
            mods.append(f"translate {vec(0.5)}")
        elif m == "rotate":
            mods.append(f"rotate {vec(180)}")
        elif m == "scale":
            mods.append(f"scale {vec(1.5, 0.5)}")
        else:
            a = np.eye(3) + rng.uniform(-0.3, 0.3, (3, 3))
            mods.append("matrix <" + ", ".join(f"{c:.4f}" for c in [*a.ravel(), *rng.uniform(-0.3, 0.3, 3)]) + ">")
    if rng.random() < 0.3:
        mods.append("inverse")
    if rng.random() < 0.15:
        mods.append(f"clipped_by {{ plane {{ {vec(1)}, 0.2 }} }}")
    return f"{op} {{ {body} {' '.join(mods)} }}"


@needs_povray
def test_random_objects_inside_matches_povray():
    rng = np.random.default_rng(2024)
    texts = [random_object_sdl(rng) for _ in range(60)]
    shapes = [polyprims.loads(t, filename=f"random{i}.pov").objects[0] for i, t in enumerate(texts)]
    pts = np.vstack([rng.uniform(-2, 2, (2000, 3)), rng.normal(0, 0.6, (1000, 3))])
    checked = compare_with_povray(shapes, texts, pts)
    assert np.median(checked) > 2500
