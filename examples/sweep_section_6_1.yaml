# Section 6.1 in simulation: open-loop LuGre compensation (Freidovich) on the zero cycle with the
# estimator's parameters varied around Table C.2 while the plant keeps the Table C.2 set.
#   furuta sweep examples/sweep_section_6_1.yaml -o out/sweep_6_1
base:
  duration: 20.0
  estimator: {model: lugre_freidovich}
  cycle: {kind: zero}
decimate: 10
runs:
  - {name: nominal}
  - {name: no_compensation, changes: {estimator.model: none}}
  - name: forces_plus_30pct
    scale: {estimator.params.F_c_pos: 1.3, estimator.params.F_c_neg: 1.3,
            estimator.params.F_s_pos: 1.3, estimator.params.F_s_neg: 1.3}
  - name: forces_minus_30pct
    scale: {estimator.params.F_c_pos: 0.7, estimator.params.F_c_neg: 0.7,
            estimator.params.F_s_pos: 0.7, estimator.params.F_s_neg: 0.7}
  - {name: v_s_x10, scale: {estimator.params.v_s: 10}}
  - {name: v_s_div10, scale: {estimator.params.v_s: 0.1}}
  - {name: sigma_0_x10, scale: {estimator.params.sigma_0: 10}}
  - {name: sigma_0_div10, scale: {estimator.params.sigma_0: 0.1}}
  - {name: sigma_1_x10, scale: {estimator.params.sigma_1: 10}}
  - {name: sigma_1_0, changes: {estimator.params.sigma_1: 0.0}}
