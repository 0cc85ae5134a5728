"""Fuzzing the SDL reader: random token soups and mutated scenes only ever raise the project's own errors.

Any outcome is allowed except an exception that is not a :class:`~polyprims.errors.PolyprimsError`
(PovSyntaxError is one) or a hang; the parser's loop and time limits are lowered so a runaway input
is stopped quickly (the defaults behave the same, only later).
"""

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import polyprims
from polyprims.errors import PolyprimsError
from polyprims.pov.parser import Parser

DATA = Path(__file__).parent / "data" / "pov"
SEEDS = [p.read_text() for p in sorted(DATA.glob("*.pov"))] + [
    "#declare A = array[2] { 1, 2 } #declare B = A[1] + 1; sphere { 0, B }",
    '#macro M(X) sphere { X, 1 } #end M(<1, 2, 3>) #switch (1) #case (1) #debug "x" #break #end',
    "#for (I, 0, 3) torus { 1 + I, 0.2 rotate I*30*x } #end #while (0) #end",
]
VOCAB = [
    "sphere",
    "box",
    "cylinder",
    "cone",
    "torus",
    "poly",
    "cubic",
    "quartic",
    "quadric",
    "polynomial",
    "plane",
    "union",
    "intersection",
    "difference",
    "merge",
    "object",
    "translate",
    "rotate",
    "scale",
    "matrix",
    "transform",
    "inverse",
    "sturm",
    "open",
    "clipped_by",
    "bounded_by",
    "pigment",
    "texture",
    "rgb",
    "color",
    "xyz",
    "x",
    "y",
    "z",
    "pi",
    "camera",
    "blob",
    "array",
    "function",
    "sqrt",
    "vrotate",
    "concat",
    "str",
    "#declare",
    "#local",
    "#if",
    "#else",
    "#elseif",
    "#end",
    "#while",
    "#for",
    "#switch",
    "#case",
    "#range",
    "#break",
    "#macro",
    "#undef",
    "#ifdef",
    "#version",
    "#debug",
    "#error",
    "#include",
    "A",
    "B",
    "M",
    "{",
    "}",
    "(",
    ")",
    "<",
    ">",
    "[",
    "]",
    ",",
    ";",
    "=",
    "+",
    "-",
    "*",
    "/",
    "!",
    "?",
    ":",
    ".",
    "&",
    "|",
    "0",
    "1",
    "2",
    "-1",
    "0.5",
    "1e300",
    '"s"',
    '"shapes.inc"',
    "/*",
    "*/",
    "//",
    "#",
]


@pytest.fixture(autouse=True)
def small_limits(monkeypatch):
    monkeypatch.setattr(Parser, "max_loop_iterations", 2000)
    monkeypatch.setattr(Parser, "max_string_length", 10_000)


def parse_or_own_error(text):
    try:
        scene = polyprims.loads(text, filename="fuzz.pov", time_limit=2.0)
    except PolyprimsError as exc:
        assert str(exc)  # the message renders
        return None
    assert all(isinstance(w, str) for w in scene.warnings)
    return scene


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.sampled_from(VOCAB), max_size=60))
def test_token_soup(words):
    parse_or_own_error(" ".join(words))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    st.sampled_from(SEEDS),
    st.lists(
        st.tuples(st.integers(0, 3), st.floats(0, 1), st.floats(0, 1), st.sampled_from(VOCAB)), min_size=1, max_size=4
    ),
)
def test_mutated_scenes(seed, edits):
    text = seed
    for kind, a, b, word in edits:
        i = int(a * len(text))
        j = min(len(text), i + int(b * 40))
        if kind == 0:
            text = text[:i] + text[j:]  # delete a stretch
        elif kind == 1:
            text = text[:i] + " " + word + " " + text[i:]  # insert a token
        elif kind == 2:
            text = text[:j] + text[i:j] + text[j:]  # duplicate a stretch
        else:
            text = text[:i]  # truncate
    parse_or_own_error(text)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.text(alphabet=st.characters(codec="utf-8"), max_size=80))
def test_arbitrary_text(text):
    parse_or_own_error(text)


def test_unchanged_seeds_parse():
    for seed in SEEDS:
        assert parse_or_own_error(seed) is not None
