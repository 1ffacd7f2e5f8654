"""WDM adaptive controller node package (wiring only; the math is in wdm_core.control)."""
