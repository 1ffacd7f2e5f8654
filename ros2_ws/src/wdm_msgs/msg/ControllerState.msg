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
# Input guard and fault/resume protocol (wdm_core/input_guard.py, wdm_core/resume.py).
# Encoder samples rejected since start (non-finite, outside [theta_min_deg, theta_max_deg], a jump
# faster than max_theta_rate_deg_s, a stamp in the future, or marked fault by the source).
uint32 rejected_samples
# Why the command is the safe hold (HOLD_NONE while controlling).
uint8 hold_reason
uint8 HOLD_NONE=0
uint8 HOLD_NO_SAMPLE=1
uint8 HOLD_STALE=2
uint8 HOLD_FUTURE_STAMP=3
uint8 HOLD_REJECTED=4
uint8 HOLD_SOURCE_FAULT=5
uint8 HOLD_STEP_ERROR=6
uint8 HOLD_RECOVERING=7
# Fault/resume phase: RUN (controlling, adapting if enabled), HOLD (safe command, adaptation frozen),
# RAMP (blending from the held angle back onto the maneuver, adaptation still frozen).
uint8 resume_phase
uint8 PHASE_RUN=0
uint8 PHASE_HOLD=1
uint8 PHASE_RAMP=2
