"""The wrench_setpoint reference result (not model code: no FMU bundles this folder)."""
