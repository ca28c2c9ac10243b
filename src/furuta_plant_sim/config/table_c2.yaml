# The thesis's parameter set (Table C.2, section 4.1), in the units of furuta_ws:
# lengths m, masses kg, inertias kg m², torques Nm, angles rad, velocities rad/s.
plant:
  R: 0.254        # arm length l_a [m]
  L: 0.421        # pendulum mass distance l_p [m]
  L2: 0.2105      # rod centre of gravity l_2 = l_p/2 [m]
  m: 0.015        # pendulum mass m_p [kg]
  m2: 0.02        # rod mass m_2 [kg]
  J: 0.0014       # arm + motor inertia [kg m²] (section 4.1)
  # J_P omitted: uniform rod, m2 L²/12
  k_u: 10.96      # voltage constant [V/Nm] (section 4.1)
  u_max: 10.0     # socket voltage limit [V]
friction:
  F_c_pos: 0.014
  F_c_neg: 0.012
  F_s_pos: 0.019
  F_s_neg: 0.017
  v_s: 0.04       # [rad/s]
  sigma_0: 340.0  # [Nm/rad]
  sigma_1: 1.0    # [Nm s/rad]
  v_d: 0.006      # [rad/s]
  delta_d: 2.0
  F_v_pos: 0.00023
  F_v_neg: 0.00022
  dahl_F_c: 0.014
  dahl_sigma_0: 340.0
  dahl_exponent: 1.0
  thres_coul_vel: 1.0e-4
  thres_coul_cont: 1.0e-4
  rho_obs1: 1.0e4
  rho_obs2: 1.0e5
  rho2_obs2: 2.0
