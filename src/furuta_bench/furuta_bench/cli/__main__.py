"""``python -m furuta_bench.cli``: the ``furuta`` command (what .venv/bin/furuta runs)."""

import sys

from furuta_bench.cli import main

if __name__ == '__main__':
    sys.exit(main())
