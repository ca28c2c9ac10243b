"""The reference in force at a stamp, from references that come ahead of their states."""

from __future__ import annotations

import numpy as np

from furuta_ros_support.references_by_stamp import ReferencesByStamp


def test_a_reference_comes_into_force_at_its_stamp_and_holds_until_the_next() -> None:
    """Stamped 10 and 20, both in before the states: 0 before 10, the first at 10-19, the second from 20."""
    refs = ReferencesByStamp()
    refs.add(10, (1.0, 0.1, 0.0, 0.0))
    refs.add(20, (2.0, 0.2, 0.0, 0.0))
    assert refs.newest_ns == 20
    got = [refs.at(ns)[0] for ns in (5, 10, 15, 20, 25)]
    np.testing.assert_array_equal(got, [0.0, 1.0, 1.0, 2.0, 2.0])
    assert refs.newest_ns is None  # every reference kept has come into force


def test_a_clock_that_goes_back_drops_what_was_kept_ahead() -> None:
    """A restarted publisher: its new references apply, the old clock's do not wait for ever."""
    refs = ReferencesByStamp()
    refs.add(5_000, (9.0, 0.0, 0.0, 0.0))
    refs.add(10, (1.0, 0.0, 0.0, 0.0))
    assert refs.at(100)[0] == 1.0 and refs.newest_ns is None
