# Experiment delta_nonadaptive (Fig. 10: the nominal linearizing controller, no adaptation).
# Layered on plant_sim.yaml and adaptive_controller.yaml and passed to both nodes by scripts/experiment.sh
# (and read the same way by wdm_batch --experiment delta_nonadaptive).
# Plant: the Table 1 rig with the paper's 50 % damping increase and the tunnel at 18.4 m/s
# (q_inf = 201.8 Pa, Table 1's air density); the controller knows only Table 2.
plant_sim:
  ros__parameters:
    plant_params: experiment    # Table 1 rig at 18.4 m/s
    damping_scale: 1.5          # also the experiment set's value (kept explicit)
    test_model: delta_wing
    theta0_deg: 15.0            # at rest at the maneuver's initial angle
    lockstep: true
adaptive_controller:
  ros__parameters:
    trigger: sample
    use_sim_time: true
    trajectory: baseline
    adapt: false
    g1: 0.0
    g2: 0.0
