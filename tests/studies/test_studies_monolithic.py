"""The monolithic reference (studies.monolithic): rest, the pieces against the FMU classes, convergence
of the co-simulation towards it, and refusing archives that are not the standard system."""

from __future__ import annotations

import importlib.util
import shutil
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from buildtools.scenarios import scenario_named
from fmus.common.variables import Variable
from fmus.common.vocabulary import DESIRED, POSE, TWIST
from fmus.controllers.force_controller.force_controller_fmu import ForceController
from fmus.controllers.rate_controller.rate_controller_fmu import RateController
from fmus.hydraulics.hydraulic_actuator_fmu import HydraulicActuator
from fmus.platform_dynamics.platform_dynamics_fmu import PlatformDynamics
from fmus.platform_dynamics.rigid_body import RigidBodyModel
from studies.accuracy import cosim_error
from studies.monolithic import MonolithicModel
from studies.scenario_values import (
    WiringError,
    identify,
    read_system,
    standard_connections,
)

pytestmark = pytest.mark.fmu
REPO = Path(__file__).resolve().parents[2]


def _holding_sets(archive: Path) -> list[str]:
    """Every actuator started in equilibrium with the platform's holding force of its limb, no leakage."""
    spec = read_system(archive)
    hold = MonolithicModel(spec).holding_forces()
    sets = []
    for k, a in enumerate(spec.actuators):
        sets += [f"{a}.init_mode=2", f"{a}.F_init={float(hold[k])!r}", f"{a}.K1=0"]
    return sets


# ------------------------------------------------------------------------------ (1) rest
@pytest.mark.parametrize("name", ["step_rate", "step_force"])
def test_holding_start_is_at_rest(name: str, request: pytest.FixtureRequest):
    archive = request.getfixturevalue(name)
    model = MonolithicModel(read_system(archive, _holding_sets(archive)))
    y0 = model.initial_state()
    ydot = model.rhs(0.0, y0, model.pieces(0.0, 0.05)[0])
    assert np.all(y0[6:12] == 0.0)
    assert np.max(np.abs(ydot[:6])) == 0.0  # pose rates: twist is zero
    assert np.max(np.abs(ydot[6:12])) < 1e-9  # m/s2, rad/s2 (gravity is 9.81)
    pressure_rates = ydot[12:36].reshape(6, 4)[:, :2]
    assert np.max(np.abs(pressure_rates)) < 1e-6  # Pa/s, pressures ~1e7 Pa
    if name == "step_rate":  # valve currents zero at the setpoint: the spools stay centred
        assert np.max(np.abs(ydot)) < 1e-6


def test_rate_scheme_without_a_move_stays_at_rest(step_rate: Path):
    sets = [*_holding_sets(step_rate), "setpoint.t_start=10"]
    res = MonolithicModel(read_system(step_rate, sets)).simulate(0.05)
    pose = res.state(res.time)[:, :6]
    assert np.max(np.abs(pose - pose[0])) < 1e-10


def test_csv_has_the_columns_of_harness_run_and_the_metrics_apply(step_rate: Path, tmp_path: Path):
    from harness.metrics import pose_step_metrics
    from harness.run import RunOptions, run_scenario

    run = run_scenario(step_rate, RunOptions(stop_time=0.002, output=tmp_path / "h.csv", progress=False))
    res = MonolithicModel(read_system(step_rate)).simulate(0.15, interval=1e-3)
    path = res.write_csv(tmp_path / "m.csv")
    with open(path) as fh:
        header = fh.readline().strip().split(",")
    assert set(header) == set(run.columns) and header[0] == "time"
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert data.shape == (151, len(header))
    cols = {name: data[:, j] for j, name in enumerate(header)}
    np.testing.assert_allclose(cols["platform.z"], res.pose[:, 2], rtol=0, atol=0)
    metrics = pose_step_metrics(cols)
    assert metrics.axis == "z" and metrics.step.t_step == pytest.approx(0.1)
    assert metrics.step.y_final - metrics.step.y0 == pytest.approx(0.002)


# ------------------------------------------------------------------------------ (2) the pieces
def _vr(slave, name: str) -> int:
    return next(vr for vr, var in slave.vars.items() if var.name == name)


def _set(slave, table: dict[str, Variable], name: str, value) -> None:
    kind = table[name].type
    vr = [_vr(slave, name)]
    if kind == "Real":
        slave.set_real(vr, [float(value)])
    elif kind == "Integer":
        slave.set_integer(vr, [int(value)])
    elif kind == "Boolean":
        slave.set_boolean(vr, [bool(value)])


def _instantiate(cls, values: dict, inputs: dict | None = None):
    """An adapter instance with the archive's parameter values and initial inputs, initialised."""
    slave = cls(instance_name="probe")
    table = {v.name: v for v in cls.VARIABLES}
    slave.enter_initialization_mode()
    for name, value in values.items():
        if table[name].causality == "parameter":
            _set(slave, table, name, value)
    for name, value in (inputs or {}).items():
        _set(slave, table, name, value)
    slave.exit_initialization_mode()
    return slave, table


def _get(slave, *names: str) -> np.ndarray:
    return np.array(slave.get_real([_vr(slave, n) for n in names]))


def _perturbed_state(model: MonolithicModel) -> np.ndarray:
    """Off the rest point: pose moved, pressures changed, spools centred, platform at rest
    (the adapters start from rest with centred spools)."""
    y = model.initial_state()
    y[:6] += [1.5e-3, -1.0e-3, 2.0e-3, 4e-3, -3e-3, 2e-3]
    rng = np.random.default_rng(3)
    for k in range(6):
        y[12 + 4 * k : 14 + 4 * k] += rng.uniform(-5e5, 5e5, 2)
    return y


@pytest.mark.parametrize("name", ["step_rate", "step_force"])
def test_rhs_pieces_equal_the_fmu_classes(name: str, request: pytest.FixtureRequest):
    archive = request.getfixturevalue(name)
    spec = read_system(archive)
    model = MonolithicModel(spec)
    y = _perturbed_state(model)
    t = 0.2  # after the move: the setpoint is the final pose
    sig = model.evaluate(t, y, model.pieces(0.0, 0.4)[-1])
    ydot = sig["ydot"]

    # platform: RigidBodyModel's accelerations, and the PlatformDynamics class over a tiny step
    pv = spec.values[spec.platform]
    direct = RigidBodyModel(model.geometry, model.rigid.params).accelerations(y[:6], y[6:12], sig["F"])
    np.testing.assert_allclose(ydot[6:12], direct, rtol=1e-12, atol=1e-12)
    pose0 = dict(zip(("x0", "y0", "z0", "alpha0", "beta0", "gamma0"), y[:6].tolist(), strict=True))
    plat, _ = _instantiate(PlatformDynamics, {**pv, **pose0})
    np.testing.assert_allclose(_get(plat, *(f"L[{k}]" for k in range(1, 7))), sig["L"], rtol=1e-14)
    plat.set_real([_vr(plat, f"F[{k}]") for k in range(1, 7)], sig["F"].tolist())
    h = 1e-7
    assert plat.do_step(0.0, h)
    acc_fmu = _get(plat, *TWIST) / h
    np.testing.assert_allclose(acc_fmu, ydot[6:12], rtol=1e-5, atol=1e-6 * np.abs(ydot[6:12]).max())

    # controller: the adapter's outputs for the same inputs
    cv = spec.values[spec.controller]
    desired = dict(zip(DESIRED, [*sig["pose_d"], *sig["twist_d"]], strict=True))
    limbs = {**{f"L[{k + 1}]": sig["L"][k] for k in range(6)},
             **{f"Ldot[{k + 1}]": sig["Ldot"][k] for k in range(6)}}
    if spec.scheme == "rate":
        ctrl, _ = _instantiate(RateController, cv, {**desired, **limbs})
        np.testing.assert_allclose(_get(ctrl, *(f"i[{k}]" for k in range(1, 7))), sig["i"], rtol=1e-13)
        commands = {"i": sig["i"]}
    else:
        measured = dict(zip(POSE + TWIST, y[:12].tolist(), strict=True))
        f_meas = {f"F_meas[{k + 1}]": sig["F_meas"][k] for k in range(6)}
        ctrl, _ = _instantiate(ForceController, cv, {**desired, **limbs, **measured, **f_meas})
        xs = _get(ctrl, *(f"xs[{k}]" for k in range(1, 7)))
        np.testing.assert_allclose(xs, sig["xs_cmd"], rtol=1e-12, atol=1e-18)
        commands = {"xs_cmd": sig["xs_cmd"]}

    # actuators: F and F_meas for the same state and inputs, and the rates over a tiny step
    for k, a in enumerate(spec.actuators):
        av = dict(spec.values[a])
        p1, p2 = y[12 + 4 * k : 14 + 4 * k]
        av.update(init_mode=0, p1_0=p1, p2_0=p2)
        cmd = {key: float(v[k]) for key, v in commands.items()}
        act, _ = _instantiate(HydraulicActuator, av, {"L": sig["L"][k], "Ldot": sig["Ldot"][k], **cmd})
        F, F_meas = _get(act, "F", "F_meas")
        np.testing.assert_allclose([F, F_meas], [sig["F"][k], sig["F_meas"][k]], rtol=1e-13, atol=1e-9)
        h = 1e-10  # the spool opens during the step: the mean pressure rate differs at O(h)
        assert act.do_step(0.0, h)
        p1h, p2h = _get(act, "p1", "p2")
        rates = ydot[12 + 4 * k : 16 + 4 * k]
        np.testing.assert_allclose([(p1h - p1) / h, (p2h - p2) / h], rates[:2], rtol=1e-3,
                                   atol=1e-3 * np.abs(rates[:2]).max())
        act, _ = _instantiate(HydraulicActuator, av, {"L": sig["L"][k], "Ldot": sig["Ldot"][k], **cmd})
        h = 1e-7  # spool: long enough for the exact transition matrix to resolve it
        assert act.do_step(0.0, h)
        xsh = _get(act, "xs")[0]
        if spec.scheme == "rate":  # servovalve: xs(h) = dvs h^2 / 2 from rest
            np.testing.assert_allclose(xsh / (0.5 * h * h), rates[3], rtol=1e-3)
            assert rates[2] == 0.0 and abs(rates[3]) > 0
        else:  # proportional valve: xs(h) = dxs h
            np.testing.assert_allclose(xsh / h, rates[2], rtol=1e-3)
            assert rates[3] == 0.0 and abs(rates[2]) > 0


# ------------------------------------------------------------------------------ (3) convergence
@pytest.mark.slow
@pytest.mark.parametrize(
    "name, algorithm, steps",
    [
        ("step_force", "gauss-seidel", (2e-4, 1e-4, 5e-5)),
        ("step_force", "jacobi", (1e-4, 5e-5, 2.5e-5)),
        ("step_rate", "gauss-seidel", (2e-4, 1e-4, 5e-5)),
    ],
)
def test_cosimulation_converges_to_it_at_first_order(name, algorithm, steps, request):
    """The key cross-check that both sides are the same system: the co-simulation error against the
    monolithic solution halves with the step (the hold, feed-through read after doStep as libcosim and
    Ecos do: first order) instead of levelling off."""
    archive = request.getfixturevalue(name)
    ref = MonolithicModel(read_system(archive)).simulate(0.15)
    errors = [cosim_error(archive, ref, h, algorithm, 0.15, coupling="zoh", feedthrough="off").err_z
              for h in steps]
    ratios = [errors[i] / errors[i + 1] for i in range(len(errors) - 1)]
    assert all(1.6 < r < 2.6 for r in ratios), (errors, ratios)
    assert errors[-1] < 20e-6


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_the_default_coupling_is_several_times_closer_to_it_on_the_force_move(algorithm, request):
    """The midpoint with the controllers resolved at each communication point (the defaults) against
    the hold read after doStep (libcosim's and Ecos's master), on the force move: at 1e-4 and 2e-4 s
    at least 5 times closer to the monolithic solution (measured 6-18 times), and still converging
    (the error falls with the step, at first order below 1e-4 s: README Accuracy)."""
    archive = request.getfixturevalue("step_force")
    ref = MonolithicModel(read_system(archive)).simulate(0.15)
    default = [cosim_error(archive, ref, h, algorithm, 0.15).err_z for h in (2e-4, 1e-4, 5e-5)]
    plain = [cosim_error(archive, ref, h, algorithm, 0.15, coupling="zoh", feedthrough="off").err_z
             for h in (2e-4, 1e-4)]
    assert default[0] > default[1] > default[2] > 0.0, default
    assert all(p > 5 * d for p, d in zip(plain, default, strict=False)), (plain, default)


# ------------------------------------------------------------------------------ (4) wiring
def _generator():
    spec = importlib.util.spec_from_file_location("ssp_generate", REPO / "ssp" / "generate.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("name", ["step_rate", "step_force", "step_force_ff"])
def test_standard_wiring_is_the_generators(name: str):
    from lxml import etree

    tree = _generator().scenario(name).tree()
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription"}
    conns = {
        (c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
        for c in tree.getroot().iter(etree.QName(ns["ssd"], "Connection").text)
    }
    scheme = scenario_named(name).scheme
    required, optional = standard_connections(
        scheme, "setpoint", "controller", "platform", [f"actuator{k}" for k in range(1, 7)]
    )
    assert required <= conns and conns <= required | optional


def _models(scheme: str) -> dict[str, str]:
    models = {"setpoint": "Setpoint", "platform": "PlatformDynamics",
              "controller": "RateController" if scheme == "rate" else "ForceController"}
    models.update({f"actuator{k}": "HydraulicActuator" for k in range(1, 7)})
    return models


def test_identify_accepts_the_standard_and_refuses_changes():
    acts = [f"actuator{k}" for k in range(1, 7)]
    required, optional = standard_connections("force", "setpoint", "controller", "platform", acts)
    conns = sorted(required)
    assert identify("t", _models("force"), conns)[0] == "force"
    assert identify("t", _models("force"), sorted(required | optional))[4] == tuple(acts)
    # limbs are found from platform.L[k] -> actuator.L, whatever the component names' order
    renamed = {f"actuator{k}": f"act_{7 - k}" for k in range(1, 7)}
    swap = [tuple(renamed.get(x, x) for x in c) for c in conns]
    models = {renamed.get(k, k): v for k, v in _models("force").items()}
    assert identify("t", models, swap)[4] == tuple(f"act_{7 - k}" for k in range(1, 7))
    with pytest.raises(WiringError, match="missing 1: controller.xs\\[3\\] -> actuator3.xs_cmd"):
        dropped = [c for c in conns if c != ("controller", "xs[3]", "actuator3", "xs_cmd")]
        identify("t", _models("force"), dropped)
    crossed = [c for c in conns if c[0] != "controller"] + [
        ("controller", f"xs[{k}]", f"actuator{7 - k}", "xs_cmd") for k in range(1, 7)
    ]
    with pytest.raises(WiringError, match="not the standard force-scheme wiring"):
        identify("t", _models("force"), crossed)
    with pytest.raises(WiringError, match="one controller"):
        identify("t", {**_models("force"), "rc": "RateController"}, conns)
    with pytest.raises(WiringError, match="6 HydraulicActuator"):
        identify("t", {k: v for k, v in _models("force").items() if k != "actuator6"}, conns)


def test_read_system_refuses_an_archive_with_a_changed_connection(step_rate: Path, tmp_path: Path):
    folder = tmp_path / "changed"
    with zipfile.ZipFile(step_rate) as zf:
        zf.extractall(folder)
    ssd = folder / "SystemStructure.ssd"
    text = ssd.read_text()
    old = 'startElement="controller" startConnector="i[3]" endElement="actuator3" endConnector="i"'
    new = 'startElement="controller" startConnector="i[4]" endElement="actuator3" endConnector="i"'
    assert old in text
    ssd.write_text(text.replace(old, new))
    with pytest.raises(WiringError, match="controller.i\\[4\\] -> actuator3.i"):
        read_system(folder)
    shutil.rmtree(folder)


def test_values_come_from_the_archive_and_the_overrides(step_force_ff: Path):
    spec = read_system(step_force_ff, ["actuator2.beta=8e8", "controller.kf=1e-7"])
    assert spec.scheme == "force" and spec.values["controller"]["gravity_ff"] is True
    assert spec.values["actuator2"]["beta"] == 8e8 and spec.values["actuator1"]["beta"] == 1e9
    assert spec.values["controller"]["kf"] == 1e-7
    assert spec.values["actuator1"]["valve_type"] == 2  # bound by the SSV (FMU start value: 1)
    model = MonolithicModel(spec)
    assert model.actuators[1].beta == 8e8 and model.reference.gains.kf == 1e-7
    assert model.n_states == 42 and model.breakpoints() == sorted({0.03, 0.08, 0.1})
