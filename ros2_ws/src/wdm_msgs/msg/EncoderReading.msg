# One sample of the pitch-axle encoder.
# header.stamp: the time the encoder was sampled.
std_msgs/Header header
# Raw quadrature count (x4 decoding), as read from the board.
int64 counts
# Pitch angle Theta in rad, zero offset applied (positive nose up).
float64 angle
# Encoder resolution in counts per revolution (2048 on the paper's rig).
uint32 counts_per_rev
# True while the source reports a fault (e-stop, encoder fault, link loss): not valid for control or adaptation.
bool fault
