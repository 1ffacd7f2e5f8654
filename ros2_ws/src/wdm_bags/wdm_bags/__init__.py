"""Recording, replay and offline analysis of WDM rig bags (rosbag2 layout, MCAP storage)."""
