# Step cycle with the high-gain observer in the loop, a quantised encoder and noisy sensors,
# open-loop LuGre compensation (Freidovich), and a plant whose friction varies with the arm angle
# (an effect the estimator is not told about).
#   furuta sim examples/scenario_observer_step.yaml --bag out/observer_step
name: observer_step
duration: 20.0
seed: 7
initial_state: [0.0, 0.0, 0.1, 0.0]
effects:
  position_friction_amplitude: 0.2   # friction 20 % higher and lower around the circle
sensor:
  quantization: 1.0e-4               # rad (section 4.2.3)
  noise_std: [0.0, 2.0e-3, 0.0, 2.0e-3]
controller:
  feedback: observer                 # velocities from the observer, angles measured
estimator:
  model: lugre_freidovich
  params: {sigma_1: 0.0}             # section 6.1.5: the direct term does not help
cycle:
  kind: step
  duration: 20.0
