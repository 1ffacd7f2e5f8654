# The adaptive controller's internal state after a control step.
# header.stamp: the time of the control step.  Angles in rad, rates in rad/s,
# accelerations in rad/s^2, moments in N*m.
std_msgs/Header header
float64 theta_d
float64 theta_d_dot
float64 theta_d_ddot
# Estimates of the pitch angle and its derivatives from the encoder.
float64 theta
float64 theta_dot
float64 theta_ddot
# Tracking error e = theta_d - theta and its derivative.
float64 e
float64 e_dot
# Augmented error e1 = e_dot + k_e * e (rad/s).
float64 e1
# Generalized input (N*m) and the wing incidence command (rad) before saturation.
float64 xi
float64 phi_cmd
# Index of the maneuver repetition (0 = first).
uint32 maneuver_cycle
# Age of the encoder sample used in this step, s.
float64 sample_age
