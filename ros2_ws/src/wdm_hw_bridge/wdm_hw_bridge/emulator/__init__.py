"""Emulated rig hardware: the serial board on a pseudo-terminal and a sysfs-like tree,
both driven by ``wdm_core.plant.Plant``.  Used by the tests and demos; not by the bridge."""
