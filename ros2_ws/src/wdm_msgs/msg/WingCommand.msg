# Wing incidence command from the controller.
# header.stamp: the time of the control step that computed it.
std_msgs/Header header
# Wing incidence command phi in rad (relative to the arm).
float64 phi
# Generalized input xi = M_a2 * phi in N*m.
float64 xi
# True when phi was clipped at the servo's travel limit.
bool saturated
