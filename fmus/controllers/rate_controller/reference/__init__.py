"""The rate_controller reference result (not model code: no FMU bundles this folder)."""
