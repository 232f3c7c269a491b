"""Double-acting hydraulic cylinder, Appendix B of the seed (eqs. b1-b10, errata applied).

Pure scalar functions on plain floats (no numpy in the hot path: the co-simulation step budget is
tens of microseconds). Chamber 2 is the cap side, chamber 1 the rod side; the limb length `L` spans
`b2` (cap chamber empty) .. `b1 + b2` (rod chamber empty). Pressures are absolute (Pa).

The pressure physics lives in ONE function, `pressure_rates_and_jacobian` (`fmus.common.jit.jitable`:
compiled into the FMU's integrator `fmus.hydraulics.kernel` where numba is present, plain Python
otherwise), used by the integrator and, through the wrapper `pressure_rates`, by
`fmus.hydraulics.actuator.derivatives` (the monolithic-ODE interface) and the linear analysis.

The constants travel as one `PressureConstants` (built once by `ActuatorParams` as `params.k`): a
NamedTuple, read by name (`k.ps`) where speed does not matter and unpacked in one statement in the
hot path (`pressure_rates_and_jacobian`, which also unpacks the same sixteen floats packed as an
array for the compiled integrator), so no code reads a constant by its position.
"""

from __future__ import annotations

from typing import NamedTuple

from fmus.common.jit import jitable


class PressureConstants(NamedTuple):
    """The constants of the pressure equations, SI."""

    A1: float  # m^2: rod-side (annulus) area, chamber 1
    A2: float  # m^2: cap-side area, chamber 2
    b1: float  # m: stroke
    b2: float  # m: limb length with the cap chamber empty
    V01: float  # m^3: dead volume of chamber 1
    V02: float  # m^3: dead volume of chamber 2
    beta: float  # Pa: bulk modulus
    ps: float  # Pa: supply pressure
    pr: float  # Pa: return pressure
    K1: float  # m^3/(s Pa): cross-piston leakage
    Ks: float  # m^2/(s Pa^0.5): orifice flow gain
    dp_reg2: float  # Pa^2: square of the root regularisation dp_reg
    p_cav: float  # Pa: cavitation pressure
    dp_cav: float  # Pa: width of the cavitation transition
    p_relief: float  # Pa: port relief setting
    K_relief: float  # m^3/(s Pa): relief valve gain


def signed_sqrt(x: float, dp_reg: float) -> float:
    """Regularised signed square root `x / (x^2 + dp_reg^2)^(1/4)` (Pa^0.5).

    Odd (reverse pressure drop -> reverse flow), smooth, slope 1/sqrt(dp_reg) at 0 instead of
    infinity, and -> sign(x) sqrt(|x|) for |x| >> dp_reg (relative error ~ dp_reg^2 / (4 x^2)).
    """
    return x * (x * x + dp_reg * dp_reg) ** -0.25


@jitable
def piston_volumes(
    L: float, A1: float, A2: float, b1: float, b2: float, V01: float, V02: float
) -> tuple[float, float]:
    """(V1, V2) (m^3): rod-side and cap-side volumes including dead volumes at limb length L.

    The piston position is clipped to the stroke: beyond an end the piston rests on the stop (the
    stop deforms, see `end_stop_force`), so a chamber never shrinks below its dead volume.
    """
    x = L - b2
    if x < 0.0:
        x = 0.0
    elif x > b1:
        x = b1
    return A1 * (b1 - x) + V01, A2 * x + V02


def chamber_volumes(L: float, k: PressureConstants) -> tuple[float, float]:
    """`piston_volumes` on the constants `k`: the one place the volumes are computed (the
    integrator, `ActuatorParams.volumes`, the linear analysis)."""
    return piston_volumes(L, k.A1, k.A2, k.b1, k.b2, k.V01, k.V02)


@jitable
def land_drops(p1: float, p2: float, x_open: float, ps: float, pr: float) -> tuple[float, float]:
    """(da, db) (Pa): pressure drops over the metering lands feeding chamber 2 and draining chamber 1
    for the opening `x_open` (positive: supply -> 2 and 1 -> return; negative: 2 -> return, supply -> 1)."""
    if x_open >= 0.0:
        return ps - p2, p1 - pr
    return p2 - pr, ps - p1


def valve_flows(p1: float, p2: float, x_open: float, k: PressureConstants) -> tuple[float, float]:
    """(Q1, Q2) (m^3/s): Q2 net flow from the valve into chamber 2, Q1 net flow out of chamber 1
    into the valve, for the opening `x_open` (m, positive: supply -> 2 and 1 -> return), (b2)-(b9)."""
    Ks, d2 = k.Ks, k.dp_reg2
    da, db = land_drops(p1, p2, x_open, k.ps, k.pr)
    return Ks * x_open * db * (db * db + d2) ** -0.25, Ks * x_open * da * (da * da + d2) ** -0.25


@jitable
def pressure_rates_and_jacobian(p1, p2, x_open, L, Ldot, k, jacobian):  # noqa: ANN001, ANN201
    """`pressure_rates` with a uniform result for compiled callers: always six values
    (dp1, dp2, j11, j12, j21, j22), the Jacobian entries 0 when `jacobian` is False. `k` is a
    `PressureConstants` or the same sixteen floats as an array (the compiled integrator's)."""
    A1, A2, b1, b2, V01, V02, beta, ps, pr, K1, Ks, d2, p_cav, dp_cav, p_rel, K_rel = k
    V1, V2 = piston_volumes(L, A1, A2, b1, b2, V01, V02)
    x = L - b2
    v = Ldot if 0.0 < x < b1 else 0.0  # the piston rate the chambers see: 0 on a stop
    da, db = land_drops(p1, p2, x_open, ps, pr)
    ra = (da * da + d2) ** -0.25
    rb = (db * db + d2) ** -0.25
    Q2 = Ks * x_open * da * ra
    Q1 = Ks * x_open * db * rb
    qL = K1 * (p1 - p2)
    n2 = Q2 + qL - A2 * v
    n1 = -Q1 - qL + A1 * v
    rel2 = p2 > p_rel
    rel1 = p1 > p_rel
    if rel2:
        n2 -= K_rel * (p2 - p_rel)
    if rel1:
        n1 -= K_rel * (p1 - p_rel)
    c2 = beta / V2
    c1 = beta / V1
    cav2 = n2 < 0.0 and p2 < p_cav + dp_cav
    cav1 = n1 < 0.0 and p1 < p_cav + dp_cav
    s2 = max(p2 - p_cav, 0.0) / dp_cav if cav2 else 1.0
    s1 = max(p1 - p_cav, 0.0) / dp_cav if cav1 else 1.0
    dp2 = c2 * s2 * n2
    dp1 = c1 * s1 * n1
    if not jacobian:
        return dp1, dp2, 0.0, 0.0, 0.0, 0.0
    # d g(d)/d d of the regularised root g = d (d^2 + r^2)^-1/4
    ax = Ks * abs(x_open)
    ga = ra * (1.0 - 0.5 * da * da / (da * da + d2))
    gb = rb * (1.0 - 0.5 * db * db / (db * db + d2))
    j22 = c2 * s2 * (-ax * ga - K1 - (K_rel if rel2 else 0.0))
    j21 = c2 * s2 * K1
    j11 = c1 * s1 * (-ax * gb - K1 - (K_rel if rel1 else 0.0))
    j12 = c1 * s1 * K1
    if cav2 and p2 > p_cav:
        j22 += c2 * n2 / dp_cav
    if cav1 and p1 > p_cav:
        j11 += c1 * n1 / dp_cav
    return dp1, dp2, j11, j12, j21, j22


def pressure_rates(
    p1: float, p2: float, x_open: float, L: float, Ldot: float, k: PressureConstants, jacobian: bool = False
) -> tuple[float, ...]:
    """Chamber pressure rates from the volume balances (b6)-(b9), with cavitation.

    Returns (dp1/dt, dp2/dt) in Pa/s, and with `jacobian=True` also the analytic partial
    derivatives (d dp1/dp1, d dp1/dp2, d dp2/dp1, d dp2/dp2) in 1/s.

        V2/beta2 dp2/dt =  Q2 + K1 (p1 - p2) - A2 v - Qrelief(p2)
        V1/beta1 dp1/dt = -Q1 - K1 (p1 - p2) + A1 v - Qrelief(p1)   (v: piston rate on the chambers)

    Above supply: a chamber squeezed by the load above ps drives reverse flow back into the supply
    line through a valve land open to it (the regularised root is odd); above p_relief each chamber's
    port relief valve (anti-shock valve) dumps Qrelief = K_relief (p - p_relief) to return, so a
    trapped chamber cannot reach unphysical pressures.

    Cavitation: while a chamber is drained (right-hand side < 0), its effective bulk modulus falls
    linearly from beta at p_cav + dp_cav to 0 at p_cav (air release, then vapour), so the pressure
    approaches p_cav and never goes below it. The void volume is not tracked: inflow restores the
    full bulk modulus at once.

    The equations are `pressure_rates_and_jacobian` (the one source, also compiled into the
    integrator).
    """
    rates = pressure_rates_and_jacobian(p1, p2, x_open, L, Ldot, k, jacobian)
    return rates if jacobian else rates[:2]


def hydraulic_force(p1: float, p2: float, A1: float, A2: float) -> float:
    """Pressure force on the piston (N), positive extends: p2 A2 - p1 A1."""
    return p2 * A2 - p1 * A1


def end_stop_force(L: float, Ldot: float, b1: float, b2: float, k_stop: float, c_stop: float) -> float:
    """Stroke end-stop force (N), positive extends.

    Outside the stroke [b2, b1 + b2] a linear spring-damper of stiffness k_stop and damping c_stop
    pushes the limb back; the force is clipped so that the stop never pulls (it only pushes).
    """
    if b2 > L:
        f = k_stop * (b2 - L) - c_stop * Ldot
        return f if f > 0.0 else 0.0
    lmax = b1 + b2
    if lmax < L:
        f = -k_stop * (L - lmax) - c_stop * Ldot
        return f if f < 0.0 else 0.0
    return 0.0
