#!/usr/bin/env bash
# Start the emulated rig hardware and the hw_bridge on it (serial|sysfs), zero it, bring it to active;
# `run_emulated.sh stop DIR` stops a --detach run.  Same options as wdm_hw_bridge's `run_emulated`
# (ros2_ws/src/wdm_hw_bridge/wdm_hw_bridge/run_emulated.py: its docstring has them all).  Needs
# `source scripts/env.sh` and ROS_DOMAIN_ID exported.
exec python3 -m wdm_hw_bridge.run_emulated "$@"
