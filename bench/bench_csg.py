"""CSG cost: polyprims' tree layer against the bare manifold3d boolean, and remeshing after one leaf changes.

Run: ``.venv/bin/python bench/bench_csg.py [--step 0.02] [--repeat 7]``. Two linked tori (R = 1, r = 0.3,
about 150k triangles each at step 0.015) are meshed once by the mesher; then, side by side in one run and
interleaved, for union, intersection and difference:

- *bare from arrays*: ``Manifold(Mesh64(...))`` for both meshes, the boolean, ``to_mesh64`` and the NumPy
  arrays out (what any caller of manifold3d pays for two meshes);
- *bare boolean*: the boolean and ``to_mesh64`` on Manifolds built beforehand;
- *polyprims*: :func:`polyprims.meshing.csg.mesh_tree` with the two leaves in its cache (so no leaf is meshed):
  tree walk, the boolean, per-face sources, dropping nothing, exact gradient normals, the Mesh.

Then a tree of five leaves (the two tori and three spheres) is meshed from scratch and again after one
sphere moved. Prints the tables (medians) and writes them to ``bench/results/csg.md``.
"""

import argparse
import os
import sys
import time
from functools import partial

import manifold3d
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from polyprims.meshing import csg  # noqa: E402
from polyprims.meshing.leafcache import LeafCache  # noqa: E402
from polyprims.polynomial import Polynomial  # noqa: E402
from polyprims.shapes import CSG, Poly  # noqa: E402

OPS = {
    "union": manifold3d.OpType.Add,
    "intersection": manifold3d.OpType.Intersect,
    "difference": manifold3d.OpType.Subtract,
}


def torus(big=1.0, small=0.3):
    s = Polynomial.from_terms({(2, 0, 0): 1, (0, 2, 0): 1, (0, 0, 2): 1, (0, 0, 0): big**2 - small**2})
    q = Polynomial.from_terms({(2, 0, 0): 4 * big**2, (0, 0, 2): 4 * big**2})
    return Poly(s * s - q, "quartic")


def sphere(radius, centre):
    return Poly.from_pov("quadric", [1, 1, 1, 0, 0, 0, 0, 0, 0, -(radius**2)]).translated(centre)


def bare_from_arrays(meshes, op):
    mans = [
        manifold3d.Manifold(
            manifold3d.Mesh64(np.ascontiguousarray(m.vertices), np.ascontiguousarray(m.faces, dtype=np.uint64))
        )
        for m in meshes
    ]
    out = manifold3d.Manifold.batch_boolean(mans, OPS[op]).to_mesh64()
    return np.array(out.vert_properties)[:, :3], np.array(out.tri_verts, dtype=np.int64)


def bare_boolean(mans, op):
    out = manifold3d.Manifold.batch_boolean(mans, OPS[op]).to_mesh64()
    return np.array(out.vert_properties)[:, :3], np.array(out.tri_verts, dtype=np.int64)


def accuracy_table():
    """Volumes of analytic CSG cases against their exact values, at two resolutions over [-2, 2]³."""

    def box(lo, hi):
        return CSG(
            "intersection",
            [
                Poly.from_pov("plane", [*n, d])
                for n, d in (
                    ((-1, 0, 0), -lo[0]),
                    ((1, 0, 0), hi[0]),
                    ((0, -1, 0), -lo[1]),
                    ((0, 1, 0), hi[1]),
                    ((0, 0, -1), -lo[2]),
                    ((0, 0, 1), hi[2]),
                )
            ],
        )

    ball = 4 / 3 * np.pi
    lens = np.pi * 5 / 12  # two unit balls, centres 1 apart
    r = 1.2
    cap = np.pi * (r - 1) ** 2 * (3 * r - (r - 1)) / 3
    cases = [
        ("sphere ∪ sphere", CSG("union", [sphere(1, (0, 0, 0)), sphere(1, (1, 0, 0))]), 2 * ball - lens, 0),
        (
            "sphere ∩ box (an octant)",
            CSG("intersection", [sphere(1, (0, 0, 0)), box((0, 0, 0), (2, 2, 2))]),
            ball / 8,
            0,
        ),
        (
            "box − sphere r = 1.2 (a frame)",
            CSG("difference", [box((-1, -1, -1), (1, 1, 1)), sphere(r, (0, 0, 0))]),
            8 - (4 / 3 * np.pi * r**3 - 6 * cap),
            5,
        ),
        ("torus ∩ {x < 0}", CSG("intersection", [torus(), Poly.from_pov("plane", [1, 0, 0, 0])]), np.pi**2 * 0.09, 0),
        ("torus ∩ {y < 0}", CSG("intersection", [torus(), Poly.from_pov("plane", [0, 1, 0, 0])]), np.pi**2 * 0.09, 1),
    ]
    rows = [
        "Analytic volumes over [-2, 2]³ (manifold3d genus: 1 - χ/2):",
        "",
        "| case | resolution | exact volume | mesh volume | relative error | genus (expected) | status |",
        "|---|---|---|---|---|---|---|",
    ]
    for res in (64, 128):
        for name, shape, exact, genus in cases:
            m = csg.mesh_tree(shape, ((-2, -2, -2), (2, 2, 2)), res, cache=LeafCache())
            rows.append(
                f"| {name} | {res} | {exact:.6f} | {m.volume():.6f} | {abs(m.volume() / exact - 1):.2e} | "
                f"{m.stats['genus']} ({genus}) | {m.to_manifold().status().name} |"
            )
    return rows


def median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--step", type=float, default=0.015, help="grid step (0.015 gives ~150k triangles a torus)")
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results", "csg.md"))
    args = parser.parse_args(argv)

    a = torus()
    b = torus().rotated((90, 0, 0)).translated((0.5, 0.0, 0.0))  # linked with a, the tubes cross twice
    bounds = ((-1.4, -1.4, -1.4), (1.9, 1.4, 1.4))
    span = max(hi - lo for lo, hi in zip(*bounds, strict=True))
    resolution = int(round(span / args.step)) + 1
    cache = LeafCache(max_bytes=4 << 30)
    lines = []

    t0 = time.perf_counter()
    warm = csg.mesh_tree(CSG("union", [a, b]), bounds, resolution, cache=cache)
    t_first = time.perf_counter() - t0
    leaves = [entry.mesh for entry in cache.values()]
    tri = [len(m.faces) for m in leaves]
    mans = [entry.manifold for entry in cache.values()]
    lines.append(
        f"Two linked tori R = 1, r = 0.3 at grid step {args.step} (resolution {resolution} over "
        f"{bounds}): {tri[0]:,} and {tri[1]:,} triangles. Meshing both leaves the first time: "
        f"{t_first:.2f} s (of which leaves {warm.stats['time']['leaves']:.2f} s). Medians of {args.repeat}, "
        f"interleaved, one process, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} "
        f"at the start."
    )
    lines.append("")
    lines.append(
        "| operation | result triangles | bare from arrays (ms) | bare boolean (ms) | polyprims mesh_tree, "
        "leaves cached (ms) | polyprims / bare from arrays | polyprims / bare boolean |"
    )
    lines.append("|---|---|---|---|---|---|---|")
    for op in OPS:
        tree = CSG(op, [a, b])
        runs = {"arrays": [], "boolean": [], "ours": []}
        result = None
        for _ in range(args.repeat):
            runs["arrays"].append(median_time(partial(bare_from_arrays, leaves, op), 1))
            runs["boolean"].append(median_time(partial(bare_boolean, mans, op), 1))
            t0 = time.perf_counter()
            result = csg.mesh_tree(tree, bounds, resolution, cache=cache)
            runs["ours"].append(time.perf_counter() - t0)
            assert result.stats["leaves_meshed"] == 0
        med = {k: float(np.median(v)) for k, v in runs.items()}
        # ratios of runs adjacent in time (paired), robust to the machine's load drifting during the run
        paired = {k: float(np.median(np.divide(runs["ours"], runs[k]))) for k in ("arrays", "boolean")}
        lines.append(
            f"| {op} | {len(result.faces):,} | {1e3 * med['arrays']:.1f} | {1e3 * med['boolean']:.1f} | "
            f"{1e3 * med['ours']:.1f} | {paired['arrays']:.2f}x | {paired['boolean']:.2f}x |"
        )
    lines.append("")
    lines.append("Ratios are medians of the per-round ratios (each round runs the three side by side).")

    # remeshing after one leaf change
    spheres = [sphere(0.35, (x, 0.0, 0.0)) for x in (-1.0, 0.0, 1.5)]
    tree = CSG("difference", [CSG("union", [a, b]), *spheres])
    moved = CSG("difference", [CSG("union", [a, b]), *spheres[:2], sphere(0.35, (1.5, 0.1, 0.0))])
    scratch, remesh, counts = [], [], []
    for _ in range(max(3, args.repeat // 2)):
        fresh = LeafCache(max_bytes=4 << 30)
        t0 = time.perf_counter()
        csg.mesh_tree(tree, bounds, resolution, cache=fresh)
        scratch.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        again = csg.mesh_tree(moved, bounds, resolution, cache=fresh)
        remesh.append(time.perf_counter() - t0)
        counts.append(again.stats["leaves_meshed"])
    s, r = float(np.median(scratch)), float(np.median(remesh))
    lines.append("")
    lines.append(
        f"Tree `difference {{ union {{ torus torus }} sphere sphere sphere }}` (5 leaves), same grid; then "
        f"one sphere moved (leaves meshed again: {sorted(set(counts))})."
    )
    lines.append("")
    lines.append("| run | time (s) | ratio |")
    lines.append("|---|---|---|")
    lines.append(f"| from scratch (empty cache) | {s:.3f} | 1.00 |")
    lines.append(f"| after one leaf changed | {r:.3f} | {r / s:.2f} ({s / r:.1f}x faster) |")
    lines += [""] + accuracy_table()
    text = "\n".join(lines) + "\n"
    print(text)
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    with open(args.out, "w") as fh:
        fh.write("# CSG benchmark (bench/bench_csg.py)\n\n" + text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
