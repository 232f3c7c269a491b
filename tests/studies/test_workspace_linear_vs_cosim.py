"""The linear model away from the nominal pose and payload against the nonlinear co-simulation: a small
step (no spool saturation) from an off-centre, raised, tilted pose with a heavy payload follows the
linear step response at that pose and payload, and not the one of the nominal pose."""

from __future__ import annotations

import numpy as np

from fmus.controllers.design.gains import DEFAULT_FORCE_GAINS
from fmus.controllers.design.linear_analysis import linear_model, step_response
from harness.recorder import read_csv
from harness.run import RunOptions, run_scenario
from studies.workspace.reach import POSE_NAMES
from tests.studies.conftest import archive_path

POSE = np.array([0.2, -0.1, 1.5, 0.05, -0.05, 0.1])
MASS = 400.0
STEP = 2e-5  # 20 um in z: about 1 % of the paper's move
T_STEP = 0.1


def test_small_step_at_a_non_nominal_pose_follows_that_poses_linear_response(tmp_path):
    archive = archive_path("step_force")  # no feed-forward: it sags, then holds still
    sets = ["setpoint.profile=0", f"setpoint.t_start={T_STEP}", f"platform.top_mass={MASS}"]
    for k, n in enumerate(POSE_NAMES):
        start = float(POSE[k])
        end = start + (STEP if n == "z" else 0.0)
        sets += [f"platform.{n}0={start!r}", f"setpoint.{n}_0={start!r}", f"setpoint.{n}_1={end!r}"]
    result = run_scenario(archive, RunOptions(stop_time=0.2, output=tmp_path / "small.csv", progress=False,
                                              variables=["platform.z", "setpoint.*_d"], sets=sets))
    cols = read_csv(result.output)
    t, z = np.asarray(cols["time"]), np.asarray(cols["platform.z"])
    after = t >= T_STEP
    z_hold = np.mean(z[(t > 0.06) & (t < T_STEP)])  # sagged under the load and held still
    y_cosim = z[after] - z_hold
    tau = t[after] - T_STEP
    move = np.array([0.0, 0.0, STEP, 0.0, 0.0, 0.0])
    here = step_response(linear_model(POSE, top_mass=MASS), "force", DEFAULT_FORCE_GAINS, move, tau).q[:, 2]
    nominal = step_response(linear_model(), "force", DEFAULT_FORCE_GAINS, move, tau).q[:, 2]
    err_here = np.max(np.abs(y_cosim - here)) / STEP
    err_nominal = np.max(np.abs(y_cosim - nominal)) / STEP
    assert err_here < 0.05, err_here  # the response within 5 % of the step at every instant (1.8 %)
    assert err_here < 0.7 * err_nominal, (err_here, err_nominal)  # and the pose/payload matter
