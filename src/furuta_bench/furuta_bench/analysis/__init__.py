"""Offline analysis of recorded runs: scoring, identification, the residual search.

* :mod:`.dataio`: runs from bags, CSV and MAT files, as columns on one time axis;
* :mod:`.score`: the error covariance Q per cycle window and scheme (eqs. 3.20-3.21);
* :mod:`.identification`: friction parameters from the chapter-4 experiments;
* :mod:`.residual`: the residual between model and data, searched for the effect it lacks;
  :mod:`.weakform` carries that search to closed-loop Furuta runs (both rows of eqs.
  2.25/2.26 in weak form), :mod:`.free_arm` to a free arm by simulation;
  :mod:`.residual_report` prints, plots and exports what was found;
* :mod:`.closeloop`: the chain end to end on the simulator, Q11 before and after.
"""
