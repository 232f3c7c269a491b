"""The Setpoint reference result (not model code: no FMU bundles this folder)."""
