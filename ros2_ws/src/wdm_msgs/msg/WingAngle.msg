# The measured wing incidence (encoder on the wing axle).
# header.stamp: the time the wing encoder was sampled.
std_msgs/Header header
# Wing incidence phi in rad.
float64 phi
