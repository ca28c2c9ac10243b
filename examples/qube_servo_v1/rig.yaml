# The Quanser QUBE-Servo v1 of data/qube_koopman_train (Dahdah & Forbes, arXiv:2303.15318): how its
# episode files map onto the plant of eqs. 2.25/2.26, its controller, and its identified plant.
# Read by `furuta identify --kind furuta --rig` and `furuta predict --rig` (docs/rig_identification.md).
columns:               # role: the episode file's column
  t: t                 # [s], 500 Hz
  arm: theta           # arm angle [rad]
  pendulum: alpha      # pendulum angle [rad], 0 upright
  target_arm: target_theta
  target_pendulum: target_alpha
  feedforward: feedforward   # [V], added to the controller's output
  input: plant_input         # the voltage applied [V] (output + feedforward, saturated)
signs:                 # thesis coordinates (eq. 2.28) = sign · the file's column
  arm: 1               # φ = theta
  pendulum: -1         # θ = −alpha: the file's alpha counts the other way round
encoder_counts: [2048, 2048]
controller:            # controller.toml: kp_/kd_ per channel, the derivative filter's tau
  file: controller.toml
  channels: [theta, alpha]
  sample_time_s: 0.002
  u_max: 10.0          # [V]
skip_samples: 500      # the paper drops the first second (the filter's start transient)
velocity_samples: 10   # the initial velocities from the first 11 samples after the drop
nominal:               # what fixes the scale the data leaves free (SOURCE.txt's values)
  pendulum_mass_kg: 0.024
  pendulum_first_moment_kg_m: 1.548e-3   # m_p L_p / 2
  motor_resistance_ohm: 8.4
plant: plant.yaml      # identified from the 28 training episodes (README.md beside this file)
