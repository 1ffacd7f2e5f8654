# The adaptive controller's parameter estimates after a control step.
# header.stamp: the time of the control step.
std_msgs/Header header
# Estimates of the unknown-moment basis weights, one per basis function (named in basis_names, in order),
# each in N*m per unit of its function (wdm_core/basis.py).  Bags recorded before basis_names existed hold
# float64[4] beta: the paper's four (gravity, stiffness, damping, stiffness_nl); the tools read both.
float64[] beta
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
# The basis functions' names (wdm_core/basis.py), one per beta entry; the estimate's label is beta_<name>.
string[] basis_names
