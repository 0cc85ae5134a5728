"""The camera's location (``Scene.camera``), as POV-Ray 3.7 places it, and the scene box it gives infinite objects.

POV-Ray cannot print its camera, so the oracle renders: a tiny glowing sphere (radius 1e-3) centred on
the location polyprims finds, against a black background. With the camera inside it every ray starts
inside the sphere and every pixel is white; a sphere moved by 0.01 is missed (the camera looks away).
"""

import io
import re
import shutil

import numpy as np
import pytest

import polyprims
from polyprims.cli import main
from polyprims.errors import PovSyntaxError
from polyprims.importplan import Plan

from povray_oracle import POVRAY_SKIP_REASON, povray_render

needs_povray = pytest.mark.skipif(shutil.which("povray") is None, reason=POVRAY_SKIP_REASON)

UNKNOWN = '#declare P = trace(height_field { png "nowhere.png" }, <0, 5, 0>, -y);\n'

CAMERAS = {
    "literal": "camera { location <0, 2, -10> look_at 0 }",
    # 3.5 and later: location first, then every transformation (wherever written); look_at moves nothing
    "transformed": "camera { translate <1, 2, 3> location <0, 2, -10> rotate <10, 20, 30> scale 2 look_at <1, 1, 1> }",
    "matrix and transforms": (
        "#declare T = transform { rotate 30*x translate 1 }\n"
        "camera { location <0, 0, -4> matrix <1, 0, 0, 0, 2, 0, 0, 0, 1, 1, 1, 1> transform { T inverse } "
        "transform T look_at <5, 5, 5> }"
    ),
    "declared": (
        "#declare C = camera { location <1, 2, 3> look_at 0 rotate 45*y }\ncamera { C translate x rotate 10*z }"
    ),
    "last wins": "camera { location <9, 9, 9> translate x }\ncamera { location <1, 2, -3> look_at 0 }",
    "macro and #if": (
        "#macro Cam(P) camera { location P look_at 0 } #end\n"
        "camera { location <9, 9, 9> }\n#if (1) Cam(<3, 1, -4>) #end"
    ),
    "other items": (
        "camera { perspective angle 40 location <2, 3, -7> right x*4/3 up y sky <0, 1, 0.1> direction z "
        "look_at 0 normal { bumps 0.2 scale 0.5 } #local A = 1; translate A*y }"
    ),
    "fisheye": "camera { fisheye angle 180 location <0, 1, -2> look_at 0 }",
    "spherical": "camera { spherical angle 360, 180 location <0, 1, -2> look_at 0 }",
    "cylinder 1": "camera { cylinder 1 location <1, 1, -2> look_at 0 rotate 20*y }",
    # before 3.5: each item where it is written, and a camera statement goes on from the one before
    "version 3.1": "#version 3.1;\ncamera { translate <1, 2, 3> location <0, 2, -10> rotate 20*y look_at 0 }",
    "version 3.1 goes on": "#version 3.1;\ncamera { location <1, 0, -5> }\ncamera { translate y look_at 0 }",
    "version 3.1 declared": (
        "#version 3.1;\n#declare C = camera { location <1, 0, -5> }\ncamera { C location <0, 0, -3> rotate 90*y }"
    ),
}


def camera(text):
    return polyprims.loads(text).camera


def _glow(sdl, at):
    """Render ``sdl`` with a glowing sphere of radius 1e-3 at ``at``: 4x3 pixels."""
    x, y, z = (float(v) for v in at)
    sphere = f"sphere {{ <{x!r}, {y!r}, {z!r}>, 1e-3 pigment {{ rgb 1 }} finish {{ emission 1 diffuse 0 }} }}"
    return povray_render(f"{sdl}\n#version 3.7;\nbackground {{ rgb 0 }}\n{sphere}\n", width=4, height=3)


@needs_povray
@pytest.mark.parametrize("name", CAMERAS)
def test_the_location_is_where_povray_puts_the_camera(name):
    sdl = CAMERAS[name]
    at = camera(sdl)
    assert at is not None
    assert np.all(_glow(sdl, at)[1, 1:3] == 255), f"{name}: POV-Ray's camera is not at {at}"  # (a fisheye: a disc)
    assert np.all(_glow(sdl, np.add(at, 0.01)) == 0)  # the check can fail: a sphere beside the camera is missed


def test_locations_as_written():
    assert camera(CAMERAS["literal"]) == (0.0, 2.0, -10.0)
    assert camera("#declare C = camera { location <1, 2, 3> }\ncamera { C }") == (1.0, 2.0, 3.0)
    assert camera(CAMERAS["last wins"]) == (1.0, 2.0, -3.0)
    assert camera(CAMERAS["macro and #if"]) == (3.0, 1.0, -4.0)
    assert camera(CAMERAS["version 3.1 goes on"]) == (1.0, 1.0, -5.0)
    assert camera("camera { location 2 }") == (2.0, 2.0, 2.0)  # a float is promoted, as POV-Ray does
    assert camera("camera { translate x }") == (1.0, 0.0, 0.0)  # from the default location, the origin
    assert np.allclose(camera("camera { translate x location <0, 0, -1> rotate 90*y }"), (-1, 0, -1))
    assert np.allclose(camera("#version 3.1;\ncamera { translate x location <0, 0, -1> rotate 90*y }"), (-1, 0, 0))
    assert camera("sphere { 0, 1 }") is None  # no camera statement: POV-Ray's default camera, at the origin


def test_every_camera_item_is_read_and_its_directives_run():
    scene = polyprims.loads(
        "#declare N = 0;\n"
        "camera { orthographic angle location <0, 5, -5> look_at 0 right x*4/3 up y direction z sky y\n"
        "  focal_point 0 aperture 0.1 blur_samples 4, 8 confidence 0.9 variance 1/128 bokeh { pigment { rgb 1 } }\n"
        "  #declare N = N + 1; #declare R = rand(seed(3)); }\n"
        "camera { mesh_camera { 1 0 mesh { triangle { 0, x, y } } } location <1, 1, 1> }\n"
        "camera { ultra_wide_angle } camera { omnimax } camera { panoramic } camera { orthographic }\n"
        "#declare C = camera { cylinder 3 location <0, 1, 0> }\n"
        "camera { C }\nsphere { 0, N }\n",
        filename="c.pov",
    )
    assert scene.camera == (0.0, 1.0, 0.0)
    assert scene.objects[0].inside([[0.9, 0, 0], [1.1, 0, 0]]).tolist() == [True, False]  # N was set in the camera
    assert "c.pov:2:1: camera: only its location is used" in scene.warnings
    assert not any("mesh" in w for w in scene.warnings)  # a mesh camera's meshes are no scene objects


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("camera { location <0, 0, -5> flying }", "1:30: error: expected a camera item or '}', found 'flying'"),
        ("#declare C = camera { }\ncamera { C location 1 }", "2:12: error: only transformations can follow"),
        ("camera { location <0, 0, -5>", "missing '}' to close camera { opened at <string>:1:1"),
        ("camera { mesh_camera { 1 0 sphere { 0, 1 } flat } }", "expected a mesh, 'smooth' or '}' in mesh_camera"),
    ],
)
def test_what_povray_rejects_is_a_located_error(text, message):
    with pytest.raises(PovSyntaxError, match=message.replace("{", r"\{").replace("(", r"\(")):
        polyprims.loads(text)


@pytest.mark.parametrize(
    "sdl",
    [
        "camera { location P look_at 0 }",
        "camera { location <0, 0, -5> translate P }",
        "camera { location <0, 0, -5> #if (P.x > 0) translate x #end }",
        "#declare C = camera { location P }\ncamera { C }",
        "camera { location <0, 0, -5> }\n#if (P.x > 0) camera { location 1 } #end",
        "#if (P.x > 0) #declare C = camera { location 1 } #end\ncamera { C }",
    ],
)
def test_an_unknown_location_leaves_the_camera_unknown_with_a_warning(sdl):
    scene = polyprims.loads(UNKNOWN + sdl + "\nplane { y, 0 }\n")
    assert scene.camera is None and len(scene.objects) == 1
    assert any(
        "camera" in w and "trace() of a height_field" in w and "camera position is unknown" in w for w in scene.warnings
    )


def test_a_later_known_location_replaces_an_unknown_one():
    assert camera(UNKNOWN + "camera { location P location <1, 2, 3> }") == (1.0, 2.0, 3.0)
    assert camera(UNKNOWN + "#if (P.x > 0) #declare C = camera { } #end\ncamera { location 1 }") == (1.0, 1.0, 1.0)


PLANE_AND_CAMERA = "plane { y, 0 }\ncamera { location <0, 2, -10> look_at 0 }\n"


def _contains(lo, hi, point):
    return bool(np.all(np.asarray(lo) <= point) and np.all(np.asarray(point) <= hi))


def test_the_scene_box_of_a_lone_plane_holds_the_camera_in_the_import_plan():
    plan = Plan(polyprims.loads(PLANE_AND_CAMERA))
    box = plan.scene_box
    assert _contains(box.lo, box.hi, (0, 2, -10)) and box.lo[1] < 0 < box.hi[1]
    assert box.source == "the camera position <0, 2, -10>"
    assert any("meshed within" in w and "the camera position <0, 2, -10>" in w for w in plan.warnings)


def test_the_scene_box_of_a_lone_plane_holds_the_camera_on_the_command_line(tmp_path):
    path = tmp_path / "ground.pov"
    path.write_text(PLANE_AND_CAMERA)
    out, err = io.StringIO(), io.StringIO()
    status = main(["mesh", str(path), "--resolution", "8", "-o", str(tmp_path / "g.ply")], stdout=out, stderr=err)
    assert status == 0, err.getvalue()
    note = next(line for line in out.getvalue().splitlines() if line.startswith("note: the scene is infinite"))
    assert "the camera position <0, 2, -10>" in note
    lo, hi = (np.array(v.split(","), dtype=float) for v in re.search(r"within <([^>]*)> to <([^>]*)>", note).groups())
    assert _contains(lo, hi, (0, 2, -10))
