# Delta-wing test model (the paper's Figs. 10-14): "fairly light but aerodynamically
# very large, accounting for about 25 % of the aerodynamic pitching moment",
# mounted on the end of a rod at 30 deg incidence.  The paper gives no geometry or
# formulas; this is a plausible, parameterized stand-in (see wdm_core.model.model_moment):
#   normal force N = q * area * C_N(alpha_m),
#   C_N = cn_linear sin(a)cos(a) + cn_quadratic sin(a)|sin(a)|   (Polhamus-type form),
#   alpha_m = theta + incidence + induced angle of the centre of pressure,
#   aerodynamic moment = x_cp * N  (x_cp < 0: centre of pressure behind the axle,
#   nose-down, statically stabilizing), plus gravity mass g cg_distance cos(theta + cg_angle).
# What "25 %" means here: over the maneuver range theta = 0..30 deg, at rest and
# trimmed (phi = equilibrium_phi) on the experiment plant (Table 1, 18.4 m/s),
#   mean|M_m,aero| / (mean|M_m,aero| + mean|M_a|) = 0.25,
# M_a being the manipulator's (control wing's) aerodynamic moment.  x_cp was chosen
# to give this; test_core_params_models.py checks it (0.22..0.28).
name: delta_wing
area: 0.024            # m^2: slender delta, ~75 deg sweep, 0.30 m root chord (control wings: 0.031)
incidence_deg: 30.0    # rod mounting incidence (the paper's 30 deg)
x_cp: -0.064           # m, centre of pressure 6.4 cm behind the axle along the model axis
cn_linear: 1.0         # potential-flow normal-force constant K_p for aspect ratio ~1
cn_quadratic: 1.2      # vortex/separated-flow constant K_v, reduced for vortex burst at 30-60 deg
damping: 0.0           # N m s/rad extra pitch damping (the induced angle at x_cp already adds some)
mass: 0.06             # kg: "fairly light" (balsa/plastic delta + rod)
cg_distance: 0.05      # m
cg_angle_deg: 30.0     # c.g. behind the axle along the model axis (same convention as gamma)
added_inertia: 0.0015  # kg m^2 about the axle (1.5 % of J: "the inertia was assumed known")
design:
  moment_share_target: 0.25
  maneuver_range_deg: [0.0, 30.0]
  plant: experiment
