# Overlay on Table 1 for the paper's tracking experiments (Figs. 10-15): the Table 1
# rig with the 50 % damping increase of Figs. 4-5 and the tunnel at 18.4 m/s.
# q_inf is derived from u_inf with Table 1's air density (1.192 kg/m^3): 201.8 Pa.
# No angle offset here (the 0.47 deg is a property of the validation comparison);
# add angle_offset_deg: 0.47 to model the encoder's zero error too.
description: Table 1 rig, damping x1.5, tunnel at 18.4 m/s (tracking experiments)
base: table1
damping_scale: 1.5
u_inf: 18.4
