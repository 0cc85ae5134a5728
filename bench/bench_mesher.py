"""Mesher benchmark: accuracy against time for polyprims, NumPy + skimage and manifold3d's level_set.

Run: ``.venv/bin/python bench/bench_mesher.py [--quick] [--no-memory]`` (the same as ``python -m polyprims
bench``). Writes ``bench/results/mesher.md`` and ``bench/results/mesher.png``.
"""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from polyprims.benchmarks import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
