"""Where the other labs' measured data is: ``../shared/data`` of the workspace (DEVELOPERS.md).

``FURUTA_SHARED_DATA`` overrides it; otherwise the first ``shared/data`` found going up from the
workspace is used. Tests on measured data fail (they do not skip) when it is not there.
"""

from __future__ import annotations

import os
import pathlib

WORKSPACE = pathlib.Path(__file__).resolve().parents[1]


def shared_data() -> pathlib.Path:
    """The data directory (it holds a README.md listing the sets)."""
    env = os.environ.get('FURUTA_SHARED_DATA')
    candidates = [pathlib.Path(env)] if env else []
    candidates += [parent / 'shared' / 'data' for parent in WORKSPACE.parents]
    for c in candidates:
        if (c / 'README.md').is_file():
            return c
    raise FileNotFoundError('measured data not found: set FURUTA_SHARED_DATA, or keep the workspace '
                            f'next to shared/ (looked in {", ".join(str(c) for c in candidates)})')


DATA = shared_data()
