"""Write src/furuta_bench/urdf/furuta_pendulum.urdf from the plant's Table C.2 parameters.

    . env.sh && python tools/write_urdf.py

The URDF is checked in (``ros2 launch`` on a stock Jazzy reads it from share/furuta_bench/urdf);
tests/test_display_geometry.py fails when it differs from what this writes.
"""

from __future__ import annotations

import pathlib

from furuta_bench.display.pendulum_geometry import PendulumGeometry, urdf_xml
from furuta_plant_sim.model import FurutaParams

TARGET = pathlib.Path(__file__).resolve().parents[1] / 'src/furuta_bench/urdf/furuta_pendulum.urdf'


def main() -> None:
    """Write the file and say where."""
    TARGET.write_text(urdf_xml(PendulumGeometry.from_params(FurutaParams())))
    print(f'wrote {TARGET}')


if __name__ == '__main__':
    main()
