"""The SDL tokenizer, expressions, directives and objects, against analytic truth and (batched) real POV-Ray."""

import math
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

import polyprims
from polyprims.errors import PovSyntaxError
from polyprims.pov.lexer import tokenize
from polyprims.pov.parser import Parser
from polyprims.shapes import CSG, Poly

from povray_oracle import POVRAY_SKIP_REASON, povray_available

needs_povray = pytest.mark.skipif(shutil.which("povray") is None, reason=POVRAY_SKIP_REASON)


def symbols(text):
    """Parse ``text`` and return the global symbol table."""
    p = Parser(text, "<test>")
    p.parse_scene()
    return p.scopes[0]


def error_of(text, **kw):
    with pytest.raises(PovSyntaxError) as info:
        polyprims.loads(text, filename="t.pov", **kw)
    return info.value


# -- tokenizer --------------------------------------------------------------------------------------


def test_tokens_positions_comments_and_strings():
    toks = tokenize('a /* x /* nested */ y */ 1.5e2 // c\n"q\\"\\n" <= .5', "f.pov")
    assert [(t.kind, t.value) for t in toks[:-1]] == [
        ("identifier", "a"),
        ("number", 150.0),
        ("string", 'q"\n'),
        ("symbol", "<="),
        ("number", 0.5),
    ]
    assert (toks[2].line, toks[2].col) == (2, 1)
    assert toks[-1].kind == "end of file"


@pytest.mark.parametrize(
    "text, where, words",
    [
        ('"abc', (1, 1), "unterminated string"),
        ("x /* never closed", (1, 3), "unterminated /* comment"),
        ("sphere { 0, 1 } @", (1, 17), "unexpected character"),
    ],
)
def test_tokenizer_errors(text, where, words):
    err = error_of(text)
    assert (err.line, err.col) == where and words in err.message
    assert str(err).startswith(f"t.pov:{where[0]}:{where[1]}: error: ")


# -- expressions -----------------------------------------------------------------------------------


def test_precedence_and_promotion():
    s = symbols("""
        #declare A = 2 + 3 * 4 - -2;
        #declare B = -2 * -3 / 4;
        #declare C = <1, 2> + 1;
        #declare D = 2 * <1, 2, 3> - <1, 1>;
        #declare E = (1 < 2) + (2 = 2) * 10 + (1 > 2 | 0) * 100 + (3 >= 3 & 1) * 1000;
        #declare F = (0 ? 5 : 6);
        #declare G = <1, 2, 3>.y + <4, 5, 6, 7, 8>.transmit;
        #declare H = !0 + !3;
    """)
    assert s["A"] == 16.0 and s["B"] == 1.5 and s["F"] == 6.0 and s["G"] == 10.0 and s["H"] == 1.0
    np.testing.assert_array_equal(s["C"], [2, 3])
    np.testing.assert_array_equal(s["D"], [1, 3, 6])
    assert s["E"] == 1011.0


def test_functions_and_colours():
    s = symbols("""
        #declare A = sqrt(16) + pow(2, 10) + abs(-3) + mod(7, 3) + div(7, 2) + int(-2.5) + floor(-2.5) + ceil(2.1);
        #declare B = max(1, 5, 3) - min(4, 2, 8) + select(-1, 10, 20) + select(0, 1, 2, 3);
        #declare C = vrotate(<0, 1, 0>, <90, 0, 0>);
        #declare D = vcross(x, y) + vnormalize(<3, 0, 4>) * vlength(<3, 4, 0>) + vdot(x, <2, 0, 0>);
        #declare E = rgb <1, 0.5, 0.25> filter 0.1;
        #declare F = color red 1 green 0.5 transmit 0.3;
        #declare G = rgbt 0.5;
        #declare H = concat("a", str(3.14159, 0, 2), chr(66), substr("hello", 2, 3), strupr("x"));
        #declare I = strlen("four") + strcmp("b", "a") + val("2.5") + radians(180) + degrees(pi);
        #declare J = atan2(1, 1) + exp(0) + ln(1) + log(100) + sin(0) + cos(0);
    """)
    assert s["A"] == 4 + 1024 + 3 + 1 + 3 - 2 - 3 + 3
    assert s["B"] == 5 - 2 + 10 + 2
    np.testing.assert_allclose(s["C"], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(s["D"], [3 + 2, 2, 1 + 4 + 2])
    np.testing.assert_allclose(s["E"], [1, 0.5, 0.25, 0.1, 0])
    np.testing.assert_allclose(s["F"], [1, 0.5, 0, 0, 0.3])
    np.testing.assert_allclose(s["G"], [0.5, 0.5, 0.5, 0, 0.5])
    assert s["H"] == "a3.14BellX"
    assert s["I"] == pytest.approx(4 + 1 + 2.5 + math.pi + 180)
    assert s["J"] == pytest.approx(math.pi / 4 + 1 + 0 + 2 + 0 + 1)


EXPRESSIONS = [
    "2 + 3 * 4 - -2",
    "-2 * -3 / 4",
    "<1, 2> + 1",
    "2 * <1, 2, 3> - <1, 1>",
    "(1 < 2) + (2 = 2) * 10",
    "<1, 2, 3>.y + <4, 5, 6, 7, 8>.transmit",
    "vrotate(<1, 2, 3>, <30, 40, 50>)",
    "vaxis_rotate(<1, 0.5, 0>, <1, 1, 1>, 70)",
    "vcross(<1, 2, 3>, <-1, 0.5, 2>)",
    "-x + 2 * y - z / 2",
    "mod(-7.5, 2) + div(-7, 2)",
    "(3 > 2 ? <1, 2, 3> : 0)",
    "int(-2.7) + floor(-2.7) + ceil(-2.7)",
    "t + u",
    "pow(2, 0.5) * sqrt(8)",
    "select(0, 1, 2) + select(1, 4, 5, 6)",
    "<1, 2, 3, 4> * <2, 2>",
    "!(0) + !<0, 1, 0>",
]

COLOURS = [
    "rgb <0.2, 0.3, 0.4> filter 0.5",
    "rgbft <0.1, 0.2, 0.3, 0.4, 0.5> * 2",
    "color red 0.5 blue 1",
    "rgbt <0.1, 0.2, 0.3, 0.4>",
    "rgb 0.25",
    "colour rgbf <1, 0.5, 0, 0.25> green 0.75",
]


@needs_povray
def test_expressions_match_povray():
    from povray_oracle import _run  # one POV-Ray run for all expressions
    import os
    import tempfile

    lines = [f"#declare R{i} = <1, 1, 1, 1, 1> * ({e});" for i, e in enumerate(EXPRESSIONS)]
    lines += [f"#declare R{len(lines) + i} = {c};" for i, c in enumerate(COLOURS)]  # colours: top level only
    body = "\n".join(lines)
    writes = "\n".join(f'#write(F, vstr(5, R{i}, ",", 0, 17), "\\n")' for i in range(len(lines)))
    scene = f'#version 3.7;\n{body}\n#fopen F "expr.txt" write\n{writes}\n#fclose F\n'
    with tempfile.TemporaryDirectory() as tmp:
        _run(scene, tmp, (), ["+W1", "+H1", "-F"])
        with open(os.path.join(tmp, "expr.txt")) as fh:
            theirs = np.array([[float(v) for v in line.split(",")] for line in fh.read().split()])
    mine = symbols(body)
    ours = np.array([mine[f"R{i}"] for i in range(len(lines))])
    # POV-Ray 3.7 keeps colours in single precision and its vrotate/vaxis_rotate agree to ~1e-8 only
    single = np.array(["rotate" in line or i >= len(EXPRESSIONS) for i, line in enumerate(lines)])
    np.testing.assert_allclose(ours[~single], theirs[~single], rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(ours[single], theirs[single], rtol=2e-7, atol=1e-8)


# -- directives --------------------------------------------------------------------------------------


def test_conditionals_loops_switch_and_macros():
    s = symbols("""
        #declare N = 0;
        #if (0) #declare N = 100; #elseif (1) #declare N = N + 1; #else #declare N = 200; #end
        #ifdef (N) #declare N = N + 10; #end
        #ifndef (N) #declare N = 1000; #end
        #declare W = 0; #while (W < 5) #declare W = W + 1; #end
        #declare S = 0; #for (I, 1, 10, 3) #declare S = S + I; #end
        #declare K = 0;
        #switch (2)
          #case (1) #declare K = 1; #break
          #range (2, 3) #declare K = K + 2;
          #case (9) #declare K = K + 4; #break
          #else #declare K = 99;
        #end
        #macro Twice(A) (2 * (A)) #end
        #macro Fact(M) #if (M <= 1) 1 #else M * Fact(M - 1) #end #end
        #declare T = Twice(3 + 1);
        #declare FA = Fact(6);
        #macro Loc(A) #local Q = A * 2; #declare Out = Q; #end
        Loc(4)
        #declare Arr = array[2][3] { {1, 2, 3}, {4, 5, 6} }
        #declare Arr[1][2] = 60;
        #declare Sum = Arr[0][1] + Arr[1][2] + dimension_size(Arr, 2);
        #undef W
        #declare Hasw = defined(W);
    """)
    assert s["N"] == 11 and s["S"] == 1 + 4 + 7 + 10 and s["K"] == 6 and s["T"] == 8 and s["FA"] == 720
    assert s["Out"] == 8 and "Q" not in s and s["Sum"] == 2 + 60 + 3 and "W" not in s and s["Hasw"] == 0


def test_include_search_and_local_scope(tmp_path):
    inc = tmp_path / "sub"
    inc.mkdir()
    (inc / "thing.inc").write_text("#local Hidden = 1; #declare Thing = sphere { 0, 2 }\n")
    (tmp_path / "near.inc").write_text('#include "thing.inc"\n#declare Near = object { Thing scale 0.5 }\n')
    main = tmp_path / "main.pov"
    main.write_text('#include "near.inc"\nobject { Near }\n#ifdef (Hidden) #error "leaked" #end\n')
    scene = polyprims.load(main, include_path=[inc])
    assert scene.objects[0].inside([[0.9, 0, 0], [1.1, 0, 0]]).tolist() == [True, False]
    assert set(scene.declared) == {"Thing", "Near"}
    assert {n: os.path.basename(f) for n, f in scene.declared_in.items()} == {"Thing": "thing.inc", "Near": "near.inc"}


def test_debug_warning_and_skipped_constructs():
    scene = polyprims.loads(
        '#debug "hello"\n#warning "careful"\ncamera { location <0, 0, -5> }\n'
        "light_source { <1, 1, 1> rgb 1 }\nblob { sphere { 0, 1, 1 } }\nsphere { 0, 1 }\n",
        filename="w.pov",
    )
    assert len(scene.objects) == 1
    text = "\n".join(scene.warnings)
    for expected in (
        "w.pov:1:2: #debug: hello",
        "w.pov:2:2: #warning: careful",
        "w.pov:3:1: camera: only its location is used",
        "w.pov:4:1: skipped light_source",
        "w.pov:5:1: skipped blob",
    ):
        assert expected in text
    assert len(scene.warnings) == 5


# -- objects ---------------------------------------------------------------------------------------------


def _inside(text, pts):
    scene = polyprims.loads(text)
    assert len(scene.objects) == 1
    return scene.objects[0].inside(np.asarray(pts, dtype=np.float64))


def test_primitives_against_analytic_truth():
    rng = np.random.default_rng(3)
    p = rng.uniform(-2, 2, (5000, 3))
    x, y, z = p.T
    cases = {
        "sphere { <0.5, 0, 0>, 1 }": (x - 0.5) ** 2 + y**2 + z**2 < 1,
        "box { <1, 1, 1>, <-1, -0.5, 0> }": (np.abs(x) < 1) & (y > -0.5) & (y < 1) & (z > 0) & (z < 1),
        "torus { 1, 0.3 }": (np.hypot(x, z) - 1) ** 2 + y**2 < 0.09,
        "cylinder { <0, -1, 0>, <0, 1, 0>, 0.5 }": (x * x + z * z < 0.25) & (np.abs(y) < 1),
        "cylinder { <0, -1, 0>, <0, 1, 0>, 0.5 open }": (x * x + z * z < 0.25) & (np.abs(y) < 1),
        "cone { <0, 0, 0>, 1, <0, 0, 1>, 0 }": (np.hypot(x, y) < 1 - z) & (z > 0) & (z < 1),
        "plane { <0, 2, 0>, 0.5 }": y < 0.5,
        "quadric { <1, 1, 0>, <0, 0, 0>, <0, 0, 0>, -1 }": x * x + y * y < 1,
        "polynomial { 4, xyz(4,0,0): 1, xyz(0,4,0): 1, xyz(0,0,4): 1, xyz(0,0,0): -1 }": x**4 + y**4 + z**4 < 1,
        "sphere { 0, 1 scale <2, 1, 1> translate x rotate 90*y }": ((z + 1) / 2) ** 2 + y**2 + x**2 < 1,
        "difference { sphere { 0, 1.5 } sphere { 0, 1 } box { 0, 2 } }": (np.sum(p * p, axis=1) < 2.25)
        & (np.sum(p * p, axis=1) > 1)
        & ~np.all(p > 0, axis=1),
        "sphere { 0, 1.5 clipped_by { plane { x, 0 } } }": (np.sum(p * p, axis=1) < 2.25) & (x < 0),
        "intersection { sphere { 0, 1.5 } plane { y, 0 inverse } }": (np.sum(p * p, axis=1) < 2.25) & (y > 0),
    }
    for text, truth in cases.items():
        keep = np.abs(np.sum(p * p, axis=1) - 1) > 1e-6  # nothing lands on a surface in practice
        np.testing.assert_array_equal(_inside(text, p)[keep], truth[keep], err_msg=text)


def test_object_kinds_and_pov_values():
    scene = polyprims.loads("""
        poly { 2, <1 0 0 0 1 0 0 1 0 0 -1> }
        cubic { <1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0, 0, -1> }
        quartic { <1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
                   1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, -1> sturm }
        torus { 2, 0.5 }
        box { -1, 1 }
    """)
    kinds = [(o.kind, o.order) if isinstance(o, Poly) else o.op for o in scene.objects]
    assert kinds == [("poly", 2), ("cubic", 3), ("quartic", 4), ("quartic", 4), "intersection"]
    assert scene.objects[0].pov_values() == [1, 0, 0, 0, 1, 0, 0, 1, 0, -1]  # "0 -1" is one value
    assert scene.objects[2].sturm and scene.objects[3].source == "torus"
    assert isinstance(scene.objects[4], CSG) and len(scene.objects[4].children) == 6


# -- bad input ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, where, words",
    [
        ("sphere { 0, 1", (1, 14), "missing '}'"),
        ("union { sphere { 0, 1 } ", (1, 25), "missing '}'"),
        ("sphere { 0, 1 } }", (1, 17), "expected an object"),
        ("quartic { <1, 2, 3> }", (1, 11), "quartic needs 35 coefficients, found 3"),
        ("poly { 1, <1, 2, 3, 4> }", (1, 8), "order of poly must be 2 to 35"),
        ("poly { 36, <1> }", (1, 8), "order of poly must be 2 to 35"),
        ("poly { 2.5, <1> }", (1, 8), "must be an integer"),
        ("polynomial { 2, xyz(3,0,0): 1 }", (1, 17), "does not fit"),
        ("object { Nope }", (1, 10), "undeclared object identifier 'Nope'"),
        ("sphere { Nope, 1 }", (1, 10), "undeclared identifier 'Nope'"),
        ("plane { <0, 0, 0>, 1 }", (1, 1), "degenerate plane normal"),
        ("#declare I = 0; #while (1) #declare I = I + 1; #end", (1, 18), "ran more than"),
        ("#macro R(A) R(A) #end R(1)", (1, 13), "macro recursion deeper than 200"),
        ("#if (1) sphere { 0, 1 }", (1, 2), "no matching #end"),
        ("#end", (1, 2), "#end without"),
        ('#error "stop here"', (1, 2), "#error: stop here"),
        ("#frobnicate 1", (1, 2), "unknown directive"),
        ("sphere { 0, 1 frobnicate }", (1, 15), "expected an object modifier"),
        ('#include "does_not_exist.inc"', (1, 2), "cannot find include file"),
        ("sphere { <1, 2, 3, 4>, 1 }", (1, 10), "3 components"),
        ("#declare sphere = 1;", (1, 10), "reserved word"),
        ("cylinder { 0, 0, 1 }", (1, 1), "end points coincide"),
        ("sphere { 0, sqrt(-1) }", (1, 1), "finite"),
    ],
)
def test_bad_input_is_one_located_error(text, where, words, monkeypatch):
    monkeypatch.setattr(Parser, "max_loop_iterations", 1000)  # the default 1e6 behaves the same, only slower
    err = error_of(text)
    assert words in err.message, str(err)
    assert (err.line, err.col) == where, str(err)


def test_include_loop_is_an_error(tmp_path):
    (tmp_path / "a.inc").write_text('#include "b.inc"\n')
    (tmp_path / "b.inc").write_text('#include "a.inc"\n')
    with pytest.raises(PovSyntaxError) as info:
        polyprims.load(tmp_path / "a.inc")
    assert "include loop" in info.value.message and info.value.filename.endswith(".inc")


def test_error_in_included_file_names_that_file(tmp_path):
    (tmp_path / "bad.inc").write_text("\n\n  quartic { <1> }\n")
    (tmp_path / "main.pov").write_text('#include "bad.inc"\n')
    with pytest.raises(PovSyntaxError) as info:
        polyprims.load(tmp_path / "main.pov")
    assert info.value.filename.endswith("bad.inc") and (info.value.line, info.value.col) == (3, 13)


def test_povray_available_helper_agrees_with_which():
    assert povray_available() == (shutil.which("povray") is not None)


def test_every_truncation_is_parsed_or_one_error():
    text = (Path(__file__).parent / "data" / "pov" / "csg.pov").read_text()
    for cut in np.linspace(0, len(text) - 1, 60).astype(int):
        try:
            polyprims.loads(text[:cut], filename="cut.pov")
        except PovSyntaxError as exc:
            assert exc.filename == "cut.pov" and exc.line >= 1


def test_file_io_directives_do_nothing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    scene = polyprims.loads(
        '#fopen F "out.txt" write\n#write(F, "x", 1, "\\n")\n#fclose F\n#read(F, V)\nsphere { 0, 1 }\n',
        filename="io.pov",
    )
    assert len(scene.objects) == 1 and list(tmp_path.iterdir()) == []
    assert any("io.pov:1:2: #fopen skipped" in w for w in scene.warnings)


def test_sdl_inside_function_and_nested_directives():
    s = symbols("""
        #declare Ball = sphere { 0, 1 }
        #declare A = inside(Ball, <0.5, 0, 0>) + 2 * inside(Ball, <1.5, 0, 0>);
        #declare B = #if (A) 10 #else 20 #end;
        #macro Opt(P, optional Q) #ifdef (Q) Q #else P #end #end
        #declare C = Opt(1, 7) + Opt(2, );
    """)
    assert s["A"] == 1 and s["B"] == 10 and s["C"] == 9


def test_declared_pigments_textures_and_colours_reach_the_shape():
    scene = polyprims.loads("""
        #declare Red = rgb <1, 0, 0>;
        #declare P = pigment { color Red filter 0.5 }
        #declare T = texture { pigment { rgbt <0, 1, 0, 0.25> } finish { phong 1 } }
        sphere { 0, 1 pigment { P } }
        sphere { 0, 1 texture { T } }
        sphere { 0, 1 pigment { checker Red, rgb 1 } }
        sphere { 0, 1 material { texture { pigment { Red } } interior { ior 1.5 } } }
    """)
    assert [o.pigment for o in scene.objects] == [(1, 0, 0, 0.5, 0), (0, 1, 0, 0, 0.25), None, (1, 0, 0, 0, 0)]


def test_declare_overwrites_where_found_local_creates_locally():
    s = symbols("""
        #declare G = 1;
        #macro Count(N)
          #local I = 0;
          #while (I < N) #declare I = I + 1; #end  // updates the macro's local I
          #declare G = G + I;                     // updates the global G
          #local G = 100;                         // a new local G, gone after the macro
          #for (J, 1, 2) #end
        #end
        Count(3)
    """)
    assert s["G"] == 4 and "I" not in s and "J" not in s


def test_inverse_and_difference_follow_povray_with_clipped_operands():
    # POV-Ray inverts a clipped shape but keeps its clipping; difference inverts its later operands that way
    rng = np.random.default_rng(9)
    p = rng.uniform(-2, 2, (4000, 3))
    r2 = np.sum(p * p, axis=1)
    x, y, z = p.T
    cases = {
        "difference { sphere { 0, 1.5 } sphere { 0, 1 clipped_by { plane { x, 0 } } } }": (r2 < 2.25)
        & (r2 > 1)
        & (x < 0),
        "sphere { 0, 1 clipped_by { plane { x, 0 } } inverse }": (r2 > 1) & (x < 0),
        "union { sphere { 0, 1 clipped_by { plane { x, 0 } } } sphere { 0, 0.5 } inverse }": (r2 > 1)
        & (x < 0)
        & (r2 > 0.25),
        "cylinder { -y, y, 0.5 open inverse }": ~((x * x + z * z < 0.25) & (np.abs(y) < 1)),
        "cylinder { -y, y, 0.5 open clipped_by { plane { x, 0 } } inverse }": ~(
            (x * x + z * z < 0.25) & (np.abs(y) < 1)
        )
        & (x < 0),
        "difference { box { -1.5, 1.5 } cylinder { -2*y, 2*y, 0.5 open } }": np.all(np.abs(p) < 1.5, axis=1)
        & ~((x * x + z * z < 0.25) & (np.abs(y) < 2)),
    }
    for text, truth in cases.items():
        np.testing.assert_array_equal(_inside(text, p), truth, err_msg=text)


def test_arrays_of_objects():
    scene = polyprims.loads("""
        #declare Parts = array[3] { sphere { 0, 1 }, torus { 1, 0.2 }, box { -1, 1 } }
        #declare I = 0;
        union { #while (I < 3) object { Parts[I] translate 3 * I * x } #declare I = I + 1; #end }
        object { Parts[2] scale 0.5 }
    """)
    assert len(scene.objects) == 2 and len(scene.objects[0].children) == 3
    assert scene.objects[1].inside([[0.4, 0.4, 0.4], [0.6, 0, 0]]).tolist() == [True, False]


def test_error_inside_a_macro_names_the_call():
    err = error_of("#macro Bad(N)\n  quartic { <N> }\n#end\n\nBad(1)\n")
    assert (err.line, err.col) == (2, 13)
    assert "quartic needs 35 coefficients, found 1 (in macro Bad called at t.pov:5:1)" in err.message
