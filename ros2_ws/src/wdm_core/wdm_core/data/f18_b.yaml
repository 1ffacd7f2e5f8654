# Second test-model set (issue 11): an F-18-like model with its c.g. BEHIND the pitch axle (f18.yaml has it
# 3 cm ahead): a tail-heavy nose-up gravity moment of +0.27 N m cos(theta) that the control wing must hold
# (less authority left, the rig's trim incidence shifts down), a different inertia (0.035 kg m^2, 35 % of
# Table 1's J) and stronger aerodynamics (1/24 scale: 0.065 m^2, K_p = 3.5, x_cp 1.5 cm behind the axle).
name: f18_b
area: 0.065            # m^2 (37.2 m^2 / 24^2)
incidence_deg: 0.0
x_cp: -0.015           # m
cn_linear: 3.5
cn_quadratic: 1.2
damping: 0.002         # N m s/rad (sting and model wake)
mass: 0.9              # kg
cg_distance: 0.03      # m
cg_angle_deg: 0.0      # c.g. BEHIND the axle along the model axis
added_inertia: 0.035   # kg m^2
design:
  maneuver_range_deg: [0.0, 30.0]
  plant: experiment
