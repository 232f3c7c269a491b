"""The ForceController FMU: the force-based constant-gain scheme with gravity feed-forward."""
