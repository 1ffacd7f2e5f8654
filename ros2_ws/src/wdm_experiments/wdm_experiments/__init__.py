"""The WDM rig's experiments: configurations (config/), the batch runner CLI, the robustness matrix,
the open-loop excitation node, model fitting, and the experiment runner (the nodes of an experiment
started, watched and stopped by wdm_ros.supervisor)."""
