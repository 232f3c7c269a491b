"""Errors raised by the pure models (no FMI imports)."""


class ModelError(ValueError):
    """A user-facing model error: a bad parameter, a bad input, a singular pose.

    The message names the parameter, input or cause. The FMU plumbing (fmus/common/slave.py) logs it
    at error status and refuses the step (pythonfmu reports that as fmi2Discard); the pure models
    raise it directly to Python callers.
    """


class KinematicsError(ModelError):
    """Forward kinematics did not converge, or a pose is singular."""
