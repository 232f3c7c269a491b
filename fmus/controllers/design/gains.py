"""How the default controller gains were chosen (with `linear_analysis`, see README); the values are
the FMUs' start values in each controller's table.py.

Both sets start from the rounded output of the gain proposal at the nominal pose with the reference
parameters (fmus.common.parameters.REFERENCE), full linear models (cylinders and valves included),
times the tuning scale below:

* rate scheme: `propose_rate_gains(linear_model(), zeta=0.7, zeta_min=0.0)`: the fastest slowest pole
  with damping >= 0.7 while every pole stays stable. The lightly damped hydraulic modes (cylinder
  damping c = 8000 N s/m gives zeta ~ 0.04 on the lateral modes at 121 rad/s) limit kp; kv > 0 only
  destabilises them further (servovalve phase lag), so kv = 0.
* force scheme: `propose_force_gains(linear_model(), zeta=0.7, zeta_min=0.2)`: rigid-body poles of
  eq. (8) placed at omega_n = 200 rad/s, zeta = 0.7 per axis (Kp = M6_jj omega_n^2,
  Kv = 2 zeta omega_n M6_jj), kf from the full model, no pole less damped than 0.2.
"""

from __future__ import annotations

import math

from fmus.controllers.force_controller.table import DEFAULT_FORCE_GAINS
from fmus.controllers.rate_controller.table import DEFAULT_RATE_GAINS

RATE_ZETA, RATE_ZETA_MIN = 0.7, 0.0
FORCE_ZETA, FORCE_ZETA_MIN = 0.7, 0.2

#: Re-run the proposals (and update these numbers and the README) when REFERENCE changes: the test
#: tests/unit/test_linear_analysis.py::test_default_gains_are_the_rounded_proposals checks them.
#: The scale that `python -m studies.tuning` picks on top of each proposal, by one procedure for
#: both schemes (fastest 2 % settling with overshoot <= 10 % and a 6 dB gain margin left; README).
RATE_TUNING_SCALE = math.sqrt(2)
FORCE_TUNING_SCALE = 1.0

#: The FMU start values live with their controllers (rate_controller/table.py,
#: force_controller/table.py); re-exported here beside the rules that chose them.
__all__ = ["DEFAULT_FORCE_GAINS", "DEFAULT_RATE_GAINS", "FORCE_TUNING_SCALE", "FORCE_ZETA", "FORCE_ZETA_MIN",
           "RATE_TUNING_SCALE", "RATE_ZETA", "RATE_ZETA_MIN"]
