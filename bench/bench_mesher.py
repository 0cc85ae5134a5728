"""Mesher benchmark: what accuracy costs in time, beside the usual ways of meshing an implicit surface.

Run: ``.venv/bin/python bench/bench_mesher.py [--quick] [--no-memory]`` (``python -m polyprims bench`` runs this
file from a clone of the repository). It meshes a sphere, the torus R = 1, r = 0.3,
a singular surface (Kummer's quartic) and an order-7 surface (Chmutov's septic) at several
resolutions and solver settings, and in the same run

* *baseline*: NumPy grid evaluation (:meth:`Polynomial.evaluate_grid`) plus scikit-image's marching
  cubes with linear interpolation (float32 vertices scaled to world coordinates);
* *level_set*: manifold3d's ``Manifold.level_set`` with a tolerance (vertices refined onto the surface),
  at the same grid step, fed by a Python callback (so its time includes the callback's cost, as any
  user of it pays).

For each it reports the time (best of a few runs), triangles, the largest vertex error ``|f| / |grad f|``
and the chordal error (the same first-order distance at edge midpoints and interior points of every
triangle). It writes a markdown
table to ``bench/results/mesher.md`` and a log-log plot of error against time to
``bench/results/mesher.png``, and checks the targets on the torus at 151 nodes a side and the peak
memory of a quartic at 512 nodes a side (measured in a child process). Timings are ratios measured
side by side in one run on this machine; they are not assertions.
"""

import argparse
import json
import math
import subprocess
import sys
import time
from functools import partial
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from polyprims import presets  # noqa: E402
from polyprims.meshing.grid import grid_axes  # noqa: E402
from polyprims.meshing.leaf import mesh_leaf  # noqa: E402
from polyprims.polynomial import Polynomial  # noqa: E402

_RESULTS = Path(__file__).resolve().parent / "results"


def surfaces():
    """Return the benchmark surfaces: name -> (Polynomial, bounds)."""
    x, y, z = (Polynomial.from_terms({e: 1.0}) for e in ((1, 0, 0), (0, 1, 0), (0, 0, 1)))
    one = Polynomial.from_terms({(0, 0, 0): 1.0})

    def t7(t):
        return t**7 * 64.0 - t**5 * 112.0 + t**3 * 56.0 - t * 7.0

    big, small = 1.0, 0.3
    return {
        "sphere": ((x**2 + y**2 + z**2 - one).tight(), ((-1.2,) * 3, (1.2,) * 3)),
        "torus": (
            ((x**2 + y**2 + z**2 + one * (big**2 - small**2)) ** 2 - (x**2 + z**2) * (4 * big**2)).tight(),
            ((-1.5,) * 3, (1.5,) * 3),
        ),
        "kummer (singular)": (presets.get("KUMMER").polynomial, presets.get("KUMMER").bounds),
        "chmutov 7": ((t7(x) + t7(y) + t7(z) + one).tight(), ((-1.1,) * 3, (1.1,) * 3)),
    }


def _errors(poly, vertices, faces, bounds):
    """(max vertex error, max chordal error) as first-order distances |f| / |grad f| (world units).

    The chordal error is measured at every edge midpoint and at four interior points of every triangle
    (centroids alone understate it by about a quarter). Points lying on the box faces (the caps) are left out.
    """
    lo, hi = np.asarray(bounds[0], float), np.asarray(bounds[1], float)
    tol = 1e-9 * np.max(hi - lo)

    def dist(points):
        off_box = np.all((points > lo + tol) & (points < hi - tol), axis=1)
        p = points[off_box]
        if not len(p):
            return 0.0
        g = np.linalg.norm(poly.gradient(p), axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            d = np.abs(poly.evaluate(p)) / g
        d = d[np.isfinite(d)]
        return float(d.max()) if d.size else 0.0

    return dist(vertices), dist(_samples(vertices, faces))


_WEIGHTS = np.array([[3, 3, 0], [0, 3, 3], [3, 0, 3], [2, 2, 2], [4, 1, 1], [1, 4, 1], [1, 1, 4]], float) / 6
"""Barycentric samples of a triangle: the edge midpoints, the centroid and three points between it and the corners."""


def _samples(vertices, faces):
    """Return the sample points (F * 7, 3) where the chordal error is measured (edge midpoints, interior points)."""
    if not len(faces):
        return np.zeros((0, 3))
    return np.einsum("pk,fkd->fpd", _WEIGHTS, vertices[faces]).reshape(-1, 3)


def best_time(fn, repeat):
    """(best wall time of ``repeat`` calls of ``fn``, its last result)."""
    best, out = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def baseline(poly, bounds, resolution):
    """NumPy grid values + skimage marching cubes (linear interpolation): (vertices float64, faces)."""
    from skimage.measure import marching_cubes

    axes = grid_axes(bounds, resolution)
    values = poly.evaluate_grid(*axes)
    padded = np.pad(values.astype(np.float32), 1, constant_values=1.0)
    verts, faces, _, _ = marching_cubes(padded, 0.0)
    steps = np.array([a[1] - a[0] for a in axes])
    origin = np.array([a[0] for a in axes])
    return (verts.astype(np.float64) - 1.0) * steps + origin, faces


def level_set(poly, bounds, resolution):
    """manifold3d ``Manifold.level_set`` at the grid step, tolerance 1e-9 of the box: (vertices, faces)."""
    import manifold3d

    terms = [(c, i, j, k) for (i, j, k), c in poly.terms().items()]

    def sdf(x, y, z):
        return -sum(c * x**i * y**j * z**k for c, i, j, k in terms)

    axes = grid_axes(bounds, resolution)
    step = float(axes[0][1] - axes[0][0])
    box = [*bounds[0], *bounds[1]]
    man = manifold3d.Manifold.level_set(sdf, box, step, 0.0, 1e-9 * float(np.max(np.subtract(bounds[1], bounds[0]))))
    m = man.to_mesh64()
    return np.asarray(m.vert_properties, float)[:, :3], np.asarray(m.tri_verts, np.int64)


def run(*, resolutions=(41, 81, 151), solvers=("auto", "sturm", "closed"), level_set_max=81, repeat=3, log=print):
    """Measure every method; returns a list of row dicts.

    ``level_set`` (a Python callback per point) runs up to ``level_set_max`` nodes a side, and at every
    resolution for the torus (the target case).
    """
    rows = []

    def measure(name, poly, bounds, res, method, fn, repeat, **extra):
        t, out = best_time(fn, repeat)
        vertices, faces = (out.vertices, out.faces) if hasattr(out, "faces") else out
        ve, ce = _errors(poly, vertices, faces, bounds)
        if res is None:  # refine='auto': the resolution it ended at
            res, step = out.stats["resolution"], float(out.stats["step"][0])
        else:
            step = float(grid_axes(bounds, res)[0][1] - grid_axes(bounds, res)[0][0])
        row = dict(surface=name, resolution=res, step=step, method=method, time=t, triangles=len(faces))
        rows.append(row | dict(vertex_error=ve, chordal_error=ce) | {k: v(out) for k, v in extra.items()})
        log(_fmt(rows[-1]))

    polyprims_figures = dict(hidden=lambda m: m.stats["hidden_crossings"], stages=lambda m: m.stats["time"])
    for name, (poly, bounds) in surfaces().items():
        for res in resolutions:
            measure(
                name, poly, bounds, res, "baseline (numpy+skimage linear)", partial(baseline, poly, bounds, res), repeat
            )
            for solver in solvers:
                fn = partial(mesh_leaf, poly, bounds, res, solver=solver, refine="off")
                measure(name, poly, bounds, res, f"polyprims solver={solver}", fn, repeat, **polyprims_figures)
            if res <= level_set_max or name == "torus":
                measure(name, poly, bounds, res, "manifold3d level_set (tol)", partial(level_set, poly, bounds, res), 1)
        fn = partial(mesh_leaf, poly, bounds, resolutions[0])
        method = f"polyprims refine=auto from {resolutions[0]}"
        measure(name, poly, bounds, None, method, fn, 1, hidden=lambda m: m.stats["hidden_crossings"])
    return rows


def _fmt(r):
    return (
        f"{r['surface']:18s} {r['resolution']:4d} {r['method']:34s} {r['time'] * 1e3:9.1f} ms "
        f"{r['triangles']:8d} tri  vertex {r['vertex_error']:.1e}  chordal {r['chordal_error']:.1e}"
    )


def peak_memory_512(resolution=512):
    """(seconds, peak RSS in bytes, triangles) of meshing the torus quartic at ``resolution`` in a child process."""
    code = (
        "import json, resource, sys, time\n"
        f"sys.path.insert(0, {str(Path(__file__).resolve().parent)!r})\n"
        "from bench_mesher import surfaces, mesh_leaf\n"
        "p, b = surfaces()['torus']\n"
        "t = time.perf_counter()\n"
        f"m = mesh_leaf(p, b, {resolution}, refine='off')\n"
        "t = time.perf_counter() - t\n"
        "print(json.dumps([t, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024, len(m.faces),"
        " m.stats['max_vertex_error']]))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def targets(rows, *, repeat=7, log=print):
    """Measure the torus targets at 151 nodes a side, measured again side by side (interleaved, best of ``repeat``)."""
    poly, bounds = surfaces()["torus"]
    times = {"baseline": math.inf, "polyprims": math.inf, "no_scan": math.inf}
    for _ in range(repeat):
        t0 = time.perf_counter()
        baseline(poly, bounds, 151)
        times["baseline"] = min(times["baseline"], time.perf_counter() - t0)
        t0 = time.perf_counter()
        run_mesh = mesh_leaf(poly, bounds, 151, refine="off")
        elapsed = time.perf_counter() - t0
        if elapsed < times["polyprims"]:
            times["polyprims"], m = elapsed, run_mesh
        t0 = time.perf_counter()
        mesh_leaf(poly, bounds, 151, refine="off", scan_hidden=False)
        times["no_scan"] = min(times["no_scan"], time.perf_counter() - t0)
    ve, _ = _errors(poly, m.vertices, m.faces, bounds)
    ls = [r for r in rows if r["surface"] == "torus" and r["resolution"] == 151 and "level_set" in r["method"]]
    out = {
        "baseline_s": times["baseline"],
        "polyprims_s": times["polyprims"],
        "ratio_to_baseline": times["polyprims"] / times["baseline"],
        "vertex_error": ve,
        "no_scan_s": times["no_scan"],
        "no_scan_ratio": times["no_scan"] / times["baseline"],
        "stages": m.stats["time"],
    }
    if ls:
        out["level_set_s"] = ls[0]["time"]
        out["speedup_over_level_set"] = ls[0]["time"] / times["polyprims"]
    log(
        f"torus 151: polyprims {times['polyprims'] * 1e3:.1f} ms, baseline {times['baseline'] * 1e3:.1f} ms, "
        f"ratio {out['ratio_to_baseline']:.2f} (target <= 1.5; {out['no_scan_ratio']:.2f} without the hidden-crossing "
        f"scan); vertex error {ve:.1e} (target <= 1e-12)"
        + (
            f"; level_set {out['level_set_s']:.2f} s = {out['speedup_over_level_set']:.0f}x slower (target >= 20x)"
            if ls
            else ""
        )
    )
    return out


def write_results(rows, target, memory, directory=_RESULTS):
    """Markdown table, raw figures (JSON) and log-log plots (errors against time) into ``directory``."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    lines = [
        "# Mesher benchmark",
        "",
        "Measured side by side in one run (`python -m polyprims bench`); best of several runs, level_set once.",
        "Errors are first-order distances |f|/|∇f| in world units, at vertices and (chordal) at every edge "
        "midpoint and four interior points of every triangle, leaving out the cut caps on the box.",
        "",
        "| surface | nodes/side | step | method | time (ms) | triangles | vertex error | chordal error |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['surface']} | {r['resolution']} | {r['step']:.4g} | {r['method']} | "
            f"{r['time'] * 1e3:.1f} | {r['triangles']} | {r['vertex_error']:.1e} | {r['chordal_error']:.1e} |"
        )
    lines += [
        "",
        "## Targets (torus R = 1, r = 0.3 in [-1.5, 1.5]³, 151 nodes a side)",
        "",
        f"- time: polyprims {target['polyprims_s'] * 1e3:.1f} ms vs baseline {target['baseline_s'] * 1e3:.1f} ms:"
        f" ratio {target['ratio_to_baseline']:.2f} (target <= 1.5); without the hidden-crossing scan "
        f"(`scan_hidden=False`) {target['no_scan_s'] * 1e3:.1f} ms, ratio {target['no_scan_ratio']:.2f}",
        f"- vertex error: {target['vertex_error']:.1e} (target <= 1e-12; baseline about 2.5e-4)",
    ]
    if "level_set_s" in target:
        lines.append(
            f"- manifold3d level_set: {target['level_set_s']:.2f} s, "
            f"{target['speedup_over_level_set']:.0f}x slower than polyprims (target >= 20x)"
        )
    stages = ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in target["stages"].items())
    lines.append(f"- polyprims stages (fastest run): {stages}")
    if memory is not None:
        lines.append(
            f"- torus quartic at 512 nodes a side: {memory[0]:.1f} s, peak RSS {memory[1] / 2**30:.2f} GiB "
            f"(target < 4 GiB), {memory[2]} triangles, vertex error {memory[3]:.1e}"
        )
    lines += ["", "![error against time](mesher.png)", ""]
    (directory / "mesher.md").write_text("\n".join(lines), encoding="utf-8")
    plain = [{k: v for k, v in r.items()} for r in rows]
    (directory / "mesher.json").write_text(
        json.dumps({"rows": plain, "target": target, "memory_512": memory}, indent=1, default=float), encoding="utf-8"
    )

    try:
        import matplotlib
    except ImportError:
        print("matplotlib is not installed: no plot written")
        return directory / "mesher.md", None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(r["surface"] for r in rows))
    fig, axs = plt.subplots(2, len(names), figsize=(5 * len(names), 8.4), squeeze=False)
    for row, (key, label) in enumerate(
        (("vertex_error", "max vertex error |f|/|∇f|"), ("chordal_error", "max chordal error (edges, interior)"))
    ):
        for ax, name in zip(axs[row], names, strict=True):
            methods = list(dict.fromkeys(r["method"] for r in rows if r["surface"] == name))
            for method in methods:
                sel = [r for r in rows if r["surface"] == name and r["method"] == method]
                t = [r["time"] for r in sel]
                e = [max(r[key], 1e-17) for r in sel]
                ax.loglog(t, e, "o-" if len(sel) > 1 else "s", label=method)
                for r, ti, ei in zip(sel, t, e, strict=True):
                    ax.annotate(str(r["resolution"]), (ti, ei), fontsize=7, xytext=(3, 3), textcoords="offset points")
            ax.set_title(name)
            ax.set_xlabel("time (s)")
            ax.set_ylabel(label)
            ax.grid(True, which="both", alpha=0.3)
    axs[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(directory / "mesher.png", dpi=110)
    plt.close(fig)
    return directory / "mesher.md", directory / "mesher.png"


def main(argv=None):
    """Run the mesher benchmark; ``argv`` (optional) takes ``--quick`` and ``--no-memory``."""
    parser = argparse.ArgumentParser(prog="bench_mesher.py", description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer resolutions (41, 81) and repeats")
    parser.add_argument("--no-memory", action="store_true", help="skip the 512³ peak-memory run")
    parser.add_argument("--out", default=str(_RESULTS), help="directory for mesher.md and mesher.png")
    args = parser.parse_args([] if argv is None else argv)
    resolutions = (41, 81) if args.quick else (41, 81, 151)
    rows = run(resolutions=resolutions, repeat=2 if args.quick else 3)
    target = targets(rows, repeat=3 if args.quick else 7)
    memory = None
    if not args.no_memory:
        memory = peak_memory_512()
        print(f"torus at 512³: {memory[0]:.1f} s, peak RSS {memory[1] / 2**30:.2f} GiB, {memory[2]} triangles")
    md, png = write_results(rows, target, memory, args.out)
    print(f"wrote {md}" + (f" and {png}" if png else ""))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main(sys.argv[1:]))
