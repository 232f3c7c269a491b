"""The co-simulation master, one file per role (after libcosim):

* `protocols`: what the master talks to (`Slave`, `ValueBlock`, `VarInfo`, `Connection`,
  `Observer`, `Manipulator`);
* `graph`: the dependency graph (direct feed-through, algebraic loops, the Gauss-Seidel order);
* `connections`: the one connection check (`CheckedConnections`), shared with `harness.validate`;
* `execution`: the `Execution` (components, connections, time t0 + k*h; the call order);
* `algorithms`: `GaussSeidel`, `Jacobi` and the `Coupling` that sets inputs;
* `observers`: what reads values (`ProgressBar`, the `CsvRecorder`);
* `manipulators`: what changes values (`InputOverride`).
"""

from harness.master.algorithms import (
    ALGORITHMS,
    DEFAULT_FEEDTHROUGH,
    FEEDTHROUGH_MODES,
    Algorithm,
    Coupling,
    GaussSeidel,
    Jacobi,
    ZeroOrderHold,
)
from harness.master.connections import CheckedConnections, check_against_slaves
from harness.master.execution import Execution, n_steps_for
from harness.master.graph import describe_loop, feedthrough_order, find_algebraic_loops, gauss_seidel_order
from harness.master.manipulators import InputOverride
from harness.master.observers import ProgressBar
from harness.master.protocols import NUMERIC, Connection, Manipulator, Observer, Slave, ValueBlock, VarInfo

__all__ = [
    "ALGORITHMS",
    "DEFAULT_FEEDTHROUGH",
    "FEEDTHROUGH_MODES",
    "NUMERIC",
    "Algorithm",
    "CheckedConnections",
    "Connection",
    "Coupling",
    "Execution",
    "GaussSeidel",
    "InputOverride",
    "Jacobi",
    "Manipulator",
    "Observer",
    "ProgressBar",
    "Slave",
    "ValueBlock",
    "VarInfo",
    "ZeroOrderHold",
    "check_against_slaves",
    "describe_loop",
    "feedthrough_order",
    "find_algebraic_loops",
    "gauss_seidel_order",
    "n_steps_for",
]
