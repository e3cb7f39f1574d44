"""``python -m paperlib.datasets [--check] [--out FOLDER]``: the shipped records.

See :func:`paperlib.datasets.records.main`.
"""

import sys

from .records import main

__all__: list[str] = []

if __name__ == "__main__":
    sys.exit(main())
