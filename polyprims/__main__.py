"""``python -m polyprims``: see :mod:`polyprims.cli`."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
