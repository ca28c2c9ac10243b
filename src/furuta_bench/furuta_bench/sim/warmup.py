"""Compile every numba kernel once so that nodes and runs start without compiling.

``make setup`` drops numba's caches after each build (they are keyed by each function's own
file only, so a changed kernel in another module could be served stale) and then runs this,
which fills them again: ``python -m furuta_bench.sim.warmup``.
"""

from __future__ import annotations

import time

import numpy as np

from furuta_bench.analysis import rig_loop
from furuta_bench.bags import bagread
from furuta_bench.sim.lockstep import simulate
from furuta_bench.sim.scenario import Scenario
from furuta_controller.observer import HighGainObserver
from furuta_friction.estimators import MODEL_NAMES, make_estimator
from furuta_friction.params import FrictionParams
from furuta_plant_sim.model import FurutaParams
from furuta_plant_sim.plant import FurutaPlant


def main() -> None:
    """Touch every kernel entry point the runner and the nodes use."""
    started = time.perf_counter()
    simulate(scenario=Scenario(duration=0.001).with_changes(**{'cycle.duration': 0.001}))
    FurutaPlant(FurutaParams(), FrictionParams(), x0=(0, 0, 0.1, 0)).advance(0.0, 1e-3)
    HighGainObserver(FurutaParams(), 1e-3).update(0.0, 0.1, 0.0)
    empty = np.zeros(16, np.uint8)
    bagread._scan_records(empty, 0, 16)
    bagread._message_heads(empty, np.zeros(1, np.int64))
    p = np.zeros(rig_loop.N_PARAMETERS)
    p[[rig_loop.I0, rig_loop.C1, rig_loop.GC2, rig_loop.EPS]] = 1.0
    rig_loop.closed_loop_kernel(p, np.zeros(4), np.zeros((1, 2)), np.zeros(1), np.ones(7),
                                np.zeros(4), 0.0, np.ones(2), np.zeros(2), 1)
    for model in MODEL_NAMES:
        make_estimator(model, FrictionParams(), 1e-3).step(0.1, control=0.01)
    print(f'[setup] numba kernels compiled in {time.perf_counter() - started:.1f} s')


if __name__ == '__main__':
    main()
