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
