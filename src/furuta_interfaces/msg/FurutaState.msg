# State of the Furuta pendulum in the order of eq. 2.28: x = (phi, phi_dot, theta, theta_dot).
# theta = 0 is the upright pendulum, theta = pi the hanging one (section 2.2.1).
std_msgs/Header header
float64 phi        # arm angle about the motor axis [rad]
float64 phi_dot    # arm angular velocity [rad/s]
float64 theta      # pendulum angle from upright [rad]
float64 theta_dot  # pendulum angular velocity [rad/s]
