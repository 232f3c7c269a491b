"""The joint buffers of published outputs, the per-step plan, the guard's finite test and the FMU
value blocks over a given array (mocks and a scripted FMI binding, no FMU)."""

from __future__ import annotations

import ctypes
import math
from collections import deque
from collections.abc import Sequence

import numpy as np
import pytest
from master_mocks import MockBlock, MockSlave, counter, gain

from harness.errors import StepFailedError
from harness.guards import PlausibilityGuard
from harness.master import Connection, Execution, GaussSeidel, Jacobi, VarInfo


class _OwnBuffer(MockSlave):
    """A component of the protocol before the joint buffers: `block` takes no `values`."""

    def block(self, type: str, names: Sequence[str]) -> MockBlock:
        return MockBlock(self, type, names)


def _chain(make, algorithm) -> tuple[Execution, list]:
    """counter -> gain(2) -> gain(3): y3 = 6 * steps taken by the counter (as seen by the chain)."""
    log: list = []
    src = counter("src", log)
    g2 = gain("g2", log, 2.0)
    g3 = gain("g3", log, 3.0)
    slaves = [src, g2, g3]
    if make is not MockSlave:
        for s in slaves:
            s.__class__ = make
    conns = [Connection("src", "y", "g2", "u"), Connection("g2", "y", "g3", "u")]
    ex = Execution(slaves, conns, 0.5, 0.0, algorithm())
    ex.watch("g3", "y")  # published: watched, not connected
    return ex, log


def _plain_jacobi() -> Jacobi:
    return Jacobi(feedthrough="off")


@pytest.mark.parametrize("make", [MockSlave, _OwnBuffer])
@pytest.mark.parametrize("algorithm", [GaussSeidel, _plain_jacobi, Jacobi])
def test_published_outputs_are_the_joint_buffer_with_or_without_the_values_parameter(make, algorithm):
    ex, _log = _chain(make, algorithm)
    ex.initialize()
    joint = ex.joint("Real")
    assert len(joint) == 3 and ex.joint_slice("g2") == slice(1, 2)
    seen = []
    for _ in range(4):
        ex.step()
        seen.append([joint[ex.joint_index(n, "y")] for n in ("src", "g2", "g3")])
        assert [ex.published(n, "y") for n in ("src", "g2", "g3")] == seen[-1]
    if algorithm is not _plain_jacobi:  # each sees the newest value of the one before it (Jacobi:
        # the gains, feed-through, are re-read at each communication point)
        assert seen == [[k, 2.0 * k, 6.0 * k] for k in (1.0, 2.0, 3.0, 4.0)]
    else:  # each sees the value of the previous point: a delay of one step per link
        assert seen == [[1.0, 0.0, 0.0], [2.0, 2.0, 0.0], [3.0, 4.0, 6.0], [4.0, 6.0, 12.0]]
    block = ex.transfer.ports["g3"].outputs["Real"]
    assert np.shares_memory(block.values, joint) == (make is MockSlave)


def test_an_override_set_and_released_mid_run_reaches_the_bound_plan():
    ex, log = _chain(MockSlave, lambda: GaussSeidel(feedthrough="off"))  # one set of g3 per step
    ex.initialize()
    ex.step()
    ex.override("g3", "u", 10.0)
    ex.step()
    assert ex.published("g3", "y") == 30.0
    ex.release("g3", "u")
    ex.step()
    assert ex.published("g3", "y") == 6.0 * 3
    sets = [e for e in log if e[0] == "set" and e[1] == "g3"]
    assert [e[3] for e in sets[-3:]] == [(2.0,), (10.0,), (6.0,)]


def _outputs(name: str, values: dict[str, float]) -> MockSlave:
    return MockSlave(name, outputs={n: () for n in values}, output_fn=lambda v, s: dict(values))


@pytest.mark.parametrize(
    ("values", "stops"),
    [
        ({"a": 1e308, "b": 1e308}, False),  # their sum overflows: still every value is finite
        ({"a": 1.0, "b": math.inf}, True),
        ({"a": -math.inf, "b": 2.0}, True),
        ({"a": math.nan, "b": 0.0}, True),
        ({"a": -0.0, "b": 0.0}, False),
    ],
)
def test_the_guard_stops_exactly_at_a_value_that_is_not_finite(values, stops):
    ex = Execution([_outputs("src", values)], [], 0.1)
    ex.add_observer(PlausibilityGuard())
    for n in values:
        ex.watch("src", n)
    if stops:
        with pytest.raises(StepFailedError) as info:
            ex.initialize()
        assert info.value.component == "src"
        assert ", ".join(n for n, v in values.items() if not math.isfinite(v)) in str(info.value)
    else:
        ex.initialize()
        ex.run(2)
        assert ex.k == 2


# ------------------------------------------------------------------ FMU value blocks (scripted binding)
class _ScriptedBinding:
    """fmi2Get/SetReal as Python functions (ctypes passes the ready arguments through unchanged)."""

    def __init__(self, status: int = 0) -> None:
        self.status = status
        self.store = {7: 1.5, 9: -2.25}
        self.calls: list[str] = []

    def raw(self, name: str):
        def call(component, vrs, n, buf) -> int:
            self.calls.append(name)
            for i in range(n.value):
                if name.startswith("fmi2Get"):
                    buf[i] = self.store[vrs[i]]
                else:
                    self.store[vrs[i]] = buf[i]
            return self.status

        return call


def _fmu_slave(binding: _ScriptedBinding):
    from harness.fmu import FmuSlave

    slave = object.__new__(FmuSlave)
    slave.name, slave.time, slave.warnings, slave.component = "valve", 0.5, 0, 1234
    slave.messages = deque(maxlen=5)
    slave.binding = binding
    slave.variables = {n: VarInfo(n, vr, "Real", "output") for n, vr in (("x", 7), ("y", 9))}
    return slave


def test_an_fmu_block_reads_into_and_writes_from_the_array_it_is_given():
    binding = _ScriptedBinding()
    slave = _fmu_slave(binding)
    joint = np.zeros(5)
    block = slave.block("Real", ["y", "x"], joint[2:4])
    block.read()
    assert joint.tolist() == [0.0, 0.0, -2.25, 1.5, 0.0] and block.values.base is joint
    joint[3] = 4.0
    block.write()
    assert binding.store[7] == 4.0 and binding.calls == ["fmi2GetReal", "fmi2SetReal"]
    own = slave.block("Real", ["x"])  # without an array: its own buffer
    own.read()
    assert own.values.tolist() == [4.0]
    with pytest.raises(ValueError, match="C-contiguous float64 array of 2"):
        slave.block("Real", ["x", "y"], np.zeros(4)[::2])
    with pytest.raises(ValueError):
        slave.block("Real", ["x", "y"], np.zeros(2, dtype=np.float32))


def test_a_non_ok_status_of_a_block_call_warns_or_raises_naming_the_component(capsys):
    slave = _fmu_slave(_ScriptedBinding(status=1))
    block = slave.block("Real", ["x"], np.zeros(1))
    block.read()  # fmi2Warning: one line, the run goes on
    assert "component valve: t=0.5 s: fmi2GetReal returned fmi2Warning" in capsys.readouterr().err
    slave.binding.status = 3
    block = slave.block("Real", ["x"], np.zeros(1))
    with pytest.raises(StepFailedError, match="fmi2SetReal returned fmi2Error") as info:
        block.write()
    assert info.value.component == "valve"


def test_the_ctypes_buffer_of_a_given_array_is_that_memory():
    from harness.fmu import _Block

    slave = _fmu_slave(_ScriptedBinding())
    values = np.arange(3.0)
    block = _Block(slave, "Real", [7, 9, 7], values)
    assert ctypes.addressof(block._buf) == values.ctypes.data


def test_observers_see_read_only_views_of_the_live_buffers():
    """An observer's arrays are the transfer's buffers, read-only, one view object per buffer."""
    seen = {}

    class Grab:
        def attach(self, execution) -> None:
            self.ex = execution
            execution.watch("g3", "y")

        def sample(self, k: int, t: float) -> None:
            arr, i = self.ex.watched_arrays("g3", "y")
            again, _ = self.ex.watched_arrays("g3", "y")
            seen[k] = (arr, float(arr[i]), again is arr, self.ex.joint("Real") is self.ex.joint("Real"))

        def finish(self) -> None:
            pass

    ex, _log = _chain(MockSlave, GaussSeidel)
    ex.add_observer(Grab())
    ex.initialize(1.0)
    ex.run(2)
    arr, value, same, same_joint = seen[2]
    assert same and same_joint and not arr.flags.writeable
    assert value == ex.published("g3", "y")
    with pytest.raises(ValueError):
        arr[0] = 1.0
