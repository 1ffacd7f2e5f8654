# Open-loop excitation for the model validation (wdm_experiments excitation).
#   scripts/run_node.sh wdm_experiments excitation --ros-args --params-file <this file>
# phi(t) = offset + sum amplitude_i sin(2 pi f_i t + phase_i), faded in/out over ramp_s.
# With the plant simulator in lockstep set trigger: sample.
excitation:
  ros__parameters:
    offset_deg: 0.0
    amplitudes_deg: [4.0, 3.0, 2.0]
    frequencies_hz: [0.2, 0.7, 1.4]
    phases_deg: [0.0, 60.0, 150.0]
    duration_s: 30.0
    ramp_s: 2.0
    trigger: timer
    rate_hz: 61.03
    min_subscribers: 1            # 2 with a recorder running: no command goes unrecorded
    # the controller's input guard (wdm_core/input_guard.py): a sample marked fault, implausible or
    # (timer) stale holds safe_phi_deg; resume after resume_samples good samples, blended over resume_ramp_s
    safe_phi_deg: 0.0
    stale_periods: 3.0
    theta_min_deg: -90.0
    theta_max_deg: 90.0
    max_theta_rate_deg_s: 1000.0
    max_future_s: 0.1
    resume_samples: 10
    resume_ramp_s: 1.5
