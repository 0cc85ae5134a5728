"""The command line: ``python -m polyprims info | classify | mesh | bench``.

All coordinates are POV-Ray's. Bad input (a POV syntax error, a malformed points file, bounds that do
not make a box, an unknown ``--object``) prints ``file:line:col: error: message`` (or
``polyprims: error: message`` where there is no file position) on stderr and exits with status 2,
never with a traceback.
"""

import argparse
import importlib.util
import sys
from pathlib import Path
from time import perf_counter

import numpy as np

from .errors import PolyprimsError, PovSyntaxError

__all__ = ["main"]


class _UsageError(Exception):
    """Bad command-line input without a file position."""


def _build_parser():
    p = argparse.ArgumentParser(
        prog="python -m polyprims", description="POV-Ray algebraic primitives: inspect, classify points, mesh."
    )
    sub = p.add_subparsers(dest="command", required=True)

    def scene_args(sp):
        sp.add_argument("file", help="POV-Ray scene (.pov/.inc)")
        sp.add_argument(
            "-I", "--include", action="append", default=[], metavar="DIR", help="extra #include folder (repeatable)"
        )
        sp.add_argument(
            "--time-limit", type=float, default=600.0, metavar="S", help="processor seconds the parse may use (600)"
        )
        sp.add_argument("--progress", action="store_true", help="report parsing progress on stderr")

    sp = sub.add_parser("info", help="list the objects, declarations and warnings of a scene")
    scene_args(sp)
    sp = sub.add_parser("classify", help='print "1" (inside) or "0" for each point of a file')
    scene_args(sp)
    sp.add_argument("--object", metavar="NAME", help="a #declare'd object (default: union of all top-level objects)")
    sp.add_argument("--points", required=True, metavar="PTS.txt", help='points file, one "x y z" a line')
    sp = sub.add_parser("mesh", help="mesh a scene object and write .ply, .obj or .stl")
    scene_args(sp)
    sp.add_argument("--object", metavar="NAME", help="a #declare'd object (default: union of all top-level objects)")
    sp.add_argument(
        "--bounds",
        nargs=6,
        type=float,
        metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"),
        help="meshing box (default: the object's own finite bounds; for an infinite object the box of the "
        "scene's finite objects grown by 10 %% and reaching its planes)",
    )
    sp.add_argument(
        "--resolution",
        type=int,
        default=None,
        help="grid nodes along the longest side (default 128; with --tolerance the start grid, chosen for the shape)",
    )
    sp.add_argument(
        "--tolerance",
        type=float,
        default=None,
        metavar="T",
        help="largest distance of any mesh point to the exact surface (POV units): adaptive, certified meshing",
    )
    sp.add_argument("-o", "--output", required=True, metavar="OUT", help="output file: .ply, .obj or .stl")
    sub.add_parser(
        "bench", help="run the mesher benchmark (bench/bench_mesher.py of the repository; its options pass on)"
    )
    return p


def _load(args):
    from .pov import load

    def report(p):
        print(f"parsing: {p.seconds:.1f} s, {p.tokens} tokens, {p.filename}:{p.line}", file=sys.stderr, flush=True)

    progress = report if args.progress else None
    return load(args.file, include_path=tuple(args.include), time_limit=args.time_limit, progress=progress)


def _pick(scene, name, filename):
    from .shapes import CSG

    if name is not None:
        if name not in scene.declared:
            known = ", ".join(sorted(scene.declared)) or "none"
            raise _UsageError(f"{filename}: no declared object named {name!r} (declared objects: {known})")
        return scene.declared[name]
    if not scene.objects:
        raise _UsageError(f"{filename}: the scene has no top-level polynomial objects (use --object NAME)")
    if len(scene.objects) == 1:
        return scene.objects[0]
    return CSG("union", [o.copy() for o in scene.objects])


def _describe(shape, indent=0):
    from .shapes import Poly

    pad = "  " * indent
    flags = "".join(
        [
            " inverse" if shape.inverse else "",
            " sturm" if getattr(shape, "sturm", False) else "",
            f" clipped_by[{len(shape.clipped_by)}]" if shape.clipped_by else "",
            " bounded_by" if shape.bounded_by is not None else "",
        ]
    )
    if isinstance(shape, Poly):
        src = f" (from {shape.source})" if shape.source else ""
        lines = [f"{pad}{shape.kind} order {shape.order}{src}{flags}: {shape.polynomial.equation()}"]
    else:
        lines = [f"{pad}{shape.op}{flags}"]
        for child in shape.children:
            lines.extend(_describe(child, indent + 1))
    return lines


def _bounds_text(shape):
    b = shape.finite_bounds()
    if b is None:
        return "infinite"
    lo, hi = (np.asarray(v, dtype=np.float64) for v in b)
    return "<{:g}, {:g}, {:g}> to <{:g}, {:g}, {:g}>".format(*lo, *hi)


def _cmd_info(args, out):
    scene = _load(args)
    out.write(
        f"{args.file}: {len(scene.objects)} object(s), {len(scene.declared)} declared object(s), "
        f"{len(scene.warnings)} warning(s)\n"
    )
    for i, shape in enumerate(scene.objects):
        name = f" {shape.name}" if shape.name else ""
        out.write(f"object {i}{name}: bounds {_bounds_text(shape)}\n")
        out.write("\n".join(_describe(shape, 1)) + "\n")
    if scene.declared:
        out.write("declared:\n")
        for name, shape in scene.declared.items():
            kind = shape.kind if hasattr(shape, "kind") else shape.op
            out.write(f"  {name}: {kind}, {len(shape.leaves())} leaf/leaves, bounds {_bounds_text(shape)}\n")
    for w in scene.warnings:
        out.write(f"warning: {w}\n")
    return 0


def _read_points(path):
    try:
        with open(path) as fh:
            lines = fh.read().splitlines()
    except OSError as exc:
        raise PovSyntaxError(f"cannot read points file: {exc.strerror}", path, 0, 0) from None
    rows = [(n, ln.split("#", 1)[0].split()) for n, ln in enumerate(lines, 1)]
    rows = [(n, parts) for n, parts in rows if parts]
    for n, parts in rows:
        if len(parts) != 3:
            raise PovSyntaxError(f'expected "x y z" (3 numbers), found {len(parts)} field(s)', path, n, 1)
    try:
        pts = np.array([parts for _, parts in rows], dtype=np.float64).reshape(-1, 3)
    except ValueError:
        for n, parts in rows:
            for field in parts:
                try:
                    float(field)
                except ValueError:
                    col = lines[n - 1].find(field) + 1
                    raise PovSyntaxError(f"not a number: {field!r}", path, n, col) from None
        raise
    if not np.all(np.isfinite(pts)):
        bad = int(np.argmax(~np.all(np.isfinite(pts), axis=1)))
        raise PovSyntaxError("coordinates must be finite", path, rows[bad][0], 1)
    return pts


def _cmd_classify(args, out):
    scene = _load(args)
    shape = _pick(scene, args.object, args.file)
    pts = _read_points(args.points)
    inside = shape.inside(pts)
    if len(inside):
        out.write("\n".join(np.where(inside, "1", "0")) + "\n")
    return 0


def _cmd_mesh(args, out):
    from .extents import finite_box, scene_box
    from .meshing import mesh

    if not args.output.lower().endswith((".ply", ".obj", ".stl")):
        raise _UsageError(f"output file must end in .ply, .obj or .stl, got {args.output!r}")
    scene = _load(args)
    shape = _pick(scene, args.object, args.file)
    bounds = None
    if args.bounds is not None:
        b = np.array(args.bounds, dtype=np.float64).reshape(2, 3)
        if not np.all(np.isfinite(b)) or np.any(b[1] <= b[0]):
            raise _UsageError("--bounds must be finite with X0 < X1, Y0 < Y1 and Z0 < Z1")
        bounds = (tuple(b[0]), tuple(b[1]))
    elif finite_box(shape) is None:  # a ground plane, say: the rule the Blender import follows too
        box = scene_box(scene.objects, camera=getattr(scene, "camera", None))
        bounds = (box.lo, box.hi)
        out.write(f"note: {args.object or 'the scene'} is infinite; meshed within {box.describe()} (--bounds)\n")
    if args.tolerance is not None and not (np.isfinite(args.tolerance) and args.tolerance > 0):
        raise _UsageError(f"--tolerance must be a positive number, got {args.tolerance!r}")
    progress = _Progress(args.stderr)
    try:
        m = mesh(shape, bounds=bounds, resolution=args.resolution, tolerance=args.tolerance, progress=progress)
    finally:
        progress.close()
    try:
        m.write(args.output)
    except OSError as exc:
        raise _UsageError(f"cannot write {args.output}: {exc.strerror}") from None
    out.write(f"{args.output}: {len(m.vertices)} vertices, {len(m.faces)} faces\n")
    if args.tolerance is not None and m.stats["tolerance"] is not None:
        bound, sampled = m.stats["max_deviation"], m.stats["max_deviation_sampled"]
        out.write(
            f"deviation: certified {'not met' if bound is None else f'<= {bound:g}'}"
            + ("" if sampled is None else f", sampled {sampled:.3g}")
            + "\n"
        )
    for msg in m.stats["messages"]:
        out.write(f"note: {msg}\n")
    return 0


class _Progress:
    """Progress lines on stderr for meshing that takes more than a second (at most two a second)."""

    def __init__(self, stream):
        self.stream = stream
        self.start = self.last = perf_counter()
        self.shown = False

    def __call__(self, fraction, message):
        """Show ``fraction`` (0..1) and ``message`` once a second has passed, then at most every half second."""
        now = perf_counter()
        if now - self.start < 1.0 or now - self.last < 0.5:
            return
        self.last = now
        self.shown = True
        self.stream.write(f"\r{100 * fraction:3.0f}% {message[:60]:<60}")
        self.stream.flush()

    def close(self):
        """End the progress line (when one was shown)."""
        if self.shown:
            self.stream.write("\n")


#: The mesher benchmark of the repository (absent from an installed extension or wheel).
BENCH = Path(__file__).resolve().parent.parent / "bench" / "bench_mesher.py"


def _cmd_bench(args, out):
    if not BENCH.is_file():
        raise _UsageError(f"the benchmarks live in the repository's bench/ folder, not found here ({BENCH.parent})")
    spec = importlib.util.spec_from_file_location("bench_mesher", BENCH)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    return int(bench.main(args.args) or 0)


def main(argv=None, *, stdout=None, stderr=None):
    """Run the command line.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).
    stdout, stderr : file, optional, keyword-only
        Streams for output and error messages (default the process's).

    Returns
    -------
    int
        Exit status: 0 on success, 2 on bad input.
    """
    out = stdout or sys.stdout
    err = stderr or sys.stderr
    parser = _build_parser()
    try:
        args, extra = parser.parse_known_args(argv)
        if extra and args.command != "bench":
            parser.parse_args(argv)  # reports the unknown arguments and exits
        args.args = extra
        args.stderr = err
    except SystemExit as exc:
        return int(exc.code or 0)
    handlers = {"info": _cmd_info, "classify": _cmd_classify, "mesh": _cmd_mesh, "bench": _cmd_bench}
    try:
        return handlers[args.command](args, out)
    except PovSyntaxError as exc:
        err.write(f"{exc}\n")
    except (PolyprimsError, _UsageError) as exc:
        err.write(f"polyprims: error: {exc}\n")
    except OSError as exc:
        if isinstance(exc, BrokenPipeError):  # the reader (e.g. `| head`) went away: not an error of ours
            sys.stdout = None
            return 0
        err.write(f"polyprims: error: {exc.strerror or exc}: {exc.filename or ''}\n")
    return 2
