"""The co-simulation master, one file per role (after libcosim):

* `protocols`: what the master talks to (`Slave`, `ValueBlock`, `VarInfo`, `Connection`) and the
  protocols between its parts (the step API `AlgorithmProtocol`, the pull protocol `Pulls` and the
  coupling's `CouplingMemory`, the views `ObservedExecution` / `ManipulatedExecution`, `Observer`,
  `Manipulator`);
* `graph`: the dependency graph (direct feed-through, algebraic loops, the Gauss-Seidel order);
* `connections`: the one connection check (`CheckedConnections`), shared with `harness.validate`;
* `transfer`: the value transfer (`Transfer`, one `Port` per component: connections, published
  buffers, pulls and publishes, overrides, decimation), owned by the algorithm;
* `couplings`: what a pulled input receives (`ZeroOrderHold`, the extrapolating `Extrapolation`);
* `algorithms`: `GaussSeidel`, `Jacobi` (the step; the feed-through resolution);
* `execution`: the `Execution` (components, time t0 + k*h; the call order) and `ExecutionView`;
* `observers`: what reads values (`ProgressBar`; the recorder and the guard live with the run);
* `manipulators`: what changes values (`InputOverride`);
* `adaptive`, `step_control`, `error_estimate`, `timegrid`: error-controlled steps with rollback
  (`AdaptiveMaster`, through the public step API only), its grid and controller, its error
  estimate; the host's one time rule.
"""

from harness.master.algorithms import (
    ALGORITHMS,
    DEFAULT_FEEDTHROUGH,
    FEEDTHROUGH_MODES,
    Algorithm,
    GaussSeidel,
    Jacobi,
)
from harness.master.connections import CheckedConnections, check_against_slaves
from harness.master.couplings import (
    AUTO,
    COUPLINGS,
    DEFAULT_COUPLING,
    SCHEMES,
    Coupling,
    Extrapolation,
    ZeroOrderHold,
    make_coupling,
    resolve_coupling,
)
from harness.master.execution import Execution, ExecutionView, n_steps_for
from harness.master.graph import describe_loop, feedthrough_order, find_algebraic_loops, gauss_seidel_order
from harness.master.manipulators import InputOverride
from harness.master.observers import ProgressBar
from harness.master.protocols import (
    NUMERIC,
    AlgorithmProtocol,
    BoundPulls,
    Clock,
    Connection,
    CouplingMemory,
    ManipulatedExecution,
    Manipulator,
    ObservedExecution,
    Observer,
    Pulls,
    Schedule,
    Slave,
    ValueBlock,
    VarInfo,
)
from harness.master.transfer import Port, Transfer

__all__ = [
    "ALGORITHMS",
    "AUTO",
    "COUPLINGS",
    "DEFAULT_COUPLING",
    "DEFAULT_FEEDTHROUGH",
    "FEEDTHROUGH_MODES",
    "NUMERIC",
    "SCHEMES",
    "Algorithm",
    "AlgorithmProtocol",
    "BoundPulls",
    "CheckedConnections",
    "Clock",
    "Connection",
    "Coupling",
    "CouplingMemory",
    "Execution",
    "ExecutionView",
    "Extrapolation",
    "GaussSeidel",
    "InputOverride",
    "Jacobi",
    "ManipulatedExecution",
    "Manipulator",
    "ObservedExecution",
    "Observer",
    "Port",
    "ProgressBar",
    "Pulls",
    "Schedule",
    "Slave",
    "Transfer",
    "ValueBlock",
    "VarInfo",
    "ZeroOrderHold",
    "check_against_slaves",
    "describe_loop",
    "feedthrough_order",
    "find_algebraic_loops",
    "gauss_seidel_order",
    "make_coupling",
    "n_steps_for",
    "resolve_coupling",
]
