"""furuta_plant_sim: Furuta pendulum model (eqs. 2.24-2.31), parameters and the simulated plant."""
