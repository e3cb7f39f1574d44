"""``python -m paperlib.studies [--check] [--only NAME ...]``: the stored study tables.

See :mod:`paperlib.studies.stored` (running that module with ``-m`` works
too, but Python warns because this package imports it first).
"""

import sys

from .stored import main

__all__: list[str] = []

if __name__ == "__main__":
    sys.exit(main())
