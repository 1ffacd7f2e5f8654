# Experiment delta_high_rate_beyond (issue 11): the maneuver and test model of delta_high_rate (Fig. 13: delta_wing, high_rate maneuver,
# cold start), with the best law and options found beyond the paper: the prediction-error law
# (recursive least squares on the filtered plant equation, bounded-trace forgetting, Lambda projected to
# [0.5, 2], box bounds on beta; wdm_core/adaptation.py) and servo-lag compensation (wdm_core/servo_comp.py).
# docs/controller.md ("Beyond the paper") has the derivation and the measured results.
# Layered on plant_sim.yaml and adaptive_controller.yaml like the paper's experiments
# (scripts/experiment.sh delta_high_rate_beyond, wdm_batch --experiment delta_high_rate_beyond).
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
    trajectory: high_rate
    adapt: true
    adaptation_law: prediction_error
    servo_compensation: true
