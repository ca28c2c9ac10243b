"""The furuta command: a subcommand imports only what it needs."""

from __future__ import annotations

import subprocess
import sys

import pytest

PROBE = '''
import sys
from furuta_bench.cli import main
try:
    main({argv!r})
except SystemExit:
    pass
heavy = ("numpy", "scipy", "numba", "furuta_bench.sim.lockstep")
print("loaded:" + ",".join(m for m in heavy if m in sys.modules))
'''


@pytest.mark.parametrize('argv', [['param', '--help'], ['run', '--help'], ['launch', '--help']])
def test_param_run_and_launch_do_not_import_the_numerical_stack(argv: list[str]) -> None:
    """`furuta param get`, `run` and `launch` start without numpy, scipy, numba or the runner.

    Importing every subcommand's module made a `furuta param get` take 2.6-6 s idle, 20 s busy.
    """
    out = subprocess.run([sys.executable, '-c', PROBE.format(argv=argv)], capture_output=True,
                         text=True, check=True, timeout=120).stdout.strip().splitlines()[-1]
    assert out == 'loaded:', out


def test_the_full_help_lists_every_subcommand() -> None:
    """`furuta --help` still names them all."""
    from furuta_bench.cli import SUBCOMMANDS
    out = subprocess.run([sys.executable, '-m', 'furuta_bench.cli', '--help'], capture_output=True,
                         text=True, timeout=120).stdout
    assert all(name in out for name in SUBCOMMANDS)


def test_a_subcommand_still_parses_its_own_arguments() -> None:
    """`furuta score --help` shows the score options (its module was imported)."""
    out = subprocess.run([sys.executable, '-m', 'furuta_bench.cli', 'score', '--help'],
                         capture_output=True, text=True, timeout=120).stdout
    assert 'bag' in out.lower() and 'usage: furuta score' in out
