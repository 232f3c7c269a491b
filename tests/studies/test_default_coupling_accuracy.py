"""The default coupling (harness.coupling.DEFAULT_COUPLING: the midpoint, with the master's feed-through
resolution) at the archive's default step keeps the co-simulated z within 1 % of the move of the
monolithic Radau reference, with both algorithms; the hold with plain Jacobi (libcosim's and Ecos's
master) does not at that step.

Cheap setting: step_force_ff to 0.13 s (the move starts at 0.1 s; its z error peaks during the rise,
about 10-20 ms later). The reference is a different path of computation (one stiff ODE, Radau, tight
tolerance), so a wrong coupling sign or a broken extrapolation shows up as a z error over 20 um.
"""

from __future__ import annotations

import pytest

from harness.coupling import DEFAULT_COUPLING
from studies.accuracy import Z_TOLERANCE, cosim_error
from studies.monolithic import MonolithicModel
from studies.scenario_values import read_system

STOP = 0.13


@pytest.mark.slow
def test_default_coupling_within_one_percent_of_the_move_for_both_algorithms(built_archive):
    archive = built_archive("step_force_ff")
    model = MonolithicModel(read_system(archive))
    reference = model.simulate(STOP, interval=1e-4)
    for algorithm in ("gauss-seidel", "jacobi"):
        row = cosim_error(archive, reference, model.spec.step_size, algorithm, STOP,
                          coupling=DEFAULT_COUPLING)
        assert row.status == "ok", row
        assert row.err_z < Z_TOLERANCE, (algorithm, row.err_z)
        assert row.err_z > 0.0  # a real comparison, not a copy of the reference
    plain = cosim_error(archive, reference, model.spec.step_size, "jacobi", STOP, coupling="zoh",
                        feedthrough="off")
    assert not plain.err_z < Z_TOLERANCE, plain  # the default is what makes this step accurate
