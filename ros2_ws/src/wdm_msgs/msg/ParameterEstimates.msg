# The adaptive controller's parameter estimates after a control step.
# header.stamp: the time of the control step.
std_msgs/Header header
# Estimates beta_0..beta_3 of the unknown-moment basis weights, N*m.
float64[4] beta
# Inertia ratio Lambda = J_bar / J_nom (dimensionless).
float64 inertia_ratio
# Inertia estimate J_bar = Lambda * J_nom in kg*m^2.
float64 inertia
# True when adaptation is enabled.
bool adapting
# True when |e| was inside the deadband, so no update was made this step.
bool in_deadband
# Excitation and fit of the prediction-error law (adaptation_law prediction_error; NaN with the paper's law):
# running RMS of the prediction error, N*m (time constant pe_rms_time_s).
float64 prediction_error_rms
# Trace of the covariance P (mixed units: (N*m)^2 for beta, 1 for Lambda).
float64 covariance_trace
# Smallest eigenvalue of P (same units): the least-excited direction is the largest 1/eig.
float64 covariance_min_eig
