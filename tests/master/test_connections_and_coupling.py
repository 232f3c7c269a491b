"""harness.master.connections (the one connection check, shared by the validator and the execution)
and the algorithms' Coupling hook."""

from __future__ import annotations

from dataclasses import replace

import pytest
from master_mocks import Probe, counter, gain

from harness.errors import HarnessError
from harness.master import BoundPulls, Connection, Execution, GaussSeidel, Jacobi, ZeroOrderHold
from harness.master.connections import CheckedConnections, check_against_slaves


def test_the_execution_applies_the_validators_rules_to_plain_connections():
    log: list = []
    c, g = counter("c", log), gain("g", log)
    g.variables["u"] = replace(g.variables["u"], unit="N")  # the counter's y is in "1"
    with pytest.raises(HarnessError, match=r"connection c.y -> g.u: unit mismatch: 1 -> N"):
        Execution([c, g], [Connection("c", "y", "g", "u")], 0.1)
    with pytest.raises(HarnessError, match=r"h.u is input, expected an output"):
        Execution([c, gain("h", log)], [Connection("c", "y", "h", "u"), Connection("h", "u", "c", "y")], 0.1)
    with pytest.raises(HarnessError, match=r"component c has no variable 'z'"):
        Execution([c, gain("h", log)], [Connection("c", "z", "h", "u")], 0.1)


def test_every_problem_is_found_and_the_first_connection_feeding_an_input_is_kept():
    log: list = []
    slaves = [counter("a", log), counter("b", log), gain("g", log)]
    first, second = Connection("a", "y", "g", "u"), Connection("b", "y", "g", "u")
    with pytest.raises(HarnessError, match=r"input g.u is fed twice \(also by a.y -> g.u\)"):
        check_against_slaves(slaves, [first, second])
    checked = check_against_slaves(slaves, [first])
    assert isinstance(checked, CheckedConnections) and list(checked) == [first]


def test_checked_connections_are_taken_as_they_are():
    log: list = []
    slaves = [counter("c", log), gain("g", log)]
    checked = check_against_slaves(slaves, [Connection("c", "y", "g", "u")])
    ex = Execution(slaves, checked, 0.1)
    assert ex.connections == list(checked)


class _CountingHold(ZeroOrderHold):
    """A coupling that records (component, base step) of every pull, then holds like ZeroOrderHold."""

    def __init__(self) -> None:
        self.pulls: list[tuple[str, int]] = []

    def bind(self, transfer, schedule):
        hold = super().bind(transfer, schedule)
        step = {"k": None}

        def commence(k: int) -> None:  # the pull protocol: once at the start of each base step
            step["k"] = k

        def pull_of(name: str):
            held = hold.pull_of(name)

            def pull() -> None:
                self.pulls.append((name, step["k"]))
                held()

            return pull

        return BoundPulls(pull_of, commence)


@pytest.mark.parametrize("algorithm", [GaussSeidel, Jacobi])
def test_the_algorithms_pull_through_their_coupling_with_the_current_base_step(algorithm):
    results = []
    for coupling in (None, _CountingHold()):
        log: list = []
        ex = Execution([counter("c", log), gain("g", log)], [Connection("c", "y", "g", "u")], 0.1,
                       algorithm=algorithm(coupling=coupling))
        probe = Probe([("g", "y")])
        ex.add_observer(probe)
        ex.initialize(0.4)
        ex.run(4)
        ex.terminate()
        results.append(probe.samples)
    assert results[0] == results[1]  # the same values: the hold is a zero-order hold
    assert coupling.pulls == [(name, k) for k in range(4) for name in ex.algorithm.order]
