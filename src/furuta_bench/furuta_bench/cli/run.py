"""Start an executable of a package exactly as `ros2 run PKG EXECUTABLE` resolves it.

The package's prefix comes from the ament index (``share/ament_index/resource_index/packages``);
the executable is ``<prefix>/lib/<package>/<executable>``. The process is replaced by the
executable, so signals and the exit code are the executable's own. ros2cli is not installable
from the registries this workspace uses; on a stock Jazzy `ros2 run` does the same.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys

from ament_index_python.packages import PackageNotFoundError, get_package_prefix


def find_executable(package: str, executable: str) -> pathlib.Path:
    """Path of ``lib/<package>/<executable>`` under the package's ament prefix.

    Raises
    ------
    LookupError
        Package not in the ament index, or no such executable (the message lists those present).
    """
    try:
        prefix = pathlib.Path(get_package_prefix(package))
    except PackageNotFoundError as exc:
        raise LookupError(f'package {package!r} not found in the ament index '
                          f'(AMENT_PREFIX_PATH={os.environ.get("AMENT_PREFIX_PATH", "")})') from exc
    libdir = prefix / 'lib' / package
    path = libdir / executable
    if path.is_file() and os.access(path, os.X_OK):
        return path
    present = sorted(p.name for p in libdir.iterdir() if p.is_file() and os.access(p, os.X_OK)) \
        if libdir.is_dir() else []
    raise LookupError(f'no executable {executable!r} in package {package!r}; '
                      f'found: {", ".join(present) or "none"}')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``furuta run``."""
    parser.add_argument('package', help='package name, e.g. furuta_plant_sim')
    parser.add_argument('executable', help='executable of the package, e.g. plant_sim')
    parser.add_argument('argv', nargs=argparse.REMAINDER,
                        help='arguments passed on, e.g. --ros-args -p model:=lugre_freidovich')


def main(args: argparse.Namespace) -> int:
    """Replace this process with the executable."""
    try:
        path = find_executable(args.package, args.executable)
    except LookupError as exc:
        print(f'furuta run: {exc}', file=sys.stderr)
        return 1
    sys.stdout.flush()
    os.execv(str(path), [str(path), *args.argv])
    return 0  # not reached
