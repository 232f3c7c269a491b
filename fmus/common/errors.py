"""Errors raised by the pure models (no FMI imports)."""


class ModelError(ValueError):
    """A user-facing model error: a bad parameter, a bad input, a singular pose.

    The message names the parameter, input or cause. FMU adapters turn it into fmi2Error with
    the message in the FMU log; the pure models raise it directly to Python callers.
    """
