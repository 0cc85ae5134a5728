"""The command line: info, classify, mesh (PLY/OBJ/STL), bench; exit status 2 and located errors on bad input."""

import io
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from polyprims.cli import main

ROOT = Path(__file__).resolve().parent.parent
SCENE = """
#declare Ring = torus { 1, 0.3 }
#declare Ball = sphere { <0, 0, 0>, 0.5 }
object { Ring }
object { Ball translate 3*x }
camera { location -5*z }
"""


def run(*argv):
    out, err = io.StringIO(), io.StringIO()
    status = main([str(a) for a in argv], stdout=out, stderr=err)
    return status, out.getvalue(), err.getvalue()


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "scene.pov"
    path.write_text(SCENE)
    return path


def test_info_lists_objects_declarations_and_warnings(scene):
    status, out, err = run("info", scene)
    assert status == 0 and err == ""
    assert "2 object(s), 2 declared object(s), 1 warning(s)" in out
    assert "Ring: quartic" in out and "Ball: quadric" in out
    assert f"warning: {scene}:6:1: skipped camera" in out
    assert "bounds <-1.3, -0.3, -1.3> to <1.3, 0.3, 1.3>" in out


def test_classify_union_and_named_object(scene, tmp_path):
    pts = np.array([[1, 0, 0], [0, 0, 0], [3, 0, 0], [3.6, 0, 0], [-1.1, 0.1, 0.2]])
    path = tmp_path / "pts.txt"
    np.savetxt(path, pts)
    status, out, err = run("classify", scene, "--points", path)
    assert status == 0 and out.split() == ["1", "0", "1", "0", "1"]
    status, out, err = run("classify", scene, "--object", "Ball", "--points", path)
    assert status == 0 and out.split() == ["0", "1", "0", "0", "0"]


@pytest.mark.parametrize("ext", ["ply", "obj", "stl"])
def test_mesh_writes_each_format(scene, tmp_path, ext):
    out_path = tmp_path / f"ring.{ext}"
    status, out, err = run("mesh", scene, "--object", "Ring", "--resolution", 24, "-o", out_path)
    assert status == 0, err
    data = out_path.read_bytes()
    assert len(data) > 1000
    assert data.startswith({"ply": b"ply", "obj": b"", "stl": b""}[ext])
    assert "vertices" in out


def test_mesh_with_bounds(scene, tmp_path):
    out_path = tmp_path / "half.ply"
    status, out, err = run(
        "mesh", scene, "--object", "Ring", "--bounds", -2, -2, -2, 0, 2, 2, "--resolution", 20, "-o", out_path
    )
    assert status == 0, err and out_path.exists()


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["info", "{bad}"], "{bad}:2:1: error: missing '}}'"),
        (["classify", "{scene}", "--object", "Nope", "--points", "{pts}"], "no declared object named 'Nope'"),
        (["classify", "{scene}", "--points", "{badpts}"], "{badpts}:2:3: error: not a number: 'oops'"),
        (["classify", "{scene}", "--points", "{shortpts}"], '{shortpts}:1:1: error: expected "x y z"'),
        (["mesh", "{scene}", "-o", "{tmp}/x.gif"], "must end in .ply, .obj or .stl"),
        (["mesh", "{scene}", "--bounds", "1", "0", "0", "0", "1", "1", "-o", "{tmp}/x.ply"], "--bounds must be"),
        (["info", "{tmp}/missing.pov"], "missing.pov:0:0: error: cannot read file"),
    ],
)
def test_bad_input_exits_2_with_a_located_message(scene, tmp_path, argv, expected):
    bad = tmp_path / "bad.pov"
    bad.write_text("sphere { 0, 1\n")
    pts = tmp_path / "pts.txt"
    pts.write_text("0 0 0\n")
    badpts = tmp_path / "badpts.txt"
    badpts.write_text("0 0 0\n1 oops 2\n")
    shortpts = tmp_path / "shortpts.txt"
    shortpts.write_text("0 0\n")
    names = {"bad": bad, "scene": scene, "pts": pts, "badpts": badpts, "shortpts": shortpts, "tmp": tmp_path}
    status, out, err = run(*[a.format(**names) for a in argv])
    assert status == 2
    assert expected.format(**names) in err
    assert "Traceback" not in err


def test_python_dash_m_entry_point_no_traceback(tmp_path):
    bad = tmp_path / "bad.pov"
    bad.write_text("#declare A = 1;\nquartic { <1, 2> }\n")
    proc = subprocess.run(
        [sys.executable, "-m", "polyprims", "info", str(bad)], cwd=ROOT, capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"{bad}:2:11: error: quartic needs 35 coefficients, found 2"
    proc = subprocess.run([sys.executable, "-m", "polyprims", "frobnicate"], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr


def test_bench_delegates_or_says_it_is_missing(monkeypatch, tmp_path):
    from polyprims import cli

    assert cli.BENCH.is_file()  # the repository's bench/bench_mesher.py
    monkeypatch.setattr(cli, "BENCH", tmp_path / "bench" / "bench_mesher.py")
    status, out, err = run("bench")
    assert status == 2 and err.count("\n") == 1 and "bench/" in err
    cli.BENCH.parent.mkdir()
    cli.BENCH.write_text("def main(argv):\n    return 0 if argv == ['--quick'] else 1\n")
    assert run("bench", "--quick")[0] == 0


def test_mesh_default_is_the_union_of_top_level_objects(scene, tmp_path):
    out_path = tmp_path / "all.obj"
    status, out, err = run("mesh", scene, "--resolution", 40, "-o", out_path)
    assert status == 0, err
    v = np.array(
        [line.split()[1:4] for line in out_path.read_text().splitlines() if line.startswith("v ")], dtype=float
    )
    assert v[:, 0].min() < -1.2 and v[:, 0].max() > 3.4  # the ring and the ball at x = 3


def test_mesh_of_a_scene_with_a_ground_plane_uses_the_scene_box(tmp_path):
    path = tmp_path / "ground.pov"
    path.write_text("sphere { <0, 1, 0>, 1 }\nbox { <2, 0, -1>, <4, 3, 1> }\nplane { y, -5 }\n")
    out_path = tmp_path / "ground.obj"
    status, out, err = run("mesh", path, "--resolution", 40, "-o", out_path)
    assert status == 0, err
    # the finite objects' box <-1, 0, -1> to <4, 3, 1>, grown by 0.5 and stretched down to the ground
    assert "note: the scene is infinite; meshed within <-1.5, -5.5, -1.5> to <4.5, 3.5, 1.5>" in out, out
    assert "10% of its largest side" in out and "reach the plane" in out
    v = np.array([ln.split()[1:4] for ln in out_path.read_text().splitlines() if ln.startswith("v ")], dtype=float)
    assert np.allclose(v.min(axis=0), [-1.5, -5.5, -1.5]) and np.allclose(v.max(axis=0), [4.5, 3, 1.5])
    assert np.any(np.isclose(v[:, 1], -5.0))  # the ground's surface


def test_installed_command_runs_from_any_folder(tmp_path):
    """The console script's entry point runs outside the repository with the package importable."""
    path = tmp_path / "ground.pov"
    path.write_text("sphere { 0, 1 }\nplane { y, -1 }\n")
    env = {"PYTHONPATH": str(ROOT)}
    code = "import sys; from polyprims.cli import main; sys.exit(main())"
    proc = subprocess.run(
        [sys.executable, "-c", code, "mesh", "ground.pov", "--resolution", "16", "-o", "g.stl"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "g.stl").stat().st_size > 0
