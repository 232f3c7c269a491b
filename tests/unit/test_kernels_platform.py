"""The rigid-body kernels (fmus/platform_dynamics/kernels.py, the model's one source) compiled
against the same source run as plain Python (the path without numba: numba missing,
STEWART_NO_NUMBA=1 or backend "python"), status codes and messages, backends.

Their physics is checked against the independent 13-body Newton-Euler formulation in
tests/unit/test_newton_euler.py and by energy and power balances in tests/unit/test_rigid_body.py."""

import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fmus.common.errors import ModelError
from fmus.common.kinematics import Geometry
from fmus.common.parameters import REFERENCE
from fmus.platform_dynamics import kernels
from fmus.platform_dynamics.rigid_body import RigidBodyModel, RigidBodyParameters

GEOM = Geometry.reference()
PARAMS = RigidBodyParameters.from_platform(REFERENCE)
NOMINAL = np.array(REFERENCE.nominal_pose)
ZERO_WRENCH = np.zeros(6)
REF = RigidBodyModel(GEOM, PARAMS, backend="python")

needs_numba = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba not importable (or STEWART_NO_NUMBA=1)")


def random_states(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """n states [pose; twist] around the nominal pose and n force vectors (N)."""
    rng = np.random.default_rng(seed)
    pose = NOMINAL + np.hstack([rng.uniform(-0.15, 0.15, (n, 3)), rng.uniform(-0.4, 0.4, (n, 3))])
    twist = np.hstack([rng.uniform(-1.0, 1.0, (n, 3)), rng.uniform(-3.0, 3.0, (n, 3))])
    forces = rng.uniform(-3000.0, 5000.0, (n, 6))
    return np.hstack([pose, twist]), forces


def close(a: np.ndarray, b: np.ndarray, rel: float) -> bool:
    """Agreement relative to the vector's size (component-wise relative errors are meaningless
    for components that cancel to ~0)."""
    return float(np.max(np.abs(a - b))) <= rel * max(1.0, float(np.max(np.abs(b))))


@pytest.fixture(scope="module")
def fast():
    if not kernels.AVAILABLE:
        pytest.skip("numba not importable (or STEWART_NO_NUMBA=1)")
    return RigidBodyModel(GEOM, PARAMS, backend="numba")


# ------------------------------------------------------------------ compiled = plain Python (no numba)
@needs_numba
@pytest.mark.parametrize("params", [
    PARAMS,
    replace(PARAMS, J_upper_axial=0.0),
    replace(PARAMS, m_lower=0.0, m_upper=0.0, J_lower=0.0, J_upper=0.0, J_upper_axial=0.0),
    replace(PARAMS, J_top=np.array([[30.0, 1.0, -2.0], [1.0, 25.0, 0.5], [-2.0, 0.5, 40.0]])),
], ids=["reference", "no-axial-inertia", "massless-limbs", "full-inertia"])
def test_rhs_kernel_equals_plain_python_at_random_states(params):
    ref = RigidBodyModel(GEOM, params, backend="python")
    fast = RigidBodyModel(GEOM, params, backend="numba")
    ys, Fs = random_states(300, seed=1)
    out = np.empty(12)
    worst = 0.0
    for y, F in zip(ys, Fs, strict=True):
        assert kernels.rhs(y, F, ZERO_WRENCH, fast.packed, out) == kernels.OK
        expected = ref.ode_rhs(y, F)
        worst = max(worst, float(np.max(np.abs(out - expected))) / max(1.0, float(np.max(np.abs(expected)))))
    assert worst < 1e-12, worst


@needs_numba
def test_rhs_and_advance_kernels_with_an_external_wrench_equal_the_reference(fast):
    """The external wrench [f_ext; m_ext] enters the compiled kernel as in plain Python (and changes
    the rates)."""
    ys, Fs = random_states(100, seed=7)
    rng = np.random.default_rng(8)
    out = np.empty(12)
    for y, F in zip(ys, Fs, strict=True):
        w = np.concatenate([rng.uniform(-3e3, 3e3, 3), rng.uniform(-500.0, 500.0, 3)])
        assert kernels.rhs(y, F, w, fast.packed, out) == kernels.OK
        assert close(out, REF.ode_rhs(y, F, w), 1e-12)
        assert close(fast.advance(y, F, 1e-3, 2, wrench=w)[:12],
                     REF.rk4_step(REF.rk4_step(y, F, 1e-3, w), F, 1e-3, w), 1e-13)
        # and it changes the answer (a wrench the kernel ignored would pass the line above only if 0)
        assert not close(REF.ode_rhs(y, F, w), REF.ode_rhs(y, F), 1e-6)


@needs_numba
def test_mass_matrix_part_of_the_kernel_via_zero_twist_unit_forces(fast):
    """acc(F + e_i) - acc(F) = M^-1 H e_i: the kernel's M and b enter linearly in the forces."""
    y = np.concatenate([NOMINAL + [0.02, -0.01, 0.03, 0.05, -0.04, 0.1], np.zeros(6)])
    base = np.full(6, 500.0)
    out0, out1 = np.empty(12), np.empty(12)
    kernels.rhs(y, base, ZERO_WRENCH, fast.packed, out0)
    for i in range(6):
        F = base.copy()
        F[i] += 1.0
        kernels.rhs(y, F, ZERO_WRENCH, fast.packed, out1)
        expected = REF.ode_rhs(y, F) - REF.ode_rhs(y, base)
        assert close(out1 - out0, expected, 1e-9)


@needs_numba
@pytest.mark.parametrize(("dt", "n"), [(1e-3, 1), (2.5e-3 / 3, 3), (1e-4, 10)])
def test_advance_kernel_equals_the_rk4_loop_and_outputs(fast, dt, n):
    ys, Fs = random_states(50, seed=2)
    for y, F in zip(ys, Fs, strict=True):
        out = fast.advance(y, F, dt, n)
        expected = y.copy()
        for _ in range(n):
            expected = REF.rk4_step(expected, F, dt)
        assert close(out[:12], expected, 1e-13)
        L, Ldot = REF.limb_lengths_and_rates(expected[:6], expected[6:])
        assert close(out[12:18], L, 1e-14)
        assert close(out[18:], Ldot, 1e-13)


@needs_numba
def test_limb_outputs_equal_plain_python(fast):
    ys, _ = random_states(100, seed=3)
    out = np.empty(12)
    for y in ys:
        assert kernels.limb_lengths_and_rates(y, fast.packed, out) == kernels.OK
        L, Ldot = REF.limb_lengths_and_rates(y[:6], y[6:])
        assert close(out[:6], L, 1e-15) and close(out[6:], Ldot, 1e-14)


@needs_numba
def test_long_trajectory_stays_with_plain_python(fast):
    """200 ms of free motion with h = 1 ms: rounding differences must not grow."""
    y = np.concatenate([NOMINAL + [0.01, 0.0, 0.02, 0.03, -0.02, 0.05], [0.1, -0.1, 0.2, 0.5, -0.3, 0.4]])
    F = REF.holding_forces(NOMINAL) * 1.05
    y_fast = y_ref = y
    for _ in range(200):
        y_fast = fast.advance(y_fast, F, 1e-3, 1)[:12]
        y_ref = REF.advance(y_ref, F, 1e-3, 1)[:12]
    assert close(y_fast, y_ref, 1e-12)


# ------------------------------------------------------------------ error handling
@needs_numba
def test_kernel_status_codes(fast):
    out = np.empty(12)
    y = np.concatenate([NOMINAL, np.zeros(6)])
    F = np.zeros(6)
    bad = y.copy()
    bad[0] = np.nan
    assert kernels.rhs(bad, F, ZERO_WRENCH, fast.packed, out) == kernels.POSE_NOT_FINITE
    bad = y.copy()
    bad[4] = np.pi / 2
    assert kernels.rhs(bad, F, ZERO_WRENCH, fast.packed, out) == kernels.EULER_SINGULAR
    bad = y.copy()
    bad[:3] = GEOM.p_base_joint[0] - GEOM.q_top_joint[0]
    assert kernels.rhs(bad, F, ZERO_WRENCH, fast.packed, out) == kernels.LIMB_TOO_SHORT
    assert kernels.rhs(y, np.array([np.nan, 0, 0, 0, 0, 0]), ZERO_WRENCH, fast.packed, out) != kernels.OK
    assert kernels.rhs(y, np.full(6, np.inf), ZERO_WRENCH, fast.packed, out) != kernels.OK


def _message(model: RigidBodyModel, y: np.ndarray, F: np.ndarray, dt: float = 1e-3, n: int = 1) -> str:
    with pytest.raises(ModelError) as info:
        model.advance(y, F, dt, n)
    return str(info.value)


@needs_numba
@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("case", ["nan-pose", "beta-90", "limb-1", "nan-force", "inf-force", "blow-up"])
def test_advance_raises_the_same_messages_compiled_and_plain(fast, case):
    y = np.concatenate([NOMINAL, np.zeros(6)])
    F = np.zeros(6)
    dt, n = 1e-3, 1
    if case == "nan-pose":
        y[0] = np.nan
    elif case == "beta-90":
        y[4] = np.pi / 2
    elif case == "limb-1":
        y[:3] = GEOM.p_base_joint[0] - GEOM.q_top_joint[0]
    elif case == "nan-force":
        F[0] = np.nan
    elif case == "inf-force":
        F[:] = np.inf
    else:  # huge forces for a long step: the state leaves the workspace
        F[:] = 1e150
        dt, n = 1.0, 3
    message = _message(fast, y, F, dt, n)
    assert message == _message(REF, y, F, dt, n)
    word = {"nan-pose": "not finite", "beta-90": "beta", "limb-1": "limb 1"}.get(case)
    if word:
        assert word in message


@needs_numba
def test_advance_does_not_modify_its_inputs(fast):
    y = np.concatenate([NOMINAL, np.zeros(6)])
    F = np.full(6, 600.0)
    y0, F0 = y.copy(), F.copy()
    first = fast.advance(y, F, 1e-3, 2)
    second = fast.advance(y, F, 1e-3, 2)
    assert np.array_equal(y, y0) and np.array_equal(F, F0) and np.array_equal(first, second)


# ------------------------------------------------------------------ backends and fallback
def test_python_backend_runs_the_plain_functions():
    assert REF.backend == "python" and RigidBodyModel(GEOM, PARAMS, backend="numpy").backend == "python"
    assert REF._entries is kernels.PLAIN
    assert not any(hasattr(f, "signatures") for f in kernels.PLAIN)  # no numba dispatcher
    out = REF.advance(np.concatenate([NOMINAL, np.zeros(6)]), np.full(6, 500.0), 1e-3, 2)
    assert out.shape == (24,)


def test_unknown_backend_is_refused():
    with pytest.raises(ModelError, match="backend"):
        RigidBodyModel(GEOM, PARAMS, backend="fortran")


def test_stewart_no_numba_forces_the_plain_python_path():
    """In a fresh interpreter with STEWART_NO_NUMBA=1: numba is not even imported, the default
    backend is plain Python, "numba" is refused, and the FMU adapter steps on that path."""
    code = (
        "import sys, numpy as np\n"
        "from fmus.platform_dynamics import kernels\n"
        "from fmus.platform_dynamics.rigid_body import RigidBodyModel\n"
        "from fmus.platform_dynamics.platform_dynamics_fmu import PlatformDynamics\n"
        "from fmus.common.kinematics import Geometry\n"
        "from fmus.common.parameters import REFERENCE\n"
        "from fmus.common.errors import ModelError\n"
        "m = RigidBodyModel(Geometry.reference(), REFERENCE)\n"
        "try:\n"
        "    RigidBodyModel(Geometry.reference(), REFERENCE, backend='numba'); ok = False\n"
        "except ModelError:\n"
        "    ok = True\n"
        "s = PlatformDynamics(instance_name='t', resources='.')\n"
        "s.setup(); s.set_vec('F', [500.0] * 6); s.step(0.0, 1e-3)\n"
        "print(kernels.AVAILABLE, 'numba' in sys.modules, m.backend, s.model.backend, ok)\n"
    )
    env = {**os.environ, "STEWART_NO_NUMBA": "1"}
    result = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert result.stdout.split() == ["False", "False", "python", "python", "True"]


@needs_numba
def test_default_backend_is_numba_when_available():
    assert RigidBodyModel(GEOM, PARAMS).backend == "numba"


@needs_numba
def test_cache_locator_ignores_the_source_folder(tmp_path):
    """Two copies of the kernels source in different folders (two FMU extractions) map to the same
    cache directory; a changed source maps to another one."""
    source = kernels.__file__
    copies = []
    for name in ("a", "b"):
        folder = tmp_path / name
        folder.mkdir()
        target = folder / "kernels.py"
        target.write_bytes(Path(source).read_bytes())
        copies.append(str(target))

    def locate(path: str) -> str:
        return kernels.ContentCacheLocator(kernels.advance.py_func, path).get_cache_path()

    assert locate(copies[0]) == locate(copies[1]) == kernels.advance.stats.cache_path
    with open(copies[1], "a") as f:
        f.write("\n# changed\n")
    assert locate(copies[1]) != locate(copies[0])
