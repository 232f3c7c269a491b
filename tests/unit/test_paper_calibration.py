"""The calibration's building blocks: the open-parameter space, the linear step response (against an
independent ODE integration), the paper's rule bookkeeping, and the calibrated gains as its output."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fmus.common.parameters import REFERENCE
from fmus.controllers.design.gains import DEFAULT_FORCE_GAINS, DEFAULT_RATE_GAINS
from fmus.controllers.design.linear_analysis import (
    _Q,
    closed_loop_poles,
    full_state_matrix,
    gain_margin,
    linear_model,
    scaled_gains,
    setpoint_input_matrix,
    step_response,
)
from fmus.hydraulics.table import PARAMETER_NAMES as ACTUATOR_PARAMETERS
from fmus.platform_dynamics.table import VARIABLES as PLATFORM_VARIABLES
from studies.paper_set import (
    CALIBRATED,
    CALIBRATED_FORCE_GAINS,
    CALIBRATED_FORCE_RUNG,
    CALIBRATED_RATE_GAINS,
    CALIBRATED_RATE_RUNG,
    JOINT,
    OPEN,
    SETS,
    apply,
    calibrated_parameters,
    component_values,
    fmu_sets,
    load_sets,
    reference_values,
    write_sets,
)
from studies.tuning import LADDER, edge_rung, growth_ratio


def test_every_open_parameter_lands_where_it_is_read_back():
    for o in OPEN:
        value = o.low if o.read(REFERENCE) != o.low else o.high
        assert o.read(apply({o.name: value})) == pytest.approx(value, rel=1e-12), o.name
        assert o.low < o.high
    assert reference_values()["q_rated"] == pytest.approx(
        REFERENCE.valve.flow_gain * REFERENCE.valve.max_opening * math.sqrt(3.5e6) * 6e4)


def test_fmu_sets_name_existing_parameters_and_reference_needs_none():
    assert component_values(REFERENCE) == {"actuator": {}, "platform": {}}
    p = apply({o.name: o.high for o in OPEN})
    platform = {v.name for v in PLATFORM_VARIABLES if v.causality == "parameter"}
    for s in fmu_sets(p):
        name = s.split("=")[0]
        comp, param = name.split(".")
        assert param in (ACTUATOR_PARAMETERS if comp.startswith("actuator") else platform), s
    # the bore moves both areas with the rod ratio; the mass moves the inertias with it
    values = component_values(p)
    assert values["actuator"]["A1"] / values["actuator"]["A2"] == pytest.approx(
        REFERENCE.cylinder.area_rod_side / REFERENCE.cylinder.area_cap, rel=1e-3)
    assert values["platform"]["top_Jzz"] / values["platform"]["top_mass"] == pytest.approx(
        REFERENCE.top.Jzz / REFERENCE.top.mass)


@pytest.mark.parametrize("scheme,gains", [("rate", DEFAULT_RATE_GAINS), ("force", DEFAULT_FORCE_GAINS)])
def test_step_response_matches_an_ode_integration_and_reaches_the_step(scheme, gains):
    model = linear_model()
    step = np.array([0.0, 0.0, 2e-3, 0.0, 0.0, 0.0])
    t = np.linspace(0.0, 0.3 if scheme == "rate" else 0.1, 301)
    q = step_response(model, scheme, gains, step, t).q
    A = full_state_matrix(model, scheme, gains)
    b = setpoint_input_matrix(model, scheme, gains) @ step
    sol = solve_ivp(lambda _t, x: A @ x + b, (0.0, t[-1]), np.zeros(A.shape[0]), method="Radau",
                    t_eval=t, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(q, sol.y[_Q].T, atol=2e-9)
    # long run: the loops have an integrator (the flow), so z ends at the step
    q = step_response(model, scheme, gains, step, np.linspace(0.0, 3.0, 301)).q
    assert q[-1, 2] == pytest.approx(2e-3, rel=1e-3)


def test_edge_rung_is_the_last_rung_below_the_margin():
    assert edge_rung(3.0) == 3  # sqrt(2)^3 = 2.83 < 3 < 4
    assert edge_rung(2.0) == 1  # sqrt(2)^2 = 2 is the edge itself: not stable
    assert edge_rung(1.2) == 0
    with pytest.raises(ValueError, match="stable"):
        edge_rung(0.9)


def test_growth_ratio_tells_decay_from_growth_and_ignores_offsets():
    t = np.linspace(0.0, 1.0, 10001)
    cols = {f"platform.{c}": np.zeros_like(t) for c in ("vx", "vy", "vz", "wx", "wy", "wz")}
    for sigma, expected in ((-3.0, math.exp(-3.0 * 0.2)), (2.0, math.exp(2.0 * 0.2))):
        cols["platform.vz"] = 1e-3 * np.exp(sigma * t) * np.sin(2 * np.pi * 20 * t)
        cols["platform.wx"] = 1e-3 * np.exp(sigma * t) * np.cos(2 * np.pi * 20 * t)
        assert growth_ratio(t, cols, 0.2) == pytest.approx(expected, rel=0.05)


@pytest.mark.parametrize("set_name", sorted(SETS))
@pytest.mark.parametrize("scheme", ["rate", "force"])
def test_calibrated_gains_are_the_rounded_rule_output(set_name, scheme):
    from studies.calibration import linear_rule

    s = SETS[set_name]
    shipped, rung = (s.rate_gains, s.rate_rung) if scheme == "rate" else (s.force_gains, s.force_rung)
    rule = linear_rule(s.parameters(), scheme, t_end=0.5)
    expected = scaled_gains(rule.proposal, LADDER**rung)
    names = ("kp", "kv") if scheme == "rate" else ("kf",)
    for name in names:
        assert getattr(shipped, name) == pytest.approx(getattr(expected, name), rel=5e-3)
    if scheme == "force":
        np.testing.assert_allclose(shipped.Kp, expected.Kp, rtol=5e-3)
        np.testing.assert_allclose(shipped.Kv, expected.Kv, rtol=5e-3)
    # the shipped (rounded) gains are inside the linear limit, the next rung outside it
    model = linear_model(params=s.parameters())
    margin = gain_margin(model, scheme, shipped)
    assert 1.0 < margin < LADDER
    assert np.max(closed_loop_poles(model, scheme, scaled_gains(shipped, LADDER)).real) > 0


def test_the_paper_archives_carry_the_joint_set():
    assert JOINT.values == CALIBRATED and JOINT.rate_gains == CALIBRATED_RATE_GAINS
    assert JOINT.force_gains == CALIBRATED_FORCE_GAINS
    assert (JOINT.rate_rung, JOINT.force_rung) == (CALIBRATED_RATE_RUNG, CALIBRATED_FORCE_RUNG)
    assert calibrated_parameters() == apply(JOINT.values)


def test_sets_round_trip_and_name_only_open_parameters(tmp_path):
    path = tmp_path / "sets.json"
    write_sets(SETS, path)
    assert load_sets(path) == SETS
    path.write_text(path.read_text().replace('"c"', '"cc"', 1))
    with pytest.raises(KeyError, match="cc"):
        load_sets(path)


def test_fmu_sets_against_a_base_list_only_what_differs():
    base = apply({"c": 2.0e4, "tau_prop": 3e-3})
    p = apply({"c": 2.0e4})
    sets = fmu_sets(p, base=base)
    assert sets == [f"actuator{k}.tau_v={REFERENCE.proportional_valve.time_constant!r}" for k in range(1, 7)]
    assert fmu_sets(base, base=base) == []


def test_readme_paper_table_is_the_rendering_of_the_saved_results():
    """README's generated paper calibration section equals what `python -m studies.calibration
    --update-readme` renders from docs/results/paper_calibration.json."""
    import json

    from studies.joint_calibration import README, SAVED, readme_part, readme_section

    data = json.loads(SAVED.read_text())
    assert readme_part(README.read_text()) == readme_section(data)
    # the saved joint set is the shipped one, to the 3 digits it ships with
    for name, value in JOINT.values.items():
        assert data["point"][name] == pytest.approx(value, rel=5e-3), name


@pytest.mark.parametrize("name,target_value,reachable", [("tau_prop", 2.9e-3, True), ("c", 3.3e4, True),
                                                          ("q_rated", 2.0, False)])
def test_the_knob_root_find_brackets_and_lands_on_the_target(monkeypatch, name, target_value, reachable):
    """solve_knob on a known figure (a power law through the target at `target_value`, rising or
    falling with the knob as SIGN says): within CLOSE of the target, or, when the range cannot reach
    it, at the range's end, the closest."""
    from studies import joint_calibration as jc

    scheme = "force" if name != "c" else "rate"
    o = next(o for o in OPEN if o.name == name)

    def fake_rule(_cache, sch, point, _step, max_runs=6):
        figure = jc.TARGETS[sch] * (point[name] / target_value) ** (0.8 * jc.SIGN[name])
        return jc.RuleOutcome(sch, dict(point), None, 2, 2, {2: 0.5}, {2: {"settling_time": figure}})

    monkeypatch.setattr(jc, "apply_rule", fake_rule)
    value, outcome, tried = jc.solve_knob(None, scheme, name, reference_values(), 1e-4,
                                          first=reference_values()[name], log=lambda _t: None)
    assert len(tried) <= 12
    if reachable:
        assert abs(outcome.figure / jc.TARGETS[scheme] - 1) <= jc.CLOSE
        assert value == pytest.approx(target_value, rel=0.05)
    else:
        assert value == pytest.approx(o.low, rel=5e-3)  # as close as the range allows
    assert value == jc.rounded(value)
