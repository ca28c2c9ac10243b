"""The observer node's parameter snapshot: its model is the plant of ``params_file``."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip('rclpy')

from furuta_controller.observer import HighGainObserver  # noqa: E402
from furuta_controller.observer_node import build_settings  # noqa: E402
from furuta_plant_sim.model import FurutaParams  # noqa: E402

VALUES = {'sample_time': 1e-3, 'roots_arm': [-1.0, -1.0], 'roots_pendulum': [-1.0, -1.0],
          'eps_arm': 1e-2, 'eps_pendulum': 1e-2, 'realtime_priority': 0, 'params_file': ''}


def test_the_model_is_the_plant_of_params_file_and_its_estimate_differs(tmp_path) -> None:
    """Table C.2 without a file; the file's plant with one, which predicts another estimate."""
    path = tmp_path / 'plant.yaml'
    path.write_text('plant: {J: 0.0021, m2: 0.0338}\n')
    default, from_file = build_settings(VALUES), build_settings({**VALUES, 'params_file': str(path)})
    assert default.plant == FurutaParams() and from_file.plant == FurutaParams(J=0.0021, m2=0.0338)
    estimates = []
    for s in (default, from_file):
        observer = HighGainObserver(s.plant, s.sample_time, np.array(s.H), x0=(0.0, 0.0, 0.1, 0.0))
        for _ in range(50):  # the pendulum leaning at 0.1 rad, a torque on the arm
            observer.update(0.0, 0.1, 0.02)
        estimates.append(np.array(observer.x_hat))
    assert not np.allclose(estimates[0], estimates[1], rtol=1e-3, atol=1e-9)


def test_a_params_file_that_cannot_be_read_is_refused_naming_it(tmp_path) -> None:
    """The error names params_file and the file."""
    with pytest.raises(ValueError, match=r"params_file = '.*missing.yaml': .*cannot read"):
        build_settings({**VALUES, 'params_file': str(tmp_path / 'missing.yaml')})
