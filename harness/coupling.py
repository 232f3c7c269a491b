"""The input couplings, by their earlier address: `harness.master.couplings` is where they live."""

from harness.master.couplings import (
    AUTO,
    AUTO_COUPLING,
    COUPLINGS,
    DEFAULT_COUPLING,
    JUMP_RATIO,
    SCHEMES,
    Coupling,
    Extrapolation,
    Scheme,
    ZeroOrderHold,
    average_weights,
    coupled_value,
    jumped,
    make_coupling,
    resolve_coupling,
)

__all__ = [
    "AUTO",
    "AUTO_COUPLING",
    "COUPLINGS",
    "DEFAULT_COUPLING",
    "JUMP_RATIO",
    "SCHEMES",
    "Coupling",
    "Extrapolation",
    "Scheme",
    "ZeroOrderHold",
    "average_weights",
    "coupled_value",
    "jumped",
    "make_coupling",
    "resolve_coupling",
]
