"""Every core module imports without rclpy (issue: Cores): pure cores, thin nodes.

Nodes are the modules named ``*_node.py``, node plumbing is ``ros_*.py``; everything else in the
six Python packages is a core (or a plain tool on the cores) and must import with rclpy made
unimportable.
"""

import json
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


#: one fresh interpreter where `import rclpy` raises imports every core and reports each failure
#: (a blocked import fails wherever it is reached, so one process finds what one per module would)
PROBE = """
import importlib, json, sys, traceback
sys.modules['rclpy'] = None
errors = {}
for name in sys.argv[1:]:
    try:
        importlib.import_module(name)
    except BaseException:
        errors[name] = traceback.format_exc()
print(json.dumps(errors))
"""


@pytest.fixture(scope='module')
def import_errors() -> dict[str, str]:
    """Module -> traceback of every core that failed to import with rclpy blocked."""
    out = subprocess.run([sys.executable, '-c', PROBE, *core_modules()], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize('module', core_modules())
def test_core_module_imports_without_rclpy(module: str, import_errors: dict[str, str]) -> None:
    """Imported in an interpreter where `import rclpy` raises."""
    assert module not in import_errors, import_errors[module]


def test_there_are_cores_in_every_package() -> None:
    """Guard against an empty scan: each package contributes core modules."""
    found = core_modules()
    for package in PACKAGES:
        assert any(m.startswith(package + '.') for m in found if m != package)
    assert pathlib.Path(WORKSPACE / 'src').is_dir()
