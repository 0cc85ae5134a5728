"""Real roots of 100k random polynomials: polyprims' Sturm solver against companion eigenvalues and numpy.roots.

Run: ``.venv/bin/python bench/bench_roots.py [--m 100000] [--repeat 3]``. For degree 4 and 7, with
N(0, 1) coefficients, on the mesher's interval [0, 1] and on [-2, 2] (where most real roots of such
polynomials are), it times side by side in one run:

- ``real_roots`` (Sturm path, default) and ``count_roots``; ``real_roots(method="closed")`` for degree 4;
- batched companion eigenvalues: ``np.linalg.eigvals`` on an (M, n, n) stack, alone and with the
  companion build and the selection of real roots in the interval (``|Im z| <= 1e-8 max(1, |z|)``),
  which is what a complete solver needs;
- ``numpy.roots`` in a Python loop (on a subsample; time per polynomial extrapolated);

and checks every method's root counts against the exact count (python-flint, all rows) and its
largest root error against the exact roots (rows where the count agrees). Prints a table and
writes ``bench/results/roots.md`` and ``bench/results/roots.png``.
"""

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from polyprims import roots as R  # noqa: E402
from bench_mesher import best_time  # noqa: E402
from polyprims.exact_roots import exact_real_roots  # noqa: E402

RESULTS = os.path.join(os.path.dirname(__file__), "results")


def companion(c):
    M, n1 = c.shape
    n = n1 - 1
    A = np.zeros((M, n, n))
    A[:, 0, :] = -c[:, 1:] / c[:, :1]
    A[:, np.arange(1, n), np.arange(n - 1)] = 1.0
    return A


def select_real(z, lo, hi):
    """Flat (roots, offsets) of the real eigenvalues in [lo, hi]."""
    real = np.abs(z.imag) <= 1e-8 * np.maximum(1.0, np.abs(z))
    x = np.where(real, z.real, np.nan)
    keep = (x >= lo) & (x <= hi)
    x = np.sort(np.where(keep, x, np.inf), axis=1)
    counts = keep.sum(axis=1)
    roots = x[np.arange(x.shape[1])[None, :] < counts[:, None]]
    offsets = np.concatenate([[0], np.cumsum(counts)])
    return roots, offsets


def eig_solver(c, lo, hi):
    return select_real(np.linalg.eigvals(companion(c)), lo, hi)


def numpy_roots_loop(c, lo, hi):
    zs = np.array([np.roots(row) for row in c])
    return select_real(zs, lo, hi)


def compare(roots, offsets, exact, rows=None):
    """Count disagreements and max abs root error (rows with equal counts) against the exact answers."""
    rows = range(len(exact)) if rows is None else rows
    bad, err = 0, 0.0
    for i, m in enumerate(rows):
        got = roots[offsets[i] : offsets[i + 1]]
        ref = exact[m]
        if got.size != len(ref):
            bad += 1
        elif got.size:
            err = max(err, float(np.max(np.abs(got - np.asarray(ref)))))
    return bad, err


def run_case(n, lo, hi, m, repeat, rng, loop_m):
    c = rng.standard_normal((m, n + 1))
    ex = [exact_real_roots(row, lo, hi) for row in c]
    exact_counts = np.array([e[0] for e in ex])
    exact_roots = [e[1] for e in ex]
    res = []
    t_eig_only, _ = best_time(lambda: np.linalg.eigvals(companion(c)), repeat)
    t_eig, (re, oe) = best_time(lambda: eig_solver(c, lo, hi), repeat)
    t_st, (rs, os_) = best_time(lambda: R.real_roots(c, lo, hi), repeat)
    t_cnt, cnt = best_time(lambda: R.count_roots(c, lo, hi), repeat)
    res.append(("polyprims real_roots (Sturm)", t_st, *compare(rs, os_, exact_roots)))
    res.append(("polyprims count_roots", t_cnt, int((cnt != exact_counts).sum()), None))
    if n <= 4:
        t_cf, (rc, oc) = best_time(lambda: R.real_roots(c, lo, hi, method="closed"), repeat)
        res.append(("polyprims real_roots(method='closed')", t_cf, *compare(rc, oc, exact_roots)))
    res.append(("np.linalg.eigvals, (M, n, n) stack only", t_eig_only, None, None))
    res.append(("companion + eigvals + real filter", t_eig, *compare(re, oe, exact_roots)))
    sub = c[:loop_m]
    t_loop, (rl, ol) = best_time(lambda: numpy_roots_loop(sub, lo, hi), 1)
    bad, err = compare(rl, ol, exact_roots, range(loop_m))
    res.append((f"numpy.roots loop ({loop_m} rows, extrapolated)", t_loop * m / loop_m, bad * m / loop_m, err))
    return res, t_eig, t_eig_only


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--m", type=int, default=100_000, help="polynomials per case (default 100000)")
    ap.add_argument("--repeat", type=int, default=3, help="timing repeats, best taken (default 3)")
    ap.add_argument("--loop-m", type=int, default=5000, help="rows for the numpy.roots loop (default 5000)")
    ap.add_argument("--no-plot", action="store_true")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    lines = [
        f"Random polynomials, N(0, 1) coefficients, M = {args.m:,} per case, best of {args.repeat}, one run "
        f"(2-core machine). Counts and errors against the exact answer (python-flint) for every row. "
        f"Ratios moved by up to ~20 % between runs on the shared machine; compare columns within a table.",
        "",
    ]
    plot = []
    for n in (4, 7):
        for lo, hi in ((0.0, 1.0), (-2.0, 2.0)):
            res, t_eig, t_eig_only = run_case(n, lo, hi, args.m, args.repeat, rng, min(args.loop_m, args.m))
            lines += [
                f"### degree {n}, interval [{lo:g}, {hi:g}]",
                "",
                "| method | µs / polynomial | time / (companion + eigvals + filter) | time / eigvals only "
                "| count errors | max abs root error |",
                "|---|---|---|---|---|---|",
            ]
            for name, t, bad, err in res:
                bad_s = "n/a" if bad is None else (f"{bad:g}" if isinstance(bad, float) else str(bad))
                err_s = "n/a" if err is None else f"{err:.1e}"
                lines.append(
                    f"| {name} | {t / args.m * 1e6:.2f} | {t / t_eig:.2f} | {t / t_eig_only:.2f} | {bad_s} | {err_s} |"
                )
            lines.append("")
            plot.append((f"deg {n} [{lo:g},{hi:g}]", res))
    text = "\n".join(lines)
    print(text)
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, "roots.md"), "w", encoding="utf-8") as f:
        f.write("# Root solver benchmark (bench/bench_roots.py)\n\n" + text + "\n")
    if not args.no_plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        names = [r[0] for r in plot[0][1] if "closed" not in r[0]]
        fig, ax = plt.subplots(figsize=(10, 4.5))
        width = 0.8 / len(names)
        for i, name in enumerate(names):
            vals = [next(r[1] for r in res if r[0] == name) / args.m * 1e6 for _, res in plot]
            ax.bar(np.arange(len(plot)) + i * width, vals, width, label=name)
        ax.set_xticks(np.arange(len(plot)) + 0.4 - width / 2, [p[0] for p in plot])
        ax.set_ylabel("µs per polynomial")
        ax.set_yscale("log")
        ax.legend(fontsize=7)
        ax.set_title("Real roots of 100k random polynomials")
        fig.tight_layout()
        fig.savefig(os.path.join(RESULTS, "roots.png"), dpi=120)
    return text


if __name__ == "__main__":
    main()
