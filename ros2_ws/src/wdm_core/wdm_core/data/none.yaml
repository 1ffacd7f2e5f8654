# No test model attached (M_m = 0, no added inertia): the validation configuration.
name: none
