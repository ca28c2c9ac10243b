# The Quanser QUBE-Servo rotary pendulum in the thesis's plant parameters (eq. 2.25), from the
# nominal values in data/qube_koopman/SOURCE.txt. A plant_sim parameters file
# (`plant_sim --ros-args -p params_file:=examples/plant_qube_servo.yaml`) and `furuta residual
# --plant` read the same `plant:` section.
#
# The QUBE's pendulum is a uniform rod (m_p 0.024 kg, length L_p 0.129 m); the thesis's model has
# a point mass m at L plus a rod m2 with its centre of gravity at L2 and inertia J_P about it. Half
# the rod's mass at its centre for each keeps C1 = m_p L_p²/3, C2 = m_p L_p/2, C3 = m_p L_r² exact:
# m = m2 = 0.012, L = L2 = L_p/2, J_P = m_p L_p²/12. The arm (m_r 0.095 kg, L_r 0.085 m, a rod
# about its end) with the motor rotor (4e-6) and hub (0.0106 kg, r 0.0111 m):
# J = m_r L_r²/3 + 4e-6 + 0.0106 · 0.0111²/2 = 2.334e-4 kg m². k_u = R_m / k_t = 200 V/Nm (a
# static voltage-to-torque factor; the motor's back-EMF is applied by `furuta residual` from
# R_m, k_t and k_m, given with --set).
plant:
  R: 0.085
  L: 0.0645
  L2: 0.0645
  m: 0.012
  m2: 0.012
  J_P: 3.3282e-05
  J: 2.334e-04
  k_u: 200.0
  u_max: 10.0
