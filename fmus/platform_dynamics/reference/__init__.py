"""Independent computations of the PlatformDynamics FMU (not model code: no FMU bundles this folder)."""
