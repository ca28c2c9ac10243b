"""The contract's message types cross a process boundary intact (issue: Workspace)."""

import json
import pathlib
import subprocess
import sys

PEER = pathlib.Path(__file__).parent / 'helpers' / 'contract_peer.py'


def test_state_friction_and_wrench_between_two_processes(ros_env: dict[str, str]) -> None:
    """A publisher process and a receiver process on their own domain, values compared exactly."""
    sys.path.insert(0, str(PEER.parent))
    from contract_values import VALUES

    publisher = subprocess.Popen([sys.executable, str(PEER), 'publish'], env=ros_env)
    try:
        receiver = subprocess.run([sys.executable, str(PEER), 'receive'], env=ros_env,
                                  capture_output=True, text=True, timeout=60)
    finally:
        publisher.terminate()
        publisher.wait(timeout=10)
    assert receiver.returncode == 0, receiver.stderr
    got = json.loads(receiver.stdout.strip().splitlines()[-1])
    assert got == VALUES
