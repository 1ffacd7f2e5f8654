# Experiment open_loop_excitation (the paper's model-validation input, Figs. 3-5): a multi-frequency
# wing-incidence excitation (wdm_experiments' excitation node) applied open loop to the plant simulator.
# Plant: Table 1 at 17.1 m/s with the paper's 50 % damping increase (no test model).
plant_sim:
  ros__parameters:
    plant_params: table1
    damping_scale: 1.5
    test_model: none
    theta0_deg: 8.3             # about the rest angle for phi = 0
    lockstep: true
excitation:
  ros__parameters:
    offset_deg: 0.0
    amplitudes_deg: [4.0, 3.0, 2.0]
    frequencies_hz: [0.1, 0.37, 0.83]
    phases_deg: [0.0, 60.0, 150.0]
    ramp_s: 2.0
