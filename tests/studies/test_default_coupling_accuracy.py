"""The default coupling (harness.coupling.DEFAULT_COUPLING: the hold for Gauss-Seidel, the midpoint
for Jacobi) at the archive's default step keeps the co-simulated z within 1 % of the move of the
monolithic Radau reference, with both algorithms.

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


#: the default (harness.coupling), and the Gauss-Seidel variant that lowers this error (but damps a
#: growing oscillation, so it is not the default: tests/e2e/test_paper.py)
CANDIDATES = list(dict.fromkeys([DEFAULT_COUPLING, "midpoint-ahead"]))


@pytest.mark.slow
@pytest.mark.parametrize("coupling", CANDIDATES)
def test_coupling_within_one_percent_of_the_move_for_both_algorithms(coupling, built_archive):
    archive = built_archive("step_force_ff")
    model = MonolithicModel(read_system(archive))
    reference = model.simulate(STOP, interval=1e-4)
    for algorithm in ("gauss-seidel", "jacobi"):
        row = cosim_error(archive, reference, model.spec.step_size, algorithm, STOP, coupling=coupling)
        assert row.status == "ok", row
        assert row.err_z < Z_TOLERANCE, (algorithm, row.err_z)
        assert row.err_z > 0.0  # a real comparison, not a copy of the reference
