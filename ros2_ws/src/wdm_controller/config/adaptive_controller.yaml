# adaptive_controller parameters (defaults; docs/controller.md explains each choice).
# Start: scripts/run_node.sh wdm_controller adaptive_controller --ros-args --params-file <this file>
# The experiment files (delta_adaptive.yaml, ...) are layered on top of this one, for the ROS nodes
# and for the batch runner (wdm_batch) alike.
adaptive_controller:
  ros__parameters:
    trigger: timer              # timer: 61.03 Hz, newest sample | sample: one step per sample (lockstep)
    timing_mode: executor       # timer trigger: executor (rclpy timer) | thread (own thread, absolute deadlines)
    thread_priority: 0          # timing_mode thread: SCHED_FIFO priority 1..99 (0 = normal scheduling)
    ready_wait_for: ''          # trigger sample (lockstep): nodes whose /wdm/ready handshake the first step waits for
    rate_hz: 61.03              # the paper's T = 0.0164 s
    known_terms: table2         # the controller's known terms (Table 2)
    trajectory: baseline        # baseline | high_rate | large_high_rate
    kp: 180.0                   # 1/s^2: xi = J_bar (theta_d_ddot + kd e_dot + kp e) - ...
    kd: 8.0                     # 1/s
    ke: 8.0                     # 1/s, e1 = e_dot + ke e
    g1: 0.08                    # beta adaptation gain (paper: 0.08 with g2 = 0)
    g2: 0.0                     # inertia-ratio adaptation gain (paper: 0.001 with g1 = 0.008)
    deadband_deg: 1.4           # no update while |e| < 1.4 deg
    cutoff_hz: 14.3             # estimator filter cutoff
    j_nom: 0.0                  # kg m^2; 0 = Table 2's 0.109
    pd_form: inertia_scaled     # inertia_scaled (Eq. 3) | literal (as printed)
    adaptation_units: deg       # e1 in deg/s in the update laws (reading (b))
    update_sign: lyapunov       # lyapunov | paper
    saturation_policy: skip     # skip: no update on a saturated step
    inertia_regressor: measured # measured: theta_ddot estimate (paper) | desired: theta_d_ddot
    phi_min_deg: -45.0          # servo travel (wdm_plant_sim default)
    phi_max_deg: 45.0
    adapt: true
    basis: [gravity, stiffness, damping, stiffness_nl]  # the paper's four basis functions (wdm_core/basis.py)
    # beta_initial (N m per unit of F_i, cold start) and gain_weights: one per basis function; unset = 0 / 1 each
    inertia_ratio0: 1.0
    projection: false           # beyond the paper, off by default
    inertia_ratio_min: 0.3
    inertia_ratio_max: 3.0
    beta_bound: 5.0             # N m
    estimates_file: ''          # warm start file; missing/unreadable: warning, cold start; out-of-range values: exit 2
    estimates_file_required: false  # true: a missing/unreadable estimates_file refuses start-up (exit 2)
    safe_phi_deg: 0.0           # held while samples are stale, rejected or marked fault; inside [phi_min_deg, phi_max_deg]
    stale_periods: 3.0
    adaptation_law: gradient    # gradient (the paper's) | prediction_error (RLS, wdm_core/adaptation.py)
    pe_filter_lambda: 5.0       # rad/s, filter lambda^2/(s+lambda)^2 on both sides of the plant equation
    pe_forgetting: 0.03         # 1/s, forgetting rate while tr(P) < pe_trace_max
    pe_trace_max: 100.0         # covariance trace bound
    pe_p0: 20.0                 # (N m)^2, P0 of each beta_i
    pe_p0_inertia_ratio: 0.5    # P0 of Lambda (smaller: no Lambda jump in the unexcited start)
    pe_noise: 1.0               # (N m)^2, sample weight
    pe_inertia_ratio_min: 0.5   # projection of Lambda
    pe_inertia_ratio_max: 2.0
    # pe_beta_min / pe_beta_max: box of beta, one per basis function; unset = -/+ each function's pe_bound
    # in wdm_core/basis.py
    pe_rms_time_s: 5.0          # s, running RMS of the prediction error
    servo_compensation: false   # beyond the paper: command phi for where the servo will be (wdm_core/servo_comp.py)
    comp_servo_time_constant_s: 0.02   # s, the servo lag the compensation assumes (plant_sim default)
    comp_servo_rate_deg_s: 400.0       # deg/s, the servo rate limit it assumes
    # input guard and fault/resume protocol (README "Faults and safe hold")
    theta_min_deg: -90.0        # plausible pitch range: a sample outside is rejected
    theta_max_deg: 90.0
    max_theta_rate_deg_s: 1000.0  # a faster change between two samples is a jump: rejected
    max_future_s: 0.1           # timer trigger: a stamp further ahead of the clock is rejected, s
    resume_samples: 10          # after a fault: good samples (estimator restart) before the resume ramp
    resume_ramp_s: 1.5          # s, blend from the held angle onto the running maneuver, adaptation frozen
    fault_rollback_s: 3.0       # s, on a fault the estimates return to their value this long before
    brief_gap_s: 0.25           # s, only stale samples for up to this long: a gap, control carries on
