# Second test-model set (issue 11): a delta wing with its centre of pressure AHEAD of the pitch axle,
# i.e. aerodynamically destabilizing, unlike delta_wing.yaml (x_cp = -0.064 m, stabilizing).  Same
# Polhamus-type form (wdm_core.model.model_moment), independent numbers: a larger, lower-sweep delta
# (0.040 m^2, aspect ratio ~1.5: K_p = 1.6, K_v = 1.8), on its rod at 20 deg incidence, centre of pressure
# 7 cm ahead of the axle: its normal force pitches the arm nose-up (+0.44 .. +1.15 N m over 0..38 deg,
# against -0.20 .. -0.42 N m for delta_wing) and lowers the rig's static stiffness dM/dtheta by 11 % at
# theta = 15 deg on the experiment plant (the rig stays statically stable; docs/plant_model.md),
# heavier (0.15 kg) with the c.g. 2 cm behind the axle.
name: delta_wing_b
area: 0.040            # m^2
incidence_deg: 20.0    # rod mounting incidence
x_cp: 0.07             # m, centre of pressure 7 cm AHEAD of the axle (destabilizing)
cn_linear: 1.6         # K_p, aspect ratio ~1.5
cn_quadratic: 1.8      # K_v
damping: 0.0           # N m s/rad
mass: 0.15             # kg
cg_distance: 0.02      # m
cg_angle_deg: 20.0     # c.g. behind the axle along the model axis
added_inertia: 0.004   # kg m^2
design:
  maneuver_range_deg: [0.0, 30.0]
  plant: experiment
