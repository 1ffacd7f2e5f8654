# Table 2 of Magill, Komerath & Dorsey: "Values of known terms for control law".
# What the adaptive controller knows (M_a1,k, M_a2, M_g,k, J_nom); not the plant.
# SI units; *_deg in degrees.  `inertia` holds J_nom.
description: Table 2 known terms of the control law (controller side)
psi_deg: 30.0
gamma_deg: 30.0
c: 0.267               # 26.7 cm (Table 1 has 31.5 cm: a deliberate known-term error)
mass: 0.607            # kg
inertia: 0.109         # J_nom, kg m^2
arm_length: 0.457      # m
wing_area: 0.031       # m^2
q_inf: 201.3           # Pa
u_inf: 18.5            # m/s
lift_slope: 4.4        # dL/dalpha = 4.4 q S N/rad
drag_coeffs: [5.25, -0.35, 0.063]   # D = q S (5.25 a^2 - 0.35 a + 0.063) N
damping_scale: 1.0
angle_offset_deg: 0.0
stall_enabled: false
arm_normal_cda: 0.0    # the controller's known part has no arm term
gravity: 9.81
