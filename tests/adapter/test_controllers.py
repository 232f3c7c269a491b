"""The controller FMU classes in process: parameter/input plumbing, sampling, state, errors."""

import dataclasses
import math

import numpy as np
import pytest

from fmus.common.errors import ModelError
from fmus.common.kinematics import Geometry, inverse_kinematics, jacobian_H
from fmus.common.parameters import REFERENCE
from fmus.controllers.force_controller.force_controller_fmu import ForceController
from fmus.controllers.rate_controller.rate_controller_fmu import RateController
from fmus.controllers.setpoint.setpoint_fmu import Setpoint

GEOM = Geometry.reference()
#: the three-fold symmetric layout (payload centred): each limb then carries the same share
CENTRED = {"top_offset_x": 0.0, "top_offset_y": 0.0}
CENTRED_GEOM = Geometry.from_layout(
    dataclasses.replace(REFERENCE.joints, top_offset_x=0.0, top_offset_y=0.0)
)
NOMINAL = np.array([0.0, 0.0, 1.40, 0.0, 0.0, 0.0])
L_NOM = inverse_kinematics(GEOM, NOMINAL).length


def start(cls, **values):
    slave = cls(instance_name="test")
    slave.enter_initialization_mode()
    for name, value in values.items():
        _set(slave, name, value)
    slave.exit_initialization_mode()
    return slave


def _set(slave, name, value):
    for var in slave.vars.values():
        if var.name == name:
            var.setter(value)
            return
    raise KeyError(name)


def _vr(slave, name):
    return next(vr for vr, var in slave.vars.items() if var.name == name)


def get(slave, name):
    for var in slave.vars.values():
        if var.name == name:
            return var.getter()
    raise KeyError(name)


def test_setpoint_outputs_the_pose_of_the_end_of_each_step():
    sp = start(Setpoint)
    assert get(sp, "z_d") == 1.4
    assert sp.do_step(0.09, 0.01)  # ends at 0.1 s = t_start: the step is there
    assert get(sp, "z_d") == pytest.approx(1.402)
    sp = start(Setpoint, profile=1, duration=0.2, z_1=1.5)
    sp.do_step(0.0, 0.2)  # ends at mid-move
    assert get(sp, "z_d") == pytest.approx(1.45)
    assert get(sp, "vz_d") == pytest.approx(1.875 * 0.1 / 0.2)


def test_setpoint_bad_parameter_fails_the_step_with_a_message():
    sp = Setpoint(instance_name="sp")
    sp.enter_initialization_mode()
    _set(sp, "profile", 7)
    with pytest.raises(ModelError, match="initialisation failed: .*profile"):
        get(sp, "z_d")  # the get that runs the set-up raises: fmi2Error from fmi2GetReal
    assert math.isnan(sp.values["z_d"])  # never a plausible number
    with pytest.raises(ModelError, match="profile"):  # and so do the calls after it
        sp.exit_initialization_mode()


def test_rate_controller_feed_through_and_hold():
    rc = start(RateController, kp=2.0, kv=0.0)
    np.testing.assert_allclose([get(rc, f"i[{k}]") for k in range(1, 7)], 0.0, atol=1e-15)
    _set(rc, "L[3]", float(L_NOM[2] - 0.001))
    # i[3] depends directly on L[3] (declared): reading it after a set sees the new input at once,
    # through the fast path as through the variable's getter
    assert rc.get_real([_vr(rc, "i[3]")])[0] == pytest.approx(0.002)
    assert get(rc, "i[3]") == pytest.approx(0.002)
    assert rc.do_step(0.0, 0.001)  # and the step holds the law at the inputs it was given
    assert get(rc, "i[3]") == pytest.approx(0.002)
    assert get(rc, "i[1]") == pytest.approx(0.0, abs=1e-15)


def test_force_controller_hand_checked_output_and_condition_number():
    fc = start(ForceController, Kp_z=1e6, kf=1e-7, **CENTRED)
    _set(fc, "z", 1.398)
    fc.do_step(0.0, 0.001)
    u_z = inverse_kinematics(CENTRED_GEOM, NOMINAL - [0, 0, 0.002, 0, 0, 0]).unit[:, 2]
    F = [get(fc, f"F_des[{k}]") for k in range(1, 7)]
    np.testing.assert_allclose(F, 2000.0 / (6 * u_z), rtol=1e-9)
    assert get(fc, "xs[1]") == pytest.approx(1e-7 * F[0])
    assert get(fc, "cond_H") == pytest.approx(
        np.linalg.cond(jacobian_H(CENTRED_GEOM, NOMINAL - [0, 0, 0.002, 0, 0, 0]))
    )


def test_force_controller_refuses_a_bad_pose_and_warns_once():
    fc = start(ForceController, cond_H_warn=5.0)  # nominal cond(H) = 5.67: warned in initialisation
    assert fc.do_step(0.0, 0.001) and fc.do_step(0.001, 0.001)
    warnings = [m for m in fc.log_queue if "cond_H_warn" in m.msg]
    assert len(warnings) == 1
    fc = start(ForceController, cond_H_max=50.0, cond_H_warn=10.0)
    _set(fc, "gamma", 1.5)  # 86 deg yaw: cond(H) = 86
    _set(fc, "gamma_d", 1.5)
    assert not fc.do_step(0.0, 0.001)  # ModelError -> logged at error status, step refused
    assert any("cond_H_max" in m.msg for m in fc.log_queue)


def test_feed_through_keeps_the_feed_forward_after_its_window():
    """Reading F_des after a new input (direct feed-through) re-evaluates the law with the estimate
    it has: the weight feed-forward must not drop out of that evaluation."""
    fc = start(ForceController, gravity_ff=True, t_ff_start=0.0, t_ff_end=0.0, **CENTRED)
    for k in range(1, 7):
        _set(fc, f"F_meas[{k}]", 500.0)
    fc.do_step(0.0, 0.001)
    fc.do_step(0.001, 0.001)
    stepped = get(fc, "F_des[1]")
    assert stepped == pytest.approx(500.0)  # the PD law is zero at the nominal pose: F_des = the load
    _set(fc, "z", 1.4)  # a new (equal) input: the next read re-evaluates
    assert fc.get_real([_vr(fc, "F_des[1]")])[0] == pytest.approx(stepped)
    assert get(fc, "ff_z") > 0.0


def test_feed_forward_state_is_saved_and_restored():
    fc = start(ForceController, gravity_ff=True, t_ff_start=0.0, t_ff_end=0.0025, **CENTRED)
    for k in range(1, 7):
        _set(fc, f"F_meas[{k}]", 500.0)
    t = 0.0
    for _ in range(2):  # two samples in the window
        fc.do_step(t, 0.001)
        t += 0.001
    state = fc._get_fmu_state()
    for k in range(1, 7):
        _set(fc, f"F_meas[{k}]", 900.0)
    fc.do_step(t, 0.001)  # third sample (900 N), t = 0.002 is inside the window
    fc.do_step(t + 0.001, 0.001)  # after the window: ff on
    after = get(fc, "ff_z")
    fc._set_fmu_state(state)  # restores the inputs too (500 N): set them again as a master would
    for k in range(1, 7):
        _set(fc, f"F_meas[{k}]", 900.0)
    fc.do_step(t, 0.001)
    fc.do_step(t + 0.001, 0.001)
    assert get(fc, "ff_z") == after
    u_z = inverse_kinematics(CENTRED_GEOM, NOMINAL).unit[:, 2]
    assert after == pytest.approx(6 * u_z[0] * (500 + 500 + 900) / 3, rel=1e-12)


def test_pose_from_forward_kinematics_uses_the_limb_inputs():
    pose = NOMINAL + [0.01, -0.01, 0.02, 0.02, -0.01, 0.03]
    L = inverse_kinematics(GEOM, pose).length
    fc = start(ForceController, pose_from_fk=True, **{f"L[{k + 1}]": float(L[k]) for k in range(6)})
    ref = start(
        ForceController, **dict(zip(("x", "y", "z", "alpha", "beta", "gamma"), map(float, pose), strict=True))
    )
    fc.do_step(0.0, 0.001)
    ref.do_step(0.0, 0.001)
    for k in range(1, 7):
        assert get(fc, f"F_des[{k}]") == pytest.approx(get(ref, f"F_des[{k}]"), rel=1e-8)


def _force_run(reread: bool) -> tuple[list[list[float]], list[str], list[str]]:
    """ForceController with the weight estimate and forward kinematics on, limb inputs moving each
    step; optionally re-reading every output after each set and after each doStep."""
    fc = start(ForceController, pose_from_fk=True, gravity_ff=True, t_ff_start=0.002, t_ff_end=0.004)
    outputs = [vr for vr, var in fc.vars.items() if var.causality.name == "output"]
    names = [fc.vars[vr].name for vr in outputs]
    rows, findings = [], []
    for k in range(8):
        pose = NOMINAL + [1e-4 * k, 0.0, 2e-4 * k, 0.0, 1e-4 * k, 0.0]
        L = inverse_kinematics(GEOM, pose).length
        before = fc.get_real(outputs) if reread else None
        fc.set_real([_vr(fc, f"L[{i + 1}]") for i in range(6)], [float(x) for x in L])
        fc.set_real([_vr(fc, f"F_meas[{i + 1}]") for i in range(6)], [500.0 + 10 * k + i for i in range(6)])
        if reread:
            after_set = fc.get_real(outputs)
        assert fc.do_step(k * 1e-3, 1e-3)
        rows.append(fc.get_real(outputs))
        if reread:
            for name, b, s, d in zip(names, before, after_set, rows[-1], strict=True):
                if name.startswith("ff_") and s != b:
                    findings.append(f"{name} changed on a set at step {k}: {b} -> {s}")
                if not name.startswith("ff_") and s != d:
                    findings.append(f"{name} at step {k}: feed-through {s}, doStep {d}")
    return rows, names, findings


def test_force_controller_feedthrough_reads_change_nothing():
    """A read after setting the inputs of t is the law at t (doStep(t) outputs the same), touches
    neither the weight estimate nor the forward-kinematics seed, and leaves ff_* as they were: the
    run equals one without the reads bit for bit, through the window and after it."""
    plain, names, _ = _force_run(reread=False)
    rereading, _, findings = _force_run(reread=True)
    assert findings == []
    assert rereading == plain
    assert plain[-1][names.index("ff_z")] > 2000  # the estimate (six limbs of 500 .. 585 N) is in use
