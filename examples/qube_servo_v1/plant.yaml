# Identified by `furuta identify --kind furuta --rig examples/qube_servo_v1` from 28 episodes
# (docs/rig_identification.md). A plant_sim parameters file:
# plant_sim, the lockstep runner, the controller and the observer read it.
plant:
  R: 0.0798022199398862
  L: 0.06449999999999999
  L2: 0.06449999999999999
  m: 0.012
  m2: 0.012
  J_P: 1.9533214518019983e-05
  J: 0.00020277244288195164
  k_u: 141.0832544645204
  u_max: 10.0
effects:
  motor_resistance_ohm: 8.4
  motor_torque_constant: 0.059539312669544577
  motor_emf_constant: 0.08100462814909908
  pendulum_viscous: 2.5518799650555647e-05
  motor_voltage_offset_v: 0.0735602863645272
  drive_dead_time_s: 0.0015357308949751022
  arm_spring_nm_per_rad: 0.0016927530084668656
  arm_friction_model: coulomb_tanh
plant_friction:
  F_c_pos: 0.0003132950320148378
  F_c_neg: 0.0003132950320148378
  F_s_pos: 0.0003132950320148378
  F_s_neg: 0.0003132950320148378
  F_v_pos: 0.0
  F_v_neg: 0.0
  coulomb_reg_vel: 0.05
