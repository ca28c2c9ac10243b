"""Simulated experiments without the node graph: the lockstep runner and what feeds it.

* :mod:`.scenario`: a run's plant, sensors, controller, estimator and cycle, from YAML;
* :mod:`.lockstep`: the in-process 10 kHz runner over the same cores as the nodes (a tape);
* :mod:`.sweep`: many scenarios in parallel, one bag and summary each;
* :mod:`.closedloop_runs`: the fit/validation pairs of closed-loop runs the residual search is
  tested on;
* :mod:`.warmup`: compile and cache every numba kernel once (run by setup).
"""
