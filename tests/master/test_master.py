"""The master against in-process mocks: step numbering, transfer order, multi-rate, loops, events."""

from __future__ import annotations

import pytest
from master_mocks import MockSlave, Probe, counter, gain, holder

from harness.errors import HarnessError, StepFailedError
from harness.master import (
    Connection,
    Execution,
    GaussSeidel,
    InputOverride,
    Jacobi,
    find_algebraic_loops,
    gauss_seidel_order,
    n_steps_for,
)


def _run(slaves, conns, algorithm, n, step=0.1, start=0.0, watch=(), decimation=None, manipulators=()):
    ex = Execution(slaves, conns, step, start, algorithm, decimation)
    probe = Probe(watch)
    ex.add_observer(probe)
    for m in manipulators:
        ex.add_manipulator(m)
    ex.initialize(start + n * step)
    ex.run(n)
    ex.terminate()
    return ex, probe


def test_step_times_are_t0_plus_k_h_not_a_running_sum():
    log: list = []
    c = counter("c", log)
    t0, h, n = 0.1, 0.1, 1000
    ex, _ = _run([c], [], GaussSeidel(), n, step=h, start=t0)
    assert [s[0] for s in c.steps] == [t0 + k * h for k in range(n)]
    assert all(s[1] == h for s in c.steps)
    running, sums = t0, []
    for _ in range(n):
        sums.append(running)
        running += h
    assert sums != [s[0] for s in c.steps]  # the test would notice a running sum
    assert ex.k == n and ex.time(ex.k) == t0 + n * h


def test_n_steps_rounds_exact_multiples_and_covers_the_stop_time():
    assert n_steps_for(0.0, 0.5, 1e-4) == 5000
    assert n_steps_for(0.0, 1.0, 0.1) == 10
    assert n_steps_for(0.0, 1.05, 0.1) == 11


CHAIN = [Connection("c", "y", "g", "u"), Connection("g", "y", "h", "u")]


def test_gauss_seidel_order_follows_direct_dependencies_then_declaration():
    log: list = []
    slaves = [holder("h", log), gain("g", log), counter("c", log)]
    # c -> g is direct (g feeds through), g -> h is not (h has no feed-through)
    assert gauss_seidel_order(slaves, CHAIN) == ["h", "c", "g"]
    chain2 = [Connection("c", "y", "g1", "u"), Connection("g1", "y", "g2", "u")]
    assert gauss_seidel_order([gain("g2", log), gain("g1", log), counter("c", log)], chain2) == [
        "c",
        "g1",
        "g2",
    ]


def test_missing_dependencies_attribute_means_all_inputs():
    log: list = []
    opaque = MockSlave("o", inputs={"u": 0.0}, outputs={"y": None}, log=log)
    assert gauss_seidel_order([opaque, counter("c", log)], [Connection("c", "y", "o", "u")]) == ["c", "o"]
    explicit = MockSlave("o", inputs={"u": 0.0}, outputs={"y": ()}, log=log)
    assert gauss_seidel_order([explicit, counter("c", log)], [Connection("c", "y", "o", "u")]) == ["o", "c"]


def test_gauss_seidel_transfers_newest_values_along_the_order():
    log: list = []
    slaves = [holder("h", log), gain("g", log), counter("c", log)]
    _, probe = _run(slaves, CHAIN, GaussSeidel(), 5, watch=[("c", "y"), ("g", "y"), ("h", "y")])
    for k, _t, (cy, gy, hy) in probe.samples:
        assert cy == k  # the counter has taken k steps
        assert gy == 2 * k  # g stepped after c: saw c at t_k+1
        assert hy == 2 * max(k - 1, 0)  # h stepped first: saw g at t_k


def test_jacobi_uses_only_values_of_the_previous_communication_point():
    log: list = []
    slaves = [holder("h", log), gain("g", log), counter("c", log)]
    _, probe = _run(slaves, CHAIN, Jacobi(feedthrough="off"), 5, watch=[("c", "y"), ("g", "y"), ("h", "y")])
    for k, _t, (cy, gy, hy) in probe.samples:
        assert cy == k
        assert gy == 2 * max(k - 1, 0)
        assert hy == 2 * max(k - 2, 0)


def test_jacobi_resolves_a_feedthrough_output_at_the_communication_point():
    log: list = []
    slaves = [holder("h", log), gain("g", log), counter("c", log)]
    _, probe = _run(slaves, CHAIN, Jacobi(), 5, watch=[("c", "y"), ("g", "y"), ("h", "y")])
    for k, _t, (cy, gy, hy) in probe.samples:
        assert cy == k
        assert gy == 2 * k  # the gain's output follows its input at t_k
        assert hy == 2 * max(k - 1, 0)  # the holder still steps on the values of t_{k-1}


def test_value_transfer_call_order_within_a_step():
    log: list = []
    slaves = [holder("h", log), gain("g", log), counter("c", log)]
    ex = Execution(slaves, CHAIN, 0.1, 0.0, GaussSeidel())
    ex.initialize(1.0)
    del log[:]
    ex.step()
    kinds = [(e[0], e[1]) for e in log]
    # h's output is neither connected nor watched: nothing to read
    assert kinds == [
        ("set", "h"),
        ("step", "h"),
        ("step", "c"),
        ("get", "c"),
        ("set", "g"),
        ("step", "g"),
        ("get", "g"),
        ("set", "g"),  # feed-through resolution: g re-read on its t_{k+1} inputs
        ("get", "g"),
    ]
    del log[:]
    jacobi = Jacobi()
    jacobi.connect(ex.transfer)
    jacobi.setup(ex)
    ex.algorithm = jacobi
    ex.step()
    kinds = [(e[0], e[1]) for e in log]
    assert kinds == [
        ("set", "h"),
        ("step", "h"),
        ("set", "g"),
        ("step", "g"),
        ("step", "c"),
        ("get", "g"),
        ("get", "c"),
        ("set", "g"),  # feed-through resolution: g re-read on c's new output
        ("get", "g"),
    ]


def test_initialization_call_order_and_propagation_to_a_fixed_point():
    log: list = []
    src = MockSlave(
        "s", outputs={"y": ()}, parameters={"c": 3.0}, output_fn=lambda v, s: {"y": v["c"]}, log=log
    )
    conns = [Connection("s", "y", "g1", "u"), Connection("g1", "y", "g2", "u")]
    # declared against the flow: Jacobi initialises in declaration order and needs several passes
    slaves = [gain("g2", log), gain("g1", log), src]
    ex, probe = _run(slaves, conns, Jacobi(), 0, watch=[("g2", "y")])
    assert probe.samples == [(0, 0.0, (12.0,))]
    events = [e[0] for e in log]
    assert events[:6] == ["setup"] * 3 + ["enter_init"] * 3
    first_exit = events.index("exit_init")
    assert events[first_exit : first_exit + 3] == ["exit_init"] * 3
    assert "step" not in events


def test_multi_rate_component_steps_every_n_base_steps_and_publishes_at_the_end():
    log: list = []
    slow = counter("slow", log)
    fast = holder("fast", log)
    conns = [Connection("slow", "y", "fast", "u")]
    h = 0.01
    _, probe = _run(
        [slow, fast],
        conns,
        GaussSeidel(),
        9,
        step=h,
        decimation={"slow": 3},
        watch=[("slow", "y"), ("fast", "y")],
    )
    assert slow.steps == [(0.0, 3 * h), (3 * h, 3 * h), (6 * h, 3 * h)]
    assert len(fast.steps) == 9
    slow_seen = [v[0] for _, _, v in probe.samples]
    assert slow_seen == [0, 0, 0, 1, 1, 1, 2, 2, 2, 3]  # published at t_3, t_6, t_9
    fast_seen = [v[1] for _, _, v in probe.samples]
    # Gauss-Seidel: slow publishes before fast steps in base step 2, so fast holds 1 from t_3
    assert fast_seen == [0, 0, 0, 1, 1, 1, 2, 2, 2, 3]
    log2: list = []
    _, probe = _run(
        [counter("slow", log2), holder("fast", log2)],
        conns,
        Jacobi(),
        9,
        step=h,
        decimation={"slow": 3},
        watch=[("fast", "y")],
    )
    assert [v[0] for _, _, v in probe.samples] == [0, 0, 0, 0, 1, 1, 1, 2, 2, 2]


def test_bad_decimation_is_refused():
    with pytest.raises(HarnessError, match="decimation"):
        Execution([counter("c", [])], [], 0.1, decimation={"c": 0})


def test_algebraic_loop_is_reported_with_components_and_variables():
    log: list = []
    loop = [Connection("a", "y", "b", "u"), Connection("b", "y", "a", "u")]
    slaves = [gain("a", log), gain("b", log)]
    loops = find_algebraic_loops(slaves, loop)
    assert len(loops) == 1 and set(loops[0]) == {"a.u", "a.y", "b.u", "b.y"}
    with pytest.raises(HarnessError) as err:
        Execution(slaves, loop, 0.1, algorithm=GaussSeidel()).initialize()
    msg = str(err.value)
    assert "algebraic loop among a, b" in msg and "a.y -> b.u" in msg and "b.y -> a.u" in msg
    # a state-only output breaks the loop
    assert find_algebraic_loops([gain("a", log), holder("b", log)], loop) == []
    assert gauss_seidel_order([gain("a", log), holder("b", log)], loop) == ["b", "a"]


def test_jacobi_initialisation_of_a_diverging_loop_is_reported():
    log: list = []
    inc = MockSlave(
        "a", inputs={"u": 0.0}, outputs={"y": ("u",)}, output_fn=lambda v, s: {"y": v["u"] + 1}, log=log
    )
    loop = [Connection("a", "y", "b", "u"), Connection("b", "y", "a", "u")]
    ex = Execution([inc, gain("b", log, k=1.0)], loop, 0.1, algorithm=Jacobi(), max_init_passes=10)
    # (a loop's components are not resolved after a step: Jacobi's delay breaks the loop)
    with pytest.raises(HarnessError, match="did not converge"):
        ex.initialize()


def test_input_fed_twice_and_wrong_direction_are_refused():
    log: list = []
    slaves = [counter("c1", log), counter("c2", log), gain("g", log)]
    with pytest.raises(HarnessError, match="fed twice"):
        Execution(slaves, [Connection("c1", "y", "g", "u"), Connection("c2", "y", "g", "u")], 0.1)
    with pytest.raises(HarnessError, match="expected an output"):
        Execution(slaves, [Connection("g", "u", "c1", "y")], 0.1)
    with pytest.raises(HarnessError, match="unknown component"):
        Execution(slaves, [Connection("zz", "y", "g", "u")], 0.1)
    with pytest.raises(HarnessError, match="positive"):
        Execution(slaves, [], 0.0)


def test_override_manipulator_wins_over_the_connection_and_is_released():
    log: list = []
    slaves = [counter("c", log), gain("g", log)]
    conns = [Connection("c", "y", "g", "u")]
    event = InputOverride("g", "u", 100.0, t_start=0.3, t_end=0.6)
    _, probe = _run(slaves, conns, GaussSeidel(), 8, watch=[("g", "y")], manipulators=[event])
    got = [v[0] for _, _, v in probe.samples]
    # g steps in base step k with its input set at t_k; override active for k = 3, 4, 5
    assert got == [0, 2, 4, 6, 200, 200, 200, 14, 16]


def test_override_of_an_unconnected_input():
    log: list = []
    g = gain("g", log)
    _, probe = _run(
        [g],
        [],
        GaussSeidel(),
        3,
        watch=[("g", "y")],
        manipulators=[InputOverride("g", "u", 1.5, t_start=0.1)],
    )
    assert [v[0] for _, _, v in probe.samples] == [0, 0, 3, 3]


def test_step_failure_stops_the_run_with_component_and_time():
    log: list = []
    slaves = [counter("c", log, fail_at=0.35), gain("g", log)]
    ex = Execution(slaves, [Connection("c", "y", "g", "u")], 0.1, 0.0, GaussSeidel())
    probe = Probe([("c", "y")])
    ex.add_observer(probe)
    ex.initialize(1.0)
    with pytest.raises(StepFailedError) as err:
        ex.run(10)
    assert err.value.component == "c" and err.value.time == pytest.approx(0.3)
    assert "component c" in str(err.value) and "mock log message" in str(err.value)
    assert ex.k == 3 and [s[0] for s in probe.samples] == [0, 1, 2, 3]
    ex.terminate()
    assert probe.finished and ("free", "c") in log
