"""The colcon install tree has what `ros2 run` needs, and `furuta run` uses it (issue: Workspace)."""

import json
import os
import pathlib
import subprocess

import pytest
from ament_index_python.packages import get_package_prefix, get_package_share_directory, get_resource
from conftest import WORKSPACE

#: package -> executables it installs (grown by later issues)
EXECUTABLES = {
    'furuta_friction': ['friction_report', 'friction_estimator'],
    'furuta_plant_sim': ['plant_report', 'plant_sim'],
    'furuta_controller': ['lq_report', 'controller', 'observer'],
    'furuta_hw_bridge': ['frame_tool', 'hw_bridge', 'device_emulator'],
    'furuta_bench': ['furuta'],
}


def test_every_package_is_in_the_ament_index_of_the_install_tree() -> None:
    """Resource index entry and package.xml under install/ for all six packages."""
    install = (WORKSPACE / 'install').resolve()
    for package in [*EXECUTABLES, 'furuta_interfaces']:
        content, prefix = get_resource('packages', package)
        assert pathlib.Path(prefix).resolve() == install
        assert pathlib.Path(get_package_prefix(package)).resolve() == install
        assert (pathlib.Path(get_package_share_directory(package)) / 'package.xml').is_file()


@pytest.mark.parametrize(('package', 'executable'),
                         [(p, e) for p, exes in EXECUTABLES.items() for e in exes])
def test_executables_sit_in_lib_package(package: str, executable: str) -> None:
    """``<prefix>/lib/<pkg>/<exe>`` exists and is executable (setup.cfg script_dir)."""
    path = pathlib.Path(get_package_prefix(package)) / 'lib' / package / executable
    assert path.is_file() and os.access(path, os.X_OK)


def test_furuta_run_starts_an_executable() -> None:
    """`furuta run PKG EXE ARGS` resolves through the index and passes the arguments on."""
    furuta = WORKSPACE / '.venv' / 'bin' / 'furuta'
    out = subprocess.run([str(furuta), 'run', 'furuta_plant_sim', 'plant_report', '--json'],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report['parameters']['R'] == 0.254 and len(report['A_lin']) == 4
    missing = subprocess.run([str(furuta), 'run', 'furuta_plant_sim', 'no_such_exe'],
                             capture_output=True, text=True, timeout=60)
    assert missing.returncode == 1 and 'plant_report' in missing.stderr
    unknown = subprocess.run([str(furuta), 'run', 'no_such_pkg', 'x'], capture_output=True,
                             text=True, timeout=60)
    assert unknown.returncode == 1 and "package 'no_such_pkg' not found" in unknown.stderr


def test_every_subcommand_has_help() -> None:
    """`furuta --help` and `furuta SUB --help` print usage and exit 0."""
    from furuta_bench.cli import SUBCOMMANDS
    furuta = WORKSPACE / '.venv' / 'bin' / 'furuta'
    for args in [['--help'], *[[name, '--help'] for name in SUBCOMMANDS]]:
        out = subprocess.run([str(furuta), *args], capture_output=True, text=True, timeout=60)
        assert out.returncode == 0 and 'usage: furuta' in out.stdout, (args, out.stderr)
