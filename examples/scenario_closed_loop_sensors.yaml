# The pendulum balanced in closed loop as a digital rig measures it, for `furuta residual`:
# Table C.2 plant and friction, discrete LQ at 10 kHz, both angles from 4096-count encoders
# (2π/4096 rad), velocities by first difference and a 50 Hz low-pass, the applied torque
# reported as commanded (all a bridge knows), and a 4 mNm PRBS dither keeping the loop excited.
# The chirp of eq. 3.18 restarts every 20 s, as the bench's chirp windows follow one another.
# Add an effect the model is not told about with --set effects.NAME=VALUE, e.g.
#   furuta sim examples/scenario_closed_loop_sensors.yaml --set effects.ripple_amplitude=0.003 \
#       --set effects.ripple_harmonic=12 --decimate 10 --bag out/ripple_chirp
#   furuta sim examples/scenario_closed_loop_sensors.yaml --set effects.ripple_amplitude=0.003 \
#       --set effects.ripple_harmonic=12 --cycle step --duration 20 --set seed=1 --decimate 10 \
#       --bag out/ripple_step
#   furuta residual out/ripple_chirp --validate out/ripple_step --json
name: closed_loop_sensors
duration: 60.0
initial_state: [0.0, 0.0, 0.1, 0.0]
sensor:
  quantization: 0.0015339807878856412   # 2π/4096
  velocity: difference
  analog_filter_hz: 50.0
  applied_torque: commanded
controller:
  dither_amplitude: 0.004
  dither_period: 0.01
cycle:
  kind: chirp
  duration: 60.0
  reference: {chirp_restart: 20.0}
