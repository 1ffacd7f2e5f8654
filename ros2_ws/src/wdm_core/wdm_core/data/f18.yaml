# 1/32-scale F-18 test model filled with heavy foam (the paper's Fig. 15): "not very
# large aerodynamically, had an inertia equal to about one-half that of the
# manipulator itself".  Plausible, parameterized stand-in (forms as in delta_wing.yaml):
#   - added_inertia 0.050 kg m^2 = 0.5 x Table 1's J = 0.100 (the paper's statement;
#     the adaptive inertia estimate then converges near 1.5 J, as the paper reports);
#     it includes the mount/sting (a 0.8 kg model with 0.25 m radius of gyration about the axle);
#   - mass 0.8 kg ("heavy foam") with the c.g. 3 cm ahead of the axle: a nose-down
#     gravity moment of 0.24 N m cos(theta);
#   - a small aerodynamic moment: wing area 37.2 m^2 / 32^2 = 0.036 m^2, aerodynamic
#     centre 1 cm behind the axle (mildly stable), C_N slope ~3/rad (aspect ratio 3.5),
#     LEX/separated-flow term 1.0: |M_m,aero| <= 0.12 N m over 0..30 deg at 18.4 m/s
#     (about 5 % of the control wing's moment).
name: f18
area: 0.036            # m^2
incidence_deg: 0.0
x_cp: -0.01            # m
cn_linear: 3.0
cn_quadratic: 1.0
damping: 0.0           # N m s/rad
mass: 0.8              # kg
cg_distance: 0.03      # m
cg_angle_deg: 180.0    # c.g. ahead of the axle
added_inertia: 0.050   # kg m^2
design:
  inertia_ratio_target: 0.5
  maneuver_range_deg: [0.0, 30.0]
  plant: experiment
