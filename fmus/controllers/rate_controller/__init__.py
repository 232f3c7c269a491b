"""The RateController FMU: the rate-based constant-gain scheme (servovalve currents)."""
