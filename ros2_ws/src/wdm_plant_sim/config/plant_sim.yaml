# Plant simulator parameters (start: scripts/run_node.sh wdm_plant_sim plant_sim
#   --ros-args --params-file ros2_ws/src/wdm_plant_sim/config/plant_sim.yaml).
# Defaults: the Table 1 validation rig, real time, publishing at the paper's 61.03 Hz.
plant_sim:
  ros__parameters:
    plant_params: table1          # wdm_core data name (table1, experiment, validation_fig4) or a YAML path
    test_model: none              # none | delta_wing | f18 | a YAML path
    u_inf: 0.0                    # m/s; 0 = the parameter file's speed (the experiments use 18.4)
    q_inf: -1.0                   # Pa; < 0 = derived from u_inf with the file's air density
    inertia: 0.0                  # kg m^2 of the manipulator; 0 = the file's value
    # damping_scale, angle_offset_deg, stall_enabled: not set here, so plant_params' values apply
    # (table1: 1.0, 0.0 deg, false; experiment: damping 1.5).  Set one to replace the file's value:
    # damping_scale (scale on the induced angle, the paper's Figs. 4-5: 1.5), angle_offset_deg
    # (added to the measured pitch angle, the paper's 0.47), stall_enabled (NACA 0012 stall near 10.5 deg).
    servo_rate_limit_deg_s: 400.0
    servo_min_deg: -45.0
    servo_max_deg: 45.0
    servo_time_constant_s: 0.02
    counts_per_rev: 2048
    publish_rate_hz: 61.03        # real-time mode; 500 Hz and more work
    integration_rate_hz: 1000.0   # RK4 sub-step rate (>= 1 kHz)
    theta0_deg: 0.0               # initial pitch angle (at rest, servo at the trim incidence)
    lockstep: false               # true: publish /clock, wait for each command (wdm_plant_sim/plant_sim.py docstring)
    step_period_s: 0.016385384237260364   # lockstep period, 1/61.03 s
    max_sim_time_s: 0.0           # 0 = unlimited; else exit 0 when reached
    ready_wait_for: ''            # lockstep: nodes whose /wdm/ready announcement the first sample waits for
    turbulence_rms: 0.0           # N m, turbulence torque RMS (0 = off; wdm_core.plant.Realism)
    turbulence_bandwidth_hz: 1.0  # Hz, its first-order corner frequency
    encoder_jitter_counts: 0.0    # counts, Gaussian jitter before quantization (0 = off)
    noise_seed: 0                 # same seed, same turbulence and jitter
