"""The rest of POV-Ray 3.7's scene language (issue 15), each construct checked against real POV-Ray's values.

Functions, splines, rand(), trace(), min_extent()/max_extent(), the parser facts of glass.inc and
friends, values polyprims cannot compute (Unknown) and the time limit. Each POV-Ray comparison is one
POV-Ray run (``povray_values``) over many expressions.
"""

import shutil
from pathlib import Path

import numpy as np
import pytest

import polyprims
from polyprims.errors import PovSyntaxError
from polyprims.pov.parser import Parser
from polyprims.pov.tracing import trace
from polyprims.pov.values import SkippedObject, Unknown

from povray_oracle import POVRAY_SKIP_REASON, povray_values

needs_povray = pytest.mark.skipif(shutil.which("povray") is None, reason=POVRAY_SKIP_REASON)


def ours(prelude, expressions, **kw):
    """Our values of the same expressions, as ``povray_values`` gives POV-Ray's (K, 5)."""
    text = prelude + "\n" + "\n".join(f"#declare PP_R{i} = <1, 1, 1, 1, 1> * ({e});" for i, e in enumerate(expressions))
    p = Parser(text, "<test>", **kw)
    p.parse_scene()
    return np.array([p.scopes[0][f"PP_R{i}"] for i in range(len(expressions))])


def symbols(text):
    p = Parser(text, "<test>")
    p.parse_scene()
    return p.scopes[0]


# -- functions ----------------------------------------------------------------------------------------

FUNCTIONS = """
#declare K = 2.5;
#declare F = function(a, b) { a * K + b / 2 - (a < b) + select(a - b, 1, 2, 3) + sum(i, 1, 4, i * a) }
#declare G = function { F(x, y) * z + abs(-x) + max(x, y, z) + min(1, 2) + pow(x, 2) + mod(7, 3) + ln(2) }
#declare H = function(x) { G(x, 1, 2) + sin(x) * cos(x) + (x = 1) + (x > 0 & x < 2) + (x > 5 | x < -5) }
#declare P = function(u, v) { prod(j, 1, 3, j + u) - degrees(v) + radians(90) + int(-2.5) + floor(-2.5) }
#declare Q = function { sqrt(x) + exp(y) + atan2(x, y) + div(x, y) + tanh(z) + acos(z) + log(x) + ceil(-z) }
#declare T = transform { rotate <10, 20, 30> translate <1, 2, 3> scale 2 }
#declare V = function { transform { T } }
#declare W = function { V(x, y, z).y * 2 + V(x, 0, 0).z }
#declare S = spline { cubic_spline -1, 0 0, <1, 2, 3> 1, <2, 0, 1> 2, <3, 3, 3> 3, 4 }
#declare SF = function { spline { S } }
#declare U = function { SF(x).z + clock + pi }
#include "math.inc"
#include "transforms.inc"
"""

FUNCTION_CALLS = [
    "F(1, 2)",
    "F(-3 0.5)",  # arguments without a comma
    "G(0.5, 1.5, 2)",
    "H(1)",
    "H(0.3)",
    "P(0.25, 1)",
    "Q(2, 0.5, 0.25)",
    "W(0.5, -1, 2)",
    "U(0.4, 0, 0)",
    "V(1, 2, 3)",
    "SF(1.5)",
    "even(4) + 2 * odd(4) + 4 * even(-3)",
    "vtransform(<1, 2, 3>, T) + vinv_transform(<3, 2, 1>, T)",
]


def test_function_values():
    s = symbols(FUNCTIONS + "#declare A = F(1, 2); #declare B = H(1);")
    assert s["A"] == 2.5 + 2 / 2 - 1 + 1 + (1 + 2 + 3 + 4)  # select(-1, ...) is the first choice
    g = (2.5 + 0.5 - 0 + 2 + 10) * 2 + 1 + 2 + 1 + 1 + 1 + np.log(2)  # G(1, 1, 2), with F(1, 1)
    assert s["B"] == pytest.approx(g + np.sin(1) * np.cos(1) + 1 + 1 + 0, rel=1e-15)


@needs_povray
def test_functions_match_povray():
    np.testing.assert_allclose(ours(FUNCTIONS, FUNCTION_CALLS), povray_values(FUNCTIONS, FUNCTION_CALLS), rtol=1e-14)


def test_function_errors_are_located():
    cases = {
        "#declare F = function { x + q }": "'q' is not a parameter",
        "#declare F = function { !x }": "'!' is not part of POV-Ray's function language",
        "#declare F = function(a) { a } #declare A = F(1, 2);": "takes 1 argument",
        "#declare F = function { x + }": "expected an operand",
    }
    for text, words in cases.items():
        with pytest.raises(PovSyntaxError) as info:
            polyprims.loads(text, filename="f.pov")
        assert words in info.value.message and info.value.line == 1, text


def test_renderer_functions_are_unknown_until_needed():
    scene = polyprims.loads(
        '#include "functions.inc"\n#declare A = f_sphere(1, 2, 3, 0.5);\n#declare B = A + 1;\n'
        "sphere { 0, 1 }\nsphere { <A, 0, 0>, 1 }\n",
        filename="u.pov",
    )
    assert len(scene.objects) == 1
    assert any("u.pov:5:1: skipped sphere: it depends on f_sphere()" in w for w in scene.warnings)


# -- splines ------------------------------------------------------------------------------------------

SPLINES = """
#declare L = spline { linear_spline 0, <0, 1> 1, <1, 3> 3, <2, 0> }
#declare Qd = spline { quadratic_spline 0, <0, 0, 0> 1, <1, 2, 3> 3, <2, 0, 1> 4, <0, 1, 0> }
#declare C = spline { cubic_spline -1, 0 0, <1, 1, 1> 1, <2, 0, 1> 2, <3, 3, 3> 3, 4 }
#declare N = spline { natural_spline 0, <0, 1, 0, 1> 1, <1, 3, 2, 0> 2, <4, 1, 1, 1> 3, <2, 2, 0, 0> 5, <1, 1, 1, 1> }
#declare N2 = spline { N 4, <9, 9, 9, 9> 1, <0, 0, 0, 0> }
#declare One = spline { natural_spline 2, <5, 6> }
"""
SPLINE_CALLS = [
    f"{s}({t})" for s in ("L", "Qd", "C", "N", "N2", "One") for t in (-0.5, 0, 0.3, 1, 1.7, 2.5, 3, 4.2, 6)
] + ["C(1.5, linear_spline)", "L(0.5, natural_spline)", "N(2.5, quadratic_spline)", "Qd(1.5, cubic_spline)"]


@needs_povray
def test_splines_match_povray():
    np.testing.assert_allclose(
        ours(SPLINES, SPLINE_CALLS), povray_values(SPLINES, SPLINE_CALLS), rtol=1e-13, atol=1e-15
    )


# -- rand, seed and parser facts -----------------------------------------------------------------------

FACTS = """
#declare deprecated once "use B" A_Old = 3;
#declare deprecated "gone" B_Old = <1, 2, 3>;
#declare S1 = seed(42); #declare S2 = seed(-7); #declare S3 = seed(123456789);
#declare R = array[6] { rand(S1), rand(S1), rand(S2), rand(S3), rand(S1), rand(S2) }
#macro Ball(C, R) (C.x + C.y * 10 + R * 100) #end
#macro Bump(V) #declare V = V + 1; #end
#declare Counter = 5; Bump(Counter) Bump(Counter)
#declare Ws = Ball(<1, 2, 3> 0.5);
default { finish { ambient 0.1 } }
#declare Hash = sphere { 0, 1 # }
"""
FACT_VALUES = ["A_Old", "B_Old", "R[0]", "R[1]", "R[2]", "R[3]", "R[4]", "R[5]", "Counter", "Ws", "inside(Hash, 0)"]


@needs_povray
def test_parser_facts_and_random_numbers_match_povray():
    np.testing.assert_array_equal(ours(FACTS, FACT_VALUES), povray_values(FACTS, FACT_VALUES))


def test_glass_inc_loads():
    scene = polyprims.loads('#include "glass.inc"\nsphere { 0, 1 material { M_Glass } }\n')
    assert len(scene.objects) == 1


# -- trace -----------------------------------------------------------------------------------------

TRACED = {
    "Ball": "sphere { <0.2, -0.1, 0.3>, 1.1 }",
    "Ellipsoid": "sphere { 0, 1 scale <1, 0.5, 1.5> rotate 30*z }",
    "Box": "box { <-1, -0.5, -0.8>, <0.9, 1, 0.7> rotate <20, 30, 10> }",
    "Torus": "torus { 1, 0.3 rotate 45*x translate 0.2*y }",
    "Cyl": "cylinder { <-1, -1, 0>, <1, 0.5, 0.2>, 0.4 }",
    "OpenCyl": "cylinder { <0, -1, 0>, <0, 1, 0>, 0.6 open }",
    "Cone": "cone { <0, -1, 0>, 0.8, <0.3, 1, 0>, 0.2 }",
    "Union": "union { sphere { -0.5*x, 0.7 } sphere { 0.5*x, 0.7 } }",
    "Merge": "merge { sphere { -0.5*x, 0.7 } sphere { 0.5*x, 0.7 } }",
    "Inter": "intersection { sphere { 0, 1 } box { -0.7, 0.7 } }",
    "Diff": "difference { box { -1, 1 } sphere { 0, 1.2 } }",
    "Inverted": "sphere { 0, 1 inverse }",
    "InvUnion": "union { sphere { 0, 1 } box { 0, 2 } inverse }",
    "Clipped": "sphere { 0, 1 clipped_by { plane { y, 0.3 } } }",
    "Bounded": "sphere { 0, 1 bounded_by { box { -0.5, 0.5 } } }",
    "Plane": "plane { <1, 2, 3>, 0.5 }",
    "Hyperboloid": "quadric { <1, -1, 1>, <0, 0, 0>, <0, 0, 0>, -0.3 }",
    "Quartic": "quartic { <1, 0, 0, 0, 2, 0, 0, 2, 0, -2.18, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 2, 0, "
    "1.82, 0, 0, 0, 0, 1, 0, -2.18, 0, 0.6561> }",
    "Tube": "difference { cylinder { -y, y, 1 } cylinder { -2*y, 2*y, 0.5 open } }",
}


def rays(rng, n):
    starts = np.vstack([rng.normal(size=(n, 3)), rng.uniform(-1, 1, (n // 2, 3))])
    starts[:n] *= 4 / np.linalg.norm(starts[:n], axis=1, keepdims=True)
    targets = rng.uniform(-1, 1, (len(starts), 3))
    return starts, targets - starts


@needs_povray
def test_trace_matches_povray():
    rng = np.random.default_rng(15)
    starts, dirs = rays(rng, 60)
    prelude = "\n".join(f"#declare {k} = {v}" for k, v in TRACED.items())
    prelude += "\n#declare PP_N = <0, 0, 0>;\n"
    exprs = []
    for name in TRACED:
        for o, d in zip(starts.tolist(), dirs.tolist(), strict=True):  # (Python floats: NumPy 2 reprs differ)
            call = f"trace({name}, <{o[0]!r}, {o[1]!r}, {o[2]!r}>, <{d[0]!r}, {d[1]!r}, {d[2]!r}>, PP_N)"
            exprs += [call, "PP_N"]
    theirs = povray_values(prelude, exprs)[:, :3].reshape(len(TRACED), len(starts), 2, 3)
    scene = polyprims.loads(prelude)
    misses = 0
    for k, name in enumerate(TRACED):
        shape = scene.declared[name]
        for i, (o, d) in enumerate(zip(starts, dirs, strict=True)):
            hit = trace(shape, o, d)
            point, normal = (np.zeros(3), np.zeros(3)) if hit is None else hit
            their_point, their_normal = theirs[k, i]
            if hit is None or not np.any(their_normal):
                misses += hit is None
                assert (hit is None) == (not np.any(their_normal)), f"{name} ray {i}: hit/miss differ"
                continue
            np.testing.assert_allclose(point, their_point, atol=2e-6, err_msg=f"{name} ray {i}")
            np.testing.assert_allclose(normal, their_normal, atol=2e-5, err_msg=f"{name} ray {i}")
    assert 0.1 < misses / (len(TRACED) * len(starts)) < 0.6  # both hits and misses are tested


def test_trace_in_sdl_writes_the_normal_and_misses_give_zero():
    s = symbols("""
        #declare N = <9, 9, 9>;
        #declare P = trace(sphere { 0, 1 }, <0, 0, -5>, z, N);
        #declare M = <9, 9, 9>;
        #declare Q = trace(sphere { 0, 1 }, <0, 5, -5>, z, M);
    """)
    np.testing.assert_allclose(s["P"], [0, 0, -1])
    np.testing.assert_allclose(s["N"], [0, 0, -1])
    assert not np.any(s["Q"]) and not np.any(s["M"])


# -- extents ---------------------------------------------------------------------------------------

EXTENTS = {
    "E0": "sphere { <1, 2, 3>, 0.7 }",
    "E1": "sphere { <1, 2, 3>, 0.7 rotate <30, 40, 50> translate x scale 2 }",
    "E2": "sphere { 0, 1 scale <1, 2, 1> rotate 30*z }",
    "E3": "box { <-1, -2, -0.5>, <1, 0.3, 2> rotate <10, 20, 30> translate x }",
    "E4": "box { <0, 0, 0>, <1, 1, 1> scale <-1, 2, 1> translate 0.1 }",
    "E5": "cylinder { <0, 0, 0>, <1, 2, 3>, 0.5 }",
    "E6": "cylinder { <0, 0, -1>, <0, 0, 2>, 0.5 }",
    "E7": "cone { <0, 0, 0>, 1, <0, 2, 0>, 0.3 }",
    "E8": "cone { <1, 0, 0>, 0.2, <0, 1, 1>, 0.9 open }",
    "E9": "torus { 2, 0.5 rotate <30, 0, 45> }",
    "E10": "union { sphere { 0, 1 } box { 0.5, 2 } translate <1, 1, 1> rotate 20*y }",
    "E11": "intersection { sphere { 0, 2 } box { -1, 1 } }",
    "E12": "intersection { box { -2, 2 } plane { y, 0.5 } plane { -x, 0.25 } }",
    "E13": "difference { box { -1, 1 } sphere { 0, 1.2 } }",
    "E14": "sphere { 0, 2 clipped_by { box { -1, 1 } } }",
    "E15": "sphere { 0, 2 bounded_by { box { -1, 1 } } }",
    "E16": "object { E3 scale 2 }",
    "E17": "quadric { <1, 1, 1>, <0, 0, 0>, <0, 0, 0>, -1 }",
    "E18": "quadric { <1, 0, 1>, <0, 0, 0>, <0, 0, 0>, -1 }",
    "E19": "intersection { quadric { <1, 0, 1>, <0, 0, 0>, <0, 0, 0>, -1 } plane { y, 1 } plane { -y, 1 } }",
    "E20": "quadric { <1, -1, -1>, <0, 0, 0>, <0, 0, 0>, 0 clipped_by { box { -1, 1 } } }",
    "E21": "quadric { <2, 3, 1>, <0, 0, 0>, <-4, 6, 0>, -2 }",
    "E22": "quartic { <1, 0, 0, 0, 2, 0, 0, 2, 0, -2.18, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 2, 0, "
    "1.82, 0, 0, 0, 0, 1, 0, -2.18, 0, 0.6561> }",
    "E23": "plane { y, 1 }",
    "E24": "union { torus { 1, 0.2 } cylinder { -y, y, 0.1 } rotate 90*x translate <1, 2, 3> }",
    "E25": "merge { sphere { 0, 1 } sphere { x, 1 } inverse }",
    "E26": "sphere { 0, 1 translate x rotate 90*y }",
}


def test_extents_of_simple_shapes():
    s = symbols("#declare B = box { <-1, -2, -3>, <4, 5, 6> }\n#declare L = min_extent(B); #declare H = max_extent(B);")
    assert s["L"].tolist() == [-1, -2, -3] and s["H"].tolist() == [4, 5, 6]


@needs_povray
def test_extents_match_povray():
    prelude = "\n".join(f"#declare {k} = {v}" for k, v in EXTENTS.items())
    exprs = [f"{f}({k})" for k in EXTENTS for f in ("min_extent", "max_extent")]
    mine, theirs = ours(prelude, exprs)[:, :3], povray_values(prelude, exprs)[:, :3]
    # single precision, from transforms computed in a different order: equal, or one float32 step apart
    step = np.spacing(np.abs(theirs).astype(np.float32)).astype(np.float64)
    assert np.all(np.abs(mine - theirs) <= step), [exprs[i // 3] for i in np.flatnonzero(np.abs(mine - theirs) > step)]
    assert np.mean(mine == theirs) > 0.9


# -- values polyprims cannot compute ---------------------------------------------------------------------

LATHE = "#declare L = lathe { linear_spline 3, <0, 0>, <1, 1>, <0, 2> }\n"


def test_unknown_values_skip_the_objects_that_need_them():
    scene = polyprims.loads(
        LATHE + "#declare N = <0, 0, 0>;\n#declare P = trace(L, <0, 5, 0>, -y, N);\n"
        "#declare Q = P * 2 + <1, 0, 0>;\n"
        "sphere { Q, 1 }\nunion { sphere { 0, 1 } box { -1, 1 translate P } }\nsphere { 0, 2 }\n"
        "#declare D = sphere { P, 1 }\n",
        filename="l.pov",
    )
    # the sphere at Q is skipped; the union keeps its sphere and loses the box (as for a blob operand)
    assert len(scene.objects) == 2 and len(scene.objects[0].children) == 1 and "D" not in scene.declared
    text = "\n".join(scene.warnings)
    assert "l.pov:3:14: trace() of a lathe (defined at l.pov:1:14): polyprims cannot compute it" in text
    assert "l.pov:5:1: skipped sphere: it depends on trace() of a lathe" in text
    assert "l.pov:6:25: skipped box in union: it depends on trace() of a lathe" in text
    # what the union holds is not known in full: its inside(), trace() and extents are unknown
    s = symbols(
        LATHE + "#declare P = max_extent(L);\n#declare U = union { sphere { 0, 1 } sphere { P, 1 } }\n"
        "#declare I = inside(U, <0, 0, 0>);"
    )
    assert isinstance(s["I"], Unknown)


def test_unknown_condition_skips_its_construct_and_its_effects():
    p = Parser(
        LATHE + "#declare N = <0, 0, 0>; #declare S = seed(1); #declare C = 0; #declare K = 7;\n"
        "#declare P = trace(L, <0, 5, 0>, -y, N);\n"
        "#if (vlength(N) > 0) #declare C = C + 1; sphere { P, 1 } #declare New = 1; #local R = rand(S); #end\n"
        "#declare A = K + 1;\n#declare B = rand(S);\nsphere { <C, 0, 0>, 1 }\nsphere { <A, 0, 0>, 1 }\n",
        "c.pov",
    )
    scene = p.parse_scene()
    table = p.scopes[0]
    assert isinstance(table["C"], Unknown) and isinstance(table["New"], Unknown) and table["A"] == 8.0
    assert isinstance(table["B"], Unknown)  # the skipped #if may have drawn from the stream
    assert len(scene.objects) == 1 and scene.objects[0].inside([[8, 0, 0]]).tolist() == [True]
    assert any("c.pov:4:2: skipped the objects of this #if" in w for w in scene.warnings)
    assert any("c.pov:7:1: skipped sphere: it depends on trace() of a lathe" in w for w in scene.warnings)
    with pytest.raises(PovSyntaxError) as info:
        polyprims.loads(LATHE + '#declare P = min_extent(L);\n#if (P.x > 0) #include "colors.inc" #end\n')
    assert "#include under a condition" in info.value.message and info.value.line == 3


def test_inside_and_extents_of_unmodelled_objects_are_unknown():
    s = symbols(
        LATHE + "#declare U = union { sphere { 0, 1 } object { L } }\n"
        "#declare I = inside(U, <0, 0, 0>); #declare E = max_extent(L); #declare K = inside(sphere {0, 1}, 0);"
    )
    assert isinstance(s["I"], Unknown) and isinstance(s["E"], Unknown) and s["K"] == 1.0
    assert isinstance(s["L"], SkippedObject)


# -- time limit and progress -----------------------------------------------------------------------------


def test_time_limit_and_progress():
    seen = []
    with pytest.raises(PovSyntaxError) as info:
        polyprims.loads(
            "#declare I = 0;\n#while (1) #declare I = I + 1; #end",
            filename="t.pov",
            time_limit=0.3,
            progress=seen.append,
        )
    err = info.value
    assert "time limit of 0.3 s of processor time" in err.message and "#while loop at t.pov:2:2" in err.message
    assert "time_limit=" in err.message and err.filename == "t.pov" and err.line == 2
    assert seen and seen[-1].tokens > seen[0].tokens and seen[-1].filename == "t.pov"
    assert all(0 <= a.seconds <= b.seconds for a, b in zip(seen, seen[1:], strict=False))


def test_cli_time_limit_and_progress(tmp_path):
    import subprocess
    import sys

    scene = tmp_path / "loop.pov"
    scene.write_text("#declare I = 0;\n#while (I >= 0)\n  #declare I = I + 1;\n#end\n")
    cmd = [sys.executable, "-m", "polyprims", "info", str(scene), "--time-limit", "0.5", "--progress"]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=Path(__file__).parent.parent, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert f"{scene}:" in proc.stderr and "time limit of 0.5 s of processor time" in proc.stderr
    assert "parsing: " in proc.stderr and " tokens, " in proc.stderr
