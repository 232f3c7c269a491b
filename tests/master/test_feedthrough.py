"""Feed-through resolution (harness.master.algorithms): a sampled proportional controller closing a
loop around an exact integrator, where the discrete solution is known in closed form.

Plant x' = u, integrated exactly for its constant input (x_{k+1} = x_k + h u); controller u = -K x,
a static law with direct feed-through that samples its input in doStep (like our controller FMUs:
after doStep its output is the law at the input it stepped on; setting a new input and reading
again gives the law at that input). With the hold:

* the controller acting on the sample x_k (no delay): x_{k+1} = (1 - K h) x_k;
* one step late (Jacobi without resolution): x_{k+1} = x_k - K h x_{k-1}.
"""

from __future__ import annotations

import pytest
from master_mocks import MockSlave

from harness.master import Connection, Execution, GaussSeidel, Jacobi

K, H, X0, N = 3.0, 0.05, 1.0, 12


def _system(log: list) -> tuple[MockSlave, MockSlave, list[Connection]]:
    def integrate(v, s, t, h):
        s["x"] += h * v["u"]

    plant = MockSlave("plant", inputs={"u": 0.0}, outputs={"x": ()}, output_fn=lambda v, s: {"x": s["x"]},
                      step_fn=integrate, state={"x": X0}, log=log)

    def sample(v, s, t, h):
        s["sampled"] = -K * v["x_meas"]

    def law(v, s):
        # between steps (after a set) the law at the current input; right after doStep the sample
        if s.pop("fresh", False):
            return {"u": s["sampled"]}
        return {"u": -K * v["x_meas"]}

    def step(v, s, t, h):
        sample(v, s, t, h)
        s["fresh"] = True

    controller = MockSlave("controller", inputs={"x_meas": 0.0}, outputs={"u": ("x_meas",)},
                           output_fn=law, step_fn=step, state={"sampled": 0.0}, log=log)
    conns = [Connection("plant", "x", "controller", "x_meas"), Connection("controller", "u", "plant", "u")]
    return plant, controller, conns


def _run(algorithm, feedthrough: str) -> list[float]:
    log: list = []
    plant, controller, conns = _system(log)
    ex = Execution([controller, plant], conns, H, 0.0, algorithm(feedthrough=feedthrough))
    ex.initialize(N * H)
    xs = [plant.state["x"]]
    for _ in range(N):
        ex.step()
        xs.append(plant.state["x"])
    return xs


def _no_delay() -> list[float]:
    return [X0 * (1 - K * H) ** k for k in range(N + 1)]


def _one_step_late() -> list[float]:
    xs = [X0, X0 - K * H * X0]  # the first step acts on the initialised (consistent) u = -K x_0
    for _ in range(N - 1):
        xs.append(xs[-1] - K * H * xs[-2])
    return xs


@pytest.mark.parametrize("algorithm", [Jacobi, GaussSeidel])
def test_resolved_feedthrough_acts_on_the_current_sample(algorithm):
    assert _run(algorithm, "resolve") == pytest.approx(_no_delay(), rel=1e-13, abs=1e-15)


def test_jacobi_without_resolution_is_a_step_late():
    late = _run(Jacobi, "off")
    assert late == pytest.approx(_one_step_late(), rel=1e-13, abs=1e-15)
    assert late != pytest.approx(_no_delay(), rel=1e-3)  # the two really differ at these gains


def test_gauss_seidel_orders_the_controller_after_the_plant_either_way():
    assert _run(GaussSeidel, "off") == pytest.approx(_no_delay(), rel=1e-13, abs=1e-15)


def test_observers_see_the_resolved_output():
    log: list = []
    plant, controller, conns = _system(log)
    ex = Execution([controller, plant], conns, H, 0.0, Jacobi(feedthrough="resolve"))
    seen: list[tuple[float, float]] = []

    class Probe:
        def attach(self, execution) -> None:
            self.ex = execution

        def sample(self, k: int, t: float) -> None:
            seen.append((self.ex.published("plant", "x"), self.ex.published("controller", "u")))

    ex.add_observer(Probe())
    ex.initialize(N * H)
    ex.run(N)
    assert all(u == pytest.approx(-K * x, rel=1e-14) for x, u in seen)


def test_an_unknown_mode_is_refused():
    with pytest.raises(ValueError, match="feedthrough"):
        Jacobi(feedthrough="sometimes")
