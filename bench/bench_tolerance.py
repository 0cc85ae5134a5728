"""Meshing to a tolerance against the uniform exact-vertex mesher that meets the same tolerance.

Run: ``.venv/bin/python bench/bench_tolerance.py [--surfaces torus,sphere] [--tolerances 1e-3,1e-4,1e-5]``.

For every surface and tolerance ``t`` (a fraction of the box's longest side):

- *uniform*: the first resolution whose true deviation is within ``t`` (the mesher's default options, every
  vertex exact). The true deviation is sampled at every edge midpoint and at an interior point of every
  triangle (:func:`polyprims.meshing.tolerance.sampling.sampled_deviation`, second-order accurate). The search starts
  from the chordal-error law (deviation falls with the square of the step), then steps the resolution up
  (or down) by 2% until it brackets the first one that meets ``t``. Memory budget 8 GiB and at most
  ``--max-resolution`` nodes a side; where no resolution within the budget meets ``t`` (Kummer's nodes: marching
  cubes' necks shrink only linearly with the step) the finest one tried is reported, marked so.
- *tolerance*: ``polyprims.mesh(shape, bounds, tolerance=t)``, its certified bound and the same sampled
  deviation.

The two timed runs of each case are side by side, interleaved, ``--repeat`` times (minimum reported). The
machine is shared: the load average is printed with every row. Writes ``bench/results/tolerance.md`` and an
accuracy-against-time plot ``bench/results/tolerance.png`` (true sampled deviation against time, log-log).
"""

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import polyprims  # noqa: E402
from polyprims import presets  # noqa: E402
from polyprims.meshing.tolerance.sampling import sampled_deviation  # noqa: E402
from polyprims.polynomial import Polynomial  # noqa: E402
from polyprims.shapes import CSG, Poly  # noqa: E402

X, Y, Z, ONE = (Polynomial.from_terms({k: 1.0}) for k in ((1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, 0)))
MAX_BYTES = 8 << 30


def _tight(p):
    return Polynomial(p.coeffs, max(p.degree, 1))


def surfaces():
    """Return the benchmark surfaces: name -> (shape, bounds)."""
    sphere = _tight(X**2 + Y**2 + Z**2 - ONE)
    torus = _tight((X**2 + Y**2 + Z**2 + ONE * (1 - 0.09)) ** 2 - (X**2 + Z**2) * 4.0)
    kummer = presets.get("KUMMER")
    return {
        "sphere": (Poly(sphere, "quadric"), ((-1.2,) * 3, (1.2,) * 3)),
        "torus": (Poly(torus, "quartic"), ((-1.5,) * 3, (1.5,) * 3)),
        "cylinder": (Poly(_tight(X**2 + Z**2 - ONE * 0.25), "quadric"), ((-1.0,) * 3, (1.0,) * 3)),
        "kummer": (Poly(kummer.polynomial, "quartic"), kummer.bounds),
        "sextic": (Poly(_tight(X**6 + Y**6 + Z**6 - ONE), "poly"), ((-1.2,) * 3, (1.2,) * 3)),
        "csg": (
            CSG("difference", [Poly(sphere, "quadric"), Poly(torus, "quartic").rotated((90, 0, 0))]),
            ((-1.2,) * 3, (1.2,) * 3),
        ),
    }


def deviation(m):
    """Measure the true deviation of a mesh (sampled; see the module docstring), world units."""
    return sampled_deviation(m) if len(m.faces) else 0.0


def uniform(shape, bounds, res):
    t0 = time.perf_counter()
    m = polyprims.mesh(shape, bounds=bounds, resolution=res, max_bytes=MAX_BYTES)
    return m, time.perf_counter() - t0


def first_meeting(shape, bounds, t, max_res, tried):
    """Find the first uniform resolution whose deviation is within ``t``: (resolution, met).

    ``tried`` collects (resolution, deviation, time, triangles) of every mesh made on the way.
    """

    def measure(res):
        m, dt = uniform(shape, bounds, res)
        d = deviation(m)
        tried.append((res, d, dt, len(m.faces)))
        return d

    res = 32
    d = measure(res)
    if d > t:
        res = min(max_res, int(np.ceil((res - 1) * np.sqrt(d / t))) + 1)
        d = measure(res)
    if d <= t:
        while res > 8:
            lower = max(8, int(res / 1.02))
            if lower == res or measure(lower) > t:
                return res, True
            res = lower
        return res, True
    while res < max_res:
        res = min(max_res, max(res + 1, int(np.ceil(res * 1.02))))
        if measure(res) <= t:
            return res, True
    return res, False


def run(names, rels, repeat, max_res):
    table, curves = [], {}
    for name in names:
        shape, bounds = surfaces()[name]
        size = float(np.max(np.subtract(bounds[1], bounds[0])))
        tried = curves.setdefault(name, {"uniform": [], "tolerance": []})["uniform"]
        for rel in rels:
            t = rel * size
            res, met = first_meeting(shape, bounds, t, max_res, tried)
            tu, ta = [], []
            for _ in range(repeat):
                um, dt = uniform(shape, bounds, res)
                tu.append(dt)
                t0 = time.perf_counter()
                am = polyprims.mesh(shape, bounds=bounds, tolerance=t)
                ta.append(time.perf_counter() - t0)
            ud, ad = deviation(um), deviation(am)
            curves[name]["tolerance"].append((rel, ad, min(ta), len(am.faces)))
            st = am.stats
            row = {
                "surface": name,
                "rel": rel,
                "t": t,
                "res": res,
                "met": met,
                "u_tri": len(um.faces),
                "u_time": min(tu),
                "u_dev": ud,
                "a_tri": len(am.faces),
                "a_time": min(ta),
                "a_dev": ad,
                "a_cert": st["max_deviation"],
                "uncert": st["uncertified_triangles"],
                "q20": st["min_angle_20"],
                "spread": (max(ta) - min(ta)) / min(ta),
                "load": os.getloadavg()[0],
                "time": st["time"],
            }
            table.append(row)
            print(_line(row), flush=True)
    return table, curves


def _line(r):
    cert = "not met" if r["a_cert"] is None else f"{r['a_cert'] / r['t']:.2f}t"
    return (
        f"| {r['surface']} | {r['rel']:g} | {r['res']}{'' if r['met'] else ' (finest tried; does not meet t)'} | "
        f"{r['u_tri']:,} | {r['u_time']:.2f} | {r['u_dev'] / r['t']:.2f}t | {r['a_tri']:,} | {r['a_time']:.2f} | "
        f"{cert} | {r['a_dev'] / r['t']:.3f}t | {r['uncert']} | {100 * r['q20']:.1f}% | "
        f"{r['a_tri'] / r['u_tri']:.2f}x | {r['a_time'] / r['u_time']:.2f}x | {r['load']:.1f} |"
    )


HEADER = (
    "| surface | t / box | uniform resolution | uniform triangles | uniform time (s) | uniform deviation | "
    "tolerance triangles | tolerance time (s) | certified bound | sampled deviation | uncertified | "
    "min angle >= 20° | triangles ratio | time ratio | load |\n|" + "---|" * 15
)


STAGES = (
    (("abandoned",), "start given up (necks too wide, grid too coarse)"),
    (("start",), "start mesh"),
    (("setup", "coarse"), "coarse remeshing"),
    (("levels", "subdivide"), "subdivision"),
    (("certify",), "certificates"),
    (("fix",), "local fixes"),
    (("output",), "output"),
)
"""The stages of ``stats["time"]`` (polyprims.meshing.tolerance) in the table of where the time went."""


def write(table, curves, path_md, path_png):
    lines = [
        "# Meshing to a tolerance (bench/bench_tolerance.py)",
        "",
        "Tolerance meshing (`polyprims.mesh(shape, bounds, tolerance=t)`, certified) next to the uniform exact-vertex "
        "mesher at the first resolution whose true deviation (sampled at edge midpoints and interior points) is "
        "within t. Times are the minimum of the interleaved repeats in one process; `load` is the 1-minute load "
        "average of the shared 2-core machine when the row finished. Ratios are tolerance / uniform.",
        "",
        HEADER,
        *[_line(r) for r in table],
        "",
        "Where the time of tolerance meshing went (seconds, last repeat):",
        "",
        "| surface | t / box | " + " | ".join(label for _, label in STAGES) + " | total |",
        "|---|---|" + "---|" * (len(STAGES) + 1),
    ]
    for r in table:
        tm = r["time"]
        cells = " | ".join(f"{sum(tm.get(k, 0.0) for k in keys):.2f}" for keys, _ in STAGES)
        lines.append(f"| {r['surface']} | {r['rel']:g} | {cells} | {tm['total']:.2f} |")
    with open(path_md, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:  # pragma: no cover
        return
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for k, (name, c) in enumerate(curves.items()):
        colour = f"C{k}"
        u = sorted({(r, d, t) for r, d, t, _ in c["uniform"]})
        if u:
            ax.plot([x[2] for x in u], [x[1] for x in u], "o-", ms=3, color=colour, alpha=0.5, label=f"{name} uniform")
        a = c["tolerance"]
        if a:
            ax.plot([x[2] for x in a], [x[1] for x in a], "s", ms=7, color=colour, label=f"{name} tolerance")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("true deviation (sampled at edge midpoints and interiors, world units)")
    ax.set_title("Accuracy against time: uniform exact-vertex mesher and tolerance meshing")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path_png, dpi=110)


def main(argv=None):
    """Run the benchmark (``argv``: the command-line options, default ``sys.argv[1:]``)."""
    ap = argparse.ArgumentParser(prog="bench_tolerance.py", description=__doc__.splitlines()[0])
    ap.add_argument("--surfaces", default=",".join(surfaces()))
    ap.add_argument("--tolerances", default="1e-3,1e-4,1e-5")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--max-resolution", type=int, default=641)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results", "tolerance"))
    args = ap.parse_args(argv)
    print(HEADER, flush=True)
    table, curves = run(
        args.surfaces.split(","), [float(x) for x in args.tolerances.split(",")], args.repeat, args.max_resolution
    )
    write(table, curves, args.out + ".md", args.out + ".png")


if __name__ == "__main__":
    main()
