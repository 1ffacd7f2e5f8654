# Overlay on Table 1: the simulation of Figs. 4-5 of the paper, "50 % damping
# increase" (the induced angle alpha_i scaled by 1.5) and a 0.47 deg output offset
# (added to the measured pitch angle: the encoder's absolute-zero uncertainty).
description: Table 1 with the paper's 50 % damping increase and 0.47 deg offset (Figs. 4-5)
base: table1
damping_scale: 1.5
angle_offset_deg: 0.47
