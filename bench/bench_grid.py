"""Grid evaluation of a quartic at 256³ nodes: polyprims' separable evaluation against term-by-term NumPy.

Run: ``.venv/bin/python bench/bench_grid.py [--n 256]``. Prints a table (time, ratio, peak memory from
tracemalloc, which sees NumPy's allocations) and writes it to ``bench/results/grid.md``.
"""

import argparse
import os
import sys
import time
import tracemalloc

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from polyprims.polynomial import Polynomial, term_count  # noqa: E402


def term_by_term(poly, xs):
    x, y, z = np.meshgrid(xs, xs, xs, indexing="ij")
    out = np.zeros_like(x)
    for (i, j, k), c in poly.terms().items():
        out += c * x**i * y**j * z**k
    return out


def measure(fn, repeat):
    best, peak, result = np.inf, 0, None
    for _ in range(repeat):
        tracemalloc.start()
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
        peak = max(peak, tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
    return best, peak, result


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=256, help="nodes per side (default 256)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    quartic = Polynomial.from_pov_vector(rng.normal(size=term_count(4)), 4)
    xs = np.linspace(-1.5, 1.5, args.n)
    t_ours, m_ours, ours = measure(lambda: quartic.evaluate_grid(xs, xs, xs), args.repeat)
    t_base, m_base, base = measure(lambda: term_by_term(quartic, xs), args.repeat)
    err = float(np.abs(ours - base).max() / np.abs(base).max())
    rows = [
        "| method | time (s) | ratio to term-by-term | peak memory (MiB) |",
        "|---|---|---|---|",
        f"| term-by-term NumPy (baseline) | {t_base:.3f} | 1.0 | {m_base / 2**20:.0f} |",
        f"| polyprims `evaluate_grid` | {t_ours:.3f} | {t_base / t_ours:.1f}x faster | {m_ours / 2**20:.0f} |",
    ]
    text = (
        f"Dense random quartic (35 terms) on {args.n}³ = {args.n**3:,} nodes, best of {args.repeat}, "
        f"one run; max relative difference {err:.1e}. The output array alone is "
        f"{args.n**3 * 8 / 2**20:.0f} MiB.\n\n" + "\n".join(rows) + "\n"
    )
    print(text)
    os.makedirs(os.path.join(os.path.dirname(__file__), "results"), exist_ok=True)
    with open(os.path.join(os.path.dirname(__file__), "results", "grid.md"), "w") as f:
        f.write(text)


if __name__ == "__main__":
    main()
