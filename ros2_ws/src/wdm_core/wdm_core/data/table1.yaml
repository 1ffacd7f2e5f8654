# Table 1 of Magill, Komerath & Dorsey: "Values of parameters used in simulations".
# The plant simulator's default: the model-validation configuration of Figs. 3-5
# (no test model, tunnel at 17.1 m/s, q_inf = 174.3 Pa).  SI units; *_deg in degrees.
description: Table 1 rig (validation configuration, no test model)
psi_deg: 30.0          # arm attachment angle Psi
gamma_deg: 30.0        # c.g. angle gamma
c: 0.315               # c.g. distance from the pitch axle, m (31.5 cm)
mass: 0.607            # W as a mass, kg (weight = mass * gravity)
inertia: 0.100         # J of the rotating assembly, kg m^2
arm_length: 0.457      # l, m (45.7 cm)
wing_area: 0.031       # S, m^2 (both control wings)
q_inf: 174.3           # dynamic pressure, Pa (air density 2q/U^2 = 1.192 kg/m^3)
u_inf: 17.1            # freestream speed, m/s
lift_slope: 3.84       # dL/dalpha = 3.84 q S N/rad
drag_coeffs: [2.1, 0.0, 0.063]   # D = q S (2.1 a^2 + 0.063) N, a in rad
damping_scale: 1.0     # scale on the induced angle alpha_i (Figs. 4-5 use 1.5)
angle_offset_deg: 0.0  # added to the measured pitch angle (Figs. 4-5 use 0.47)
# Not in Table 1 (the paper's simulation had none of these): off by default.
stall_enabled: false   # linear lift, as the paper assumes
stall_angle_deg: 11.0  # NACA 0012 near Re 1e5 stalls at about 10-11 deg (lift peaks near 10 deg)
stall_width_deg: 1.5   # half width of the smooth lift break
post_stall_lift: 1.0   # post-stall C_L = 1.0 sin(2 alpha) (flat plate)
arm_normal_cda: 0.0    # C_n * A of arm + servo for N_arm, m^2 ("no terms for drag on the arm or servo")
gravity: 9.81          # m/s^2
