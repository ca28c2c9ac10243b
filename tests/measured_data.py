"""Where the measured data of other labs is: the repository's own ``data/`` (one folder per source).

``FURUTA_DATA`` points the tests at another copy laid out the same way (a larger one, say); a
missing folder fails the tests that read it (they do not skip), naming the path.
"""

from __future__ import annotations

import os
import pathlib

WORKSPACE = pathlib.Path(__file__).resolve().parents[1]


def measured_data() -> pathlib.Path:
    """The data directory (it holds a README.md listing the sets)."""
    root = pathlib.Path(os.environ.get('FURUTA_DATA') or WORKSPACE / 'data')
    if not (root / 'README.md').is_file():
        raise FileNotFoundError(f'measured data not found: {root / "README.md"} is missing '
                                '(FURUTA_DATA, when set, must name a folder laid out like data/)')
    return root


DATA = measured_data()
