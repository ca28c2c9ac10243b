# Output of one friction-estimator step (section 3.1.3: M_M = M_controller + F_F).
std_msgs/Header header
string model           # estimator model name, e.g. "lugre_freidovich" (furuta_friction.MODEL_NAMES)
float64 torque         # friction estimate F_F added to the control signal [Nm]
float64 z              # internal friction state in the Freidovich form 3.12 [Nm]; 0 for static models
float64 velocity_used  # arm velocity the estimator was fed this step [rad/s]
