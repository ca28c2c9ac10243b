"""Every core module imports without rclpy (issue: Cores): pure cores, thin nodes.

Nodes are the modules named ``*_node.py``, node plumbing is ``ros_*.py``; everything else in the
six Python packages is a core (or a plain tool on the cores) and must import with rclpy made
unimportable.
"""

import pathlib
import subprocess
import sys

import pytest
from conftest import WORKSPACE

PACKAGES = ['furuta_friction', 'furuta_plant_sim', 'furuta_controller', 'furuta_hw_bridge',
            'furuta_ros_support',
            'furuta_bench']


def core_modules() -> list[str]:
    """Dotted names of all non-node modules of the packages, from the source tree."""
    names = []
    for package in PACKAGES:
        root = WORKSPACE / 'src' / package / package
        for path in sorted(root.rglob('*.py')):
            if path.name.endswith('_node.py') or path.name.startswith('ros_'):
                continue
            rel = path.relative_to(root.parent).with_suffix('')
            names.append('.'.join(p for p in rel.parts if p != '__init__'))
    return names


@pytest.mark.parametrize('module', core_modules())
def test_core_module_imports_without_rclpy(module: str) -> None:
    """Import in a fresh interpreter where `import rclpy` raises."""
    code = ("import sys; sys.modules['rclpy'] = None\n"
            f"import importlib; importlib.import_module({module!r})")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr


def test_there_are_cores_in_every_package() -> None:
    """Guard against an empty scan: each package contributes core modules."""
    found = core_modules()
    for package in PACKAGES:
        assert any(m.startswith(package + '.') for m in found if m != package)
    assert pathlib.Path(WORKSPACE / 'src').is_dir()
