"""Benchmark: the lockstep runner against what a user would write instead (issue: fast runner).

Measured side by side in one run, on the thesis's 20 s zero cycle at 10 kHz (Table C.2, discrete
LQ, state feedback, θ0 = 0.1 rad, plant with continuous LuGre friction, no compensation):

1. this runner, compiled (best and median of 5 runs after one warm-up that compiles);
2. a plain loop calling ``scipy.integrate.solve_ivp(method='LSODA')`` once per control period on the
   same model (as ode23s-hybrid Simulink would do it); it is timed on the first 2 s and its rate
   per simulated second extrapolated to 20 s;
3. python-control ``input_output_response`` on a 2 s piece (continuous LQ in the loop, LSODA).

2 and 3 run in subprocesses with ``NUMBA_DISABLE_JIT=1``, so their right-hand side is the same
model as plain Python, which is what a user writing it by hand would have; 3 has a time limit.

Run: ``. env.sh && python benchmarks/bench_lockstep.py`` (takes a few minutes).
"""

from __future__ import annotations

import os

# the goal is stated for one core: keep BLAS (used once by the LQ design) from spinning a second
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

import json
import math
import statistics
import subprocess
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

from furuta_bench.sim.lockstep import simulate
from furuta_bench.sim.scenario import Scenario
from furuta_controller.lq import design_lq
from furuta_plant_sim import kernels as pk

PLAIN_PYTHON = dict(os.environ, NUMBA_DISABLE_JIT='1')


def time_runner(scenario: Scenario, repeats: int = 5) -> tuple[list[float], list[float]]:
    """Wall and CPU times of the compiled runner (after a warm-up run that compiles).

    The CPU time of this process is printed too: on a shared machine the wall time also counts
    the time the process waits for a core.
    """
    simulate(scenario=scenario.with_changes(duration=0.01, **{'cycle.duration': 0.01}))
    wall, cpu = [], []
    for _ in range(repeats):
        started, started_cpu = time.perf_counter(), time.process_time()
        simulate(scenario=scenario)
        wall.append(time.perf_counter() - started)
        cpu.append(time.process_time() - started_cpu)
    return wall, cpu


def solve_ivp_loop(scenario: Scenario, seconds: float) -> tuple[float, np.ndarray]:
    """One solve_ivp(LSODA) call per period with the LQ torque held; returns wall time and φ."""
    T = scenario.sample_time
    lq = design_lq(scenario.plant, sample_time=T)
    dv = np.array(scenario.plant.dynamics_vector)
    fv = np.array(scenario.plant_friction.vector)
    ev = scenario.effects.vector
    out = np.zeros(pk.N_PLANT_STATE)

    def rhs(t: float, y: np.ndarray, torque: float) -> np.ndarray:
        pk.plant_rhs(y, t, torque, dv, fv, ev, out)
        return out.copy()

    y = np.zeros(pk.N_PLANT_STATE)
    y[:4] = scenario.initial_state
    n = int(round(seconds / T))
    phi = np.empty(n)
    started = time.perf_counter()
    for k in range(n):
        torque = max(-scenario.plant.torque_limit,
                     min(scenario.plant.torque_limit, lq.torque(y[:4], np.zeros(4))))
        sol = solve_ivp(rhs, (k * T, (k + 1) * T), y, method='LSODA', rtol=1e-6, atol=1e-9,
                        args=(torque,))
        y = sol.y[:, -1]
        phi[k] = y[0]
    return time.perf_counter() - started, phi


IOSYS_SCRIPT = r'''
import sys, time, numpy as np, control
from furuta_bench.sim.scenario import Scenario
from furuta_controller.lq import design_lq
from furuta_plant_sim import kernels as pk
s = Scenario()
lq = design_lq(s.plant, kind='continuous')
dv, fv, ev = np.array(s.plant.dynamics_vector), np.array(s.plant_friction.vector), s.effects.vector
out = np.zeros(pk.N_PLANT_STATE)
def updfcn(t, x, u, params):
    torque = float(np.clip(-lq.K @ x[:4], -s.plant.torque_limit, s.plant.torque_limit))
    pk.plant_rhs(x, t, torque, dv, fv, ev, out)
    return out.copy()
sys_ = control.nlsys(updfcn, None, inputs=1, states=pk.N_PLANT_STATE, outputs=pk.N_PLANT_STATE)
x0 = np.zeros(pk.N_PLANT_STATE); x0[:4] = s.initial_state
t = np.arange(0, 2.0 + 1e-12, 1e-4)
started = time.perf_counter()
resp = control.input_output_response(sys_, t, 0.0, x0, solve_ivp_method='LSODA')
print(time.perf_counter() - started)
'''


def main() -> int:
    """Print the three timings and their ratios."""
    scenario = Scenario(duration=20.0)
    print(f'scenario: 20 s zero cycle at {1 / scenario.sample_time:.0f} Hz '
          f'({scenario.n_samples} control periods), Table C.2, LuGre plant', flush=True)
    runner, cpu = time_runner(scenario)
    best, median = min(runner), statistics.median(runner)
    print(f'1. lockstep runner (compiled, one core): best {best:.3f} s, median {median:.3f} s '
          f'-> {scenario.duration / median:.0f}x real time; CPU median '
          f'{statistics.median(cpu):.3f} s', flush=True)

    piece = 2.0
    out = subprocess.run([sys.executable, __file__, '--solve-ivp-loop', str(piece)],
                         env=PLAIN_PYTHON, capture_output=True, text=True, check=True)
    loop = json.loads(out.stdout)
    wall, phi_loop = loop['wall'], np.array(loop['phi'])
    per_second = wall / piece
    tape = simulate(scenario=scenario.with_changes(duration=piece, **{'cycle.duration': piece}))
    deviation = np.abs(tape.true_state[1:, 0] - phi_loop[:-1]).max()
    print(f'2. solve_ivp(LSODA) per period: {wall:.1f} s for {piece:g} s simulated '
          f'-> {per_second * scenario.duration:.0f} s for 20 s (extrapolated); '
          f'max |φ_runner - φ_loop| = {deviation:.1e} rad', flush=True)

    limit = 300
    try:
        out = subprocess.run([sys.executable, '-c', IOSYS_SCRIPT], capture_output=True, text=True,
                             timeout=limit, env=PLAIN_PYTHON)
        iosys = float(out.stdout.strip().splitlines()[-1]) if out.returncode == 0 else math.nan
        note = '' if out.returncode == 0 else f' (failed: {out.stderr.strip().splitlines()[-1]})'
    except subprocess.TimeoutExpired:
        iosys, note = math.nan, f' (did not finish within {limit} s)'
    print(f'3. python-control input_output_response, 2 s piece: '
          f'{iosys:.1f} s{note}', flush=True)

    print('ratios (per simulated second, median runner):')
    runner_rate = median / scenario.duration
    print(f'   solve_ivp loop / runner = {per_second / runner_rate:.0f}x')
    if math.isfinite(iosys):
        print(f'   input_output_response / runner = {iosys / piece / runner_rate:.0f}x')
    print(f'goal: runner <= 0.2 s ({"met" if median <= 0.2 else "not met"}: median {median:.3f} s); '
          f'>= 50x the solve_ivp loop ({"met" if per_second / runner_rate >= 50 else "not met"})')
    return 0


if __name__ == '__main__':
    if len(sys.argv) == 3 and sys.argv[1] == '--solve-ivp-loop':
        wall, phi = solve_ivp_loop(Scenario(duration=20.0), float(sys.argv[2]))
        print(json.dumps({'wall': wall, 'phi': phi.tolist()}))
        sys.exit(0)
    sys.exit(main())
