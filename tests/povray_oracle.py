"""Real POV-Ray as a test oracle: its SDL ``inside()`` on many points, and tiny renders.

Each call runs ``povray +W1 +H1 -D -GA`` once, headless, in a temporary folder (POV-Ray's I/O
restrictions allow writing there), for any number of objects and points, so tests stay fast.

Functions
---------
povray_available() -> bool
povray_inside(object_sdl, points, include_path=(), prelude="") -> bool array (N,) or (K, N)
povray_render(scene_sdl, width=32, height=24, include_path=()) -> uint8 array (height, width, 3)
povray_values(prelude, expressions, include_path=()) -> float array (K, 5)
"""

import os
import shutil
import subprocess
import tempfile

import numpy as np

__all__ = ["povray_available", "povray_inside", "povray_render", "povray_values", "POVRAY_SKIP_REASON"]

POVRAY_SKIP_REASON = "POV-Ray (the povray executable) is not installed; the POV-Ray oracle tests need it"


def povray_available():
    """Tell whether a ``povray`` executable is on PATH."""
    return shutil.which("povray") is not None


def _run(scene, workdir, include_path, extra):
    path = os.path.join(workdir, "scene.pov")
    with open(path, "w") as fh:
        fh.write(scene)
    cmd = ["povray", "+I" + path, "-D", "-GA", "+GF"] + extra
    cmd += ["+L" + os.path.abspath(p) for p in include_path]
    proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=300)
    if proc.returncode != 0:  # run again with messages on to show POV-Ray's own error
        loud = subprocess.run(
            [c for c in cmd if c not in ("-GA", "+GF")], cwd=workdir, capture_output=True, text=True, timeout=300
        )
        raise RuntimeError(f"povray failed ({proc.returncode}):\n{loud.stderr[-1500:]}")
    return proc


def points_near(shape, rng, n):
    """Return ``n`` points drawn uniformly in ``shape``'s finite box grown by a tenth (and 1e-3) on every side.

    None of them (an empty (0, 3) array) when the shape has no finite box.
    """
    box = shape.finite_bounds()
    if box is None:
        return np.zeros((0, 3))
    lo, hi = (np.asarray(b, dtype=np.float64) for b in box)
    pad = 0.1 * (hi - lo) + 1e-3
    return rng.uniform(lo - pad, hi + pad, (n, 3))


def povray_inside(object_sdl, points, include_path=(), prelude="", object_preludes=None):
    """POV-Ray's ``inside(object, point)`` for every object and point, in one POV-Ray run.

    Parameters
    ----------
    object_sdl : str or list of str
        Object statements, e.g. ``"sphere { 0, 1 }"`` or ``"object { Torus_1 }"``.
    points : array_like, shape (N, 3)
        POV coordinates.
    include_path : sequence of str
        Folders passed to POV-Ray as ``+L``.
    prelude : str
        SDL placed before the objects (``#include`` lines, declarations).
    object_preludes : list of str, optional
        SDL placed right before each object's declaration (objects are copied when declared, so
        several scenes can be included one after the other in one run).

    Returns
    -------
    ndarray of bool
        Shape (N,) for one object string, (K, N) for a list of K.
    """
    single = isinstance(object_sdl, str)
    objects = [object_sdl] if single else list(object_sdl)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    lines = ["#version 3.7;", prelude]
    for k, sdl in enumerate(objects):
        if object_preludes is not None:
            lines.append(object_preludes[k])
        lines.append(f"#declare PP_Obj{k} =\n{sdl}\n")
    lines.append(f"#declare PP_N = {len(pts)};")
    lines.append(f"#declare PP_P = array[{max(len(pts), 1)}] {{")
    lines.append(",\n".join(f"<{p[0]!r}, {p[1]!r}, {p[2]!r}>" for p in pts.tolist()) if len(pts) else "<0,0,0>")
    lines.append("}")
    lines.append('#fopen PP_F "inside.txt" write')
    for k in range(len(objects)):
        lines.append("#declare PP_I = 0;")
        lines.append(
            f"#while (PP_I < PP_N) #write(PP_F, str(inside(PP_Obj{k}, PP_P[PP_I]), 0, 0)) "
            "#declare PP_I = PP_I + 1; #end"
        )
        lines.append('#write(PP_F, "\\n")')
    lines.append("#fclose PP_F")
    with tempfile.TemporaryDirectory(prefix="polyprims-pov-") as tmp:
        _run("\n".join(lines) + "\n", tmp, include_path, ["+W1", "+H1", "-F", "+Q0"])  # (the parse is all we need)
        with open(os.path.join(tmp, "inside.txt")) as fh:
            rows = fh.read().split("\n")[: len(objects)]
    result = np.array([[c == "1" for c in row] for row in rows], dtype=bool).reshape(len(objects), len(pts))
    return result[0] if single else result


def povray_render(scene_sdl, width=32, height=24, include_path=()):
    """Render a scene with POV-Ray (no anti-aliasing) and return its pixels.

    Returns
    -------
    ndarray of uint8, shape (height, width, 3)
    """
    with tempfile.TemporaryDirectory(prefix="polyprims-pov-") as tmp:
        _run(scene_sdl, tmp, include_path, [f"+W{width}", f"+H{height}", "-A", "+FP", "+Oimage.ppm"])
        with open(os.path.join(tmp, "image.ppm"), "rb") as fh:
            data = fh.read()
    # binary PPM: "P6 <w> <h> <maxval>" (with possible '#' comment lines) then one whitespace and the bytes
    fields, pos = [], 0
    while len(fields) < 4:
        while data[pos : pos + 1].isspace():
            pos += 1
        if data[pos : pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while not data[end : end + 1].isspace():
            end += 1
        fields.append(data[pos:end])
        pos = end
    pos += 1
    w, h, maxval = int(fields[1]), int(fields[2]), int(fields[3])
    dtype = np.uint8 if maxval <= 255 else np.dtype(">u2")
    pixels = np.frombuffer(data[pos:], dtype=dtype)[: w * h * 3].reshape(h, w, 3)
    if maxval != 255:
        pixels = (pixels.astype(np.float64) * 255.0 / maxval).round().astype(np.uint8)
    return pixels


def povray_values(prelude, expressions, include_path=()):
    """POV-Ray's values of SDL expressions, each written after ``prelude`` in one POV-Ray run.

    Parameters
    ----------
    prelude : str
        SDL run first (declarations, includes).
    expressions : list of str
        Float or vector expressions; each is promoted to 5 components (a float fills all five).

    Returns
    -------
    ndarray of float, shape (K, 5)
    """
    lines = ["#version 3.7;", prelude, '#fopen PP_F "values.txt" write']
    lines += [f'#write(PP_F, vstr(5, <1, 1, 1, 1, 1> * ({e}), ",", 0, 17), "\\n")' for e in expressions]
    lines.append("#fclose PP_F")
    with tempfile.TemporaryDirectory(prefix="polyprims-pov-") as tmp:
        _run("\n".join(lines) + "\n", tmp, include_path, ["+W1", "+H1", "-F", "+Q0"])  # (the parse is all we need)
        with open(os.path.join(tmp, "values.txt")) as fh:
            rows = fh.read().split()
    return np.array([[float(v) for v in row.split(",")] for row in rows]).reshape(len(expressions), 5)
