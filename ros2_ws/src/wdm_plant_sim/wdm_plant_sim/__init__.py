"""ROS 2 plant simulator node of the WDM rig (wiring only; the math is in wdm_core)."""
