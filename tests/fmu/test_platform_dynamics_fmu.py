"""The built PlatformDynamics FMU through fmpy (simulate_fmu and FMU2Slave)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fmus.common.kinematics import Geometry, inverse_kinematics
from fmus.common.parameters import REFERENCE
from fmus.platform_dynamics.rigid_body import RigidBodyModel, RigidBodyParameters, holding_forces
from fmus.platform_dynamics.table import VARIABLES

pytestmark = pytest.mark.fmu

GEOM = Geometry.reference()
PARAMS = RigidBodyParameters.from_platform(REFERENCE)
NOMINAL = np.array(REFERENCE.nominal_pose)
OUTPUTS = ["x", "y", "z", "alpha", "beta", "gamma", "vz", *(f"L[{i}]" for i in range(1, 7))]


@pytest.fixture(scope="session")
def platform_fmu(tmp_path_factory):
    from buildtools.build import FMU_SOURCES, build_fmu

    source = next(s for s in FMU_SOURCES if s.model_name == "PlatformDynamics")
    return str(build_fmu(source, build_dir=tmp_path_factory.mktemp("pd_build")))


def constant_forces(forces: np.ndarray, stop: float) -> np.ndarray:
    dtype = [("time", np.float64)] + [(f"F[{i + 1}]", np.float64) for i in range(6)]
    rows = [(t, *forces) for t in (0.0, stop)]
    return np.array(rows, dtype=dtype)


def simulate(path: str, forces: np.ndarray, stop: float, step: float = 1e-3, **params):
    from fmpy import simulate_fmu

    return simulate_fmu(
        path,
        stop_time=stop,
        step_size=step,
        output_interval=step,
        input=constant_forces(forces, stop),
        output=OUTPUTS,
        start_values=params,
    )


def test_model_description_declares_units_and_no_feedthrough(platform_fmu):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(platform_fmu) == []
    md = read_model_description(platform_fmu)
    declared = {v.name: v for v in VARIABLES}
    for var in md.modelVariables:
        assert var.unit == declared[var.name].unit, var.name
    assert md.outputs and all(not u.dependencies for u in md.outputs)
    assert {v.name for v in md.modelVariables if v.causality == "input"} == {
        *(f"F[{i}]" for i in range(1, 7)), "f_ext_x", "f_ext_y", "f_ext_z", "m_ext_x", "m_ext_y", "m_ext_z"}


def test_holding_forces_keep_the_pose_for_one_second(platform_fmu):
    result = simulate(platform_fmu, holding_forces(GEOM, PARAMS, NOMINAL), 1.0)
    for k, name in enumerate(["x", "y", "z"]):
        assert np.max(np.abs(result[name] - NOMINAL[k])) < 1e-6, name
    for name in ("alpha", "beta", "gamma"):
        assert np.max(np.abs(result[name])) < 1e-6, name
    np.testing.assert_allclose(result["L[1]"], inverse_kinematics(GEOM, NOMINAL).length[0], atol=1e-6)


def test_ten_percent_more_force_rises_as_the_dynamics_predict(platform_fmu):
    """Compared with an independent adaptive integration (scipy DOP853) of the pure model and, for
    the first instant, with the analytic z = z0 + a t^2 / 2 with a = [M^-1 H dF]_z."""
    forces = 1.1 * holding_forces(GEOM, PARAMS, NOMINAL)
    stop = 0.2
    result = simulate(platform_fmu, forces, stop)
    model = RigidBodyModel(GEOM, PARAMS)
    y0 = np.concatenate([NOMINAL, np.zeros(6)])
    sol = solve_ivp(lambda t, y: model.ode_rhs(y, forces), (0.0, stop), y0, method="DOP853",
                    rtol=1e-11, atol=1e-12, t_eval=result["time"])
    np.testing.assert_allclose(result["z"], sol.y[2], rtol=0, atol=1e-9)
    np.testing.assert_allclose(result["vz"], sol.y[8], rtol=0, atol=1e-8)
    assert result["z"][-1] > NOMINAL[2] + 1e-3
    a_z = model.accelerations(NOMINAL, np.zeros(6), forces)[2]
    t1 = result["time"][5]
    assert result["z"][5] - NOMINAL[2] == pytest.approx(0.5 * a_z * t1**2, rel=1e-3)


def test_any_communication_step_lands_on_the_same_trajectory(platform_fmu):
    forces = 1.1 * holding_forces(GEOM, PARAMS, NOMINAL)
    fine = simulate(platform_fmu, forces, 0.1, step=1e-3)
    coarse = simulate(platform_fmu, forces, 0.1, step=0.025, h_internal=1e-3)
    np.testing.assert_allclose(coarse["time"][-1], 0.1)
    assert coarse["z"][-1] == pytest.approx(fine["z"][-1], abs=1e-10)


def test_bad_parameter_is_reported_by_the_fmu(platform_fmu, capfd):
    """fmi2Error from the call that detects it, with the reason logged even without debug logging.
    (fmpy's default logger prints; a custom `logger=` would leave fmpy's one process-wide logger
    proxy pointing at a freed callback after simulate_fmu returns: docs/HOSTS.md.)"""
    from fmpy import simulate_fmu
    from fmpy.fmi1 import FMICallException

    with pytest.raises(FMICallException, match=r"fmi2ExitInitializationMode failed with status 3 \(error\)"):
        simulate_fmu(platform_fmu, stop_time=0.01, step_size=1e-3, start_values={"top_mass": -1.0})
    assert "parameter top_mass must be positive" in capfd.readouterr().out
