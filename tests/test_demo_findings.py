"""The demo's comparison reproduces the findings of section 6.2.1 (issue: bench, `make demo`)."""

from __future__ import annotations

import importlib.util
import pathlib

from conftest import WORKSPACE


def load_demo():
    """tools/demo.py as a module."""
    spec = importlib.util.spec_from_file_location('demo', WORKSPACE / 'tools' / 'demo.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_compensation_lowers_q11_and_the_closed_loop_observer_loses_on_transients(
        tmp_path: pathlib.Path) -> None:
    """The two findings of section 6.2.1 hold on the demo's own numbers.

    State feedback, 2 repeats of the 20 s cycles, scored from the recorded bags: every scheme beats
    no compensation on every cycle; observer 2 is worse than open-loop LuGre on the step and the
    chirp (the transient references).
    """
    demo = load_demo()
    (groups,) = demo.run_comparison(tmp_path, repeats=2, feedback=('state',)).values()
    q = {(g.cycle, g.scheme): g.Q_mean[0, 0] for g in groups}
    assert all(g.n == 2 and g.Q_std[0, 0] > 0 for g in groups)  # the repeats scatter
    for cycle in demo.CYCLES:
        for scheme in demo.SCHEMES[1:]:
            assert q[(cycle, scheme)] < 0.9 * q[(cycle, 'none')], (cycle, scheme)
    for cycle in ('step', 'chirp'):
        assert q[(cycle, demo.OBSERVER)] > q[(cycle, demo.OPEN_LOOP)], cycle
