"""``python -m paperlib.experiments [--check] [--only NAME ...]``: the stored study tables.

See :mod:`paperlib.experiments.stored_studies` (running that module with ``-m`` works
too, but Python warns because this package imports it first).
"""

import sys

from .stored_studies import main

if __name__ == "__main__":
    sys.exit(main())
