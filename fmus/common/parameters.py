"""The reference parameter set of the platform, in one place (SI units, no FMI imports).

The seed paper gives no numbers for the geometry, masses, cylinders or valves. The values below
are a plausible, documented mid-size hydraulic Stewart platform; each carries its source or
reasoning. They are the FMU parameter defaults and the values written into the SSV files.

Frames: the base frame `b` is fixed, origin at the centre of the base joint circle, z up. The
top frame `t` is attached to the top member with its origin at the top member's centre of mass.
Reading of the paper's coordinates: (0, 0, 140.0) -> (0, 0, 140.2) are taken as centimetres, so
the nominal pose has the top member's centre of mass at z = 1.400 m above the base plane and the
paper's move is a 2 mm step in z.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

GRAVITY = 9.81  # m/s^2, standard value used by the paper (Appendix A)


@dataclass(frozen=True)
class JointLayout:
    """Joint circles that generate the six base and six top joint positions.

    Joint i (1..6) sits at angle `centre_k +- half_spread` with k = (i-1)//2 on its circle; the
    top pairs are rotated by 60 deg against the base pairs, the classic 6-6 layout in which every
    limb runs from a base pair to the two neighbouring top pairs (Fichter 1986, ref. [3]).
    """

    base_radius: float = 0.80  # m: base joint circle (floor footprint of a 1.4 m high platform)
    top_radius: float = 0.50  # m: top joint circle
    base_half_spread_deg: float = 15.0  # deg: half the angle between the two joints of a base pair
    top_half_spread_deg: float = 10.0  # deg: half the angle between the two joints of a top pair
    top_joint_height: float = -0.10  # m: top joint plane below the top member's centre of mass
    # m: centre of the top joint circle relative to the top member's centre of mass (top frame x, y):
    # the payload sits 5 cm / 3 cm off-centre, as on a real rig; it breaks the three-fold symmetry,
    # so the limbs carry different loads and a z move can couple into x and y.
    top_offset_x: float = 0.05
    top_offset_y: float = 0.03

    def base_joints(self) -> np.ndarray:
        """p_base_joint, shape (6, 3): base joint positions in the base frame (m)."""
        angles = _pair_angles(0.0, self.base_half_spread_deg)
        return np.column_stack(
            [self.base_radius * np.cos(angles), self.base_radius * np.sin(angles), np.zeros(6)]
        )

    def top_joints(self) -> np.ndarray:
        """q_top_joint, shape (6, 3): top joint positions in the top frame (m)."""
        angles = _pair_angles(60.0, self.top_half_spread_deg)
        # limb i joins base joint i to the neighbouring top pair: shift the top list by one joint
        angles = np.roll(angles, 1)
        return np.column_stack(
            [
                self.top_offset_x + self.top_radius * np.cos(angles),
                self.top_offset_y + self.top_radius * np.sin(angles),
                np.full(6, self.top_joint_height),
            ]
        )


def _pair_angles(offset_deg: float, half_spread_deg: float) -> np.ndarray:
    centres = offset_deg + np.array([0.0, 120.0, 240.0])
    return np.deg2rad(np.repeat(centres, 2) + np.tile([-half_spread_deg, half_spread_deg], 3))


@dataclass(frozen=True)
class TopMember:
    """Rigid top member (end effector) about its centre of mass, top frame axes."""

    mass: float = 250.0  # kg: a 1.1 m steel/aluminium frame with a small payload plate
    Jxx: float = 25.0  # kg m^2: ~ m r^2 / 4 for r ~ 0.6 m (plate-like member)
    Jyy: float = 25.0  # kg m^2
    Jzz: float = 45.0  # kg m^2: ~ m r^2 / 2 - small, for the open frame
    Jxy: float = 0.0  # kg m^2: products of inertia (paper's sign: J = [[Jx, -Jxy, ...]])
    Jxz: float = 0.0
    Jyz: float = 0.0

    def inertia(self) -> np.ndarray:
        """J_top, 3x3 inertia tensor about the centre of mass in the top frame (kg m^2)."""
        return np.array(
            [
                [self.Jxx, -self.Jxy, -self.Jxz],
                [-self.Jxy, self.Jyy, -self.Jyz],
                [-self.Jxz, -self.Jyz, self.Jzz],
            ]
        )


@dataclass(frozen=True)
class Limb:
    """Two-part limb: lower part (cylinder barrel) on the base joint, upper part (piston and rod)
    on the top joint. Both axisymmetric about the limb axis (paper's assumption)."""

    m_lower: float = 12.0  # kg: 63/36 mm cylinder barrel with end caps, ~0.9 m long
    b_lower: float = 0.35  # m: base joint -> lower part's centre of mass (paper: b_i11)
    J_lower: float = 0.60  # kg m^2: transverse inertia of the lower part about its centre of mass
    m_upper: float = 6.0  # kg: piston and 36 mm rod, ~0.9 m long
    b_upper: float = 0.40  # m: top joint -> upper part's centre of mass (paper: b_i22)
    J_upper: float = 0.35  # kg m^2: transverse inertia of the upper part about its centre of mass
    J_upper_axial: float = 1.0e-3  # kg m^2: axial inertia of the rod (m r^2 / 2, r ~ 18 mm)


@dataclass(frozen=True)
class Cylinder:
    """Double-acting hydraulic cylinder, Appendix B. Chamber 2 is the cap side (extends the limb),
    chamber 1 the rod side. The limb length l spans b2 (cap chamber empty) .. b1 + b2."""

    area_cap: float = 3.117e-3  # m^2: A2, 63 mm bore (ISO 3320 standard bore)
    area_rod_side: float = 2.099e-3  # m^2: A1, 63 mm bore minus 36 mm rod
    b1: float = 0.80  # m: stroke
    b2: float = 1.00  # m: limb length with the cap chamber empty (retracted length)
    dead_volume_cap: float = 1.0e-4  # m^3: hoses and ports of chamber 2 (0.1 l)
    dead_volume_rod: float = 1.0e-4  # m^3: hoses and ports of chamber 1
    bulk_modulus: float = 1.0e9  # Pa: effective bulk modulus of mineral oil with hoses and air
    supply_pressure: float = 21.0e6  # Pa: 210 bar, common industrial supply
    return_pressure: float = 0.3e6  # Pa: 3 bar return line back pressure
    # m^3/(s Pa): laminar cross-piston leakage K1, 0.012 l/min at 10 MPa (a good servo cylinder's
    # piston seal leaks "practically nothing"; ten times more would, at the rate scheme's gain, hold
    # the platform 0.2 mm off its command, since the valve must stay open to feed the leak)
    leakage: float = 2.0e-14
    # N s/m: viscous friction c of the prismatic joint. The paper adjusted c to match its real
    # mechanism; 8 kN s/m (1.3 kN of seal friction at the 0.16 m/s full-flow speed, 2% of the 65 kN
    # stall force) gives the oil column a damping ratio of ~0.15 along the limb, the usual 0.1..0.2
    # of servo cylinders (Merritt 1967, sec. 6.2).
    damping: float = 8000.0


@dataclass(frozen=True)
class Valve:
    """Shared valve constants: both schemes use the same maximum spool opening (paper)."""

    flow_gain: float = 5.3e-4  # m^2/(s Pa^0.5): K_s = Cd w sqrt(2/rho), Cd 0.61, w 18 mm, rho 850
    max_opening: float = 5.0e-4  # m: spool stroke at rated current (0.5 l/s at 3.5 MPa per land)
    pressure_regularisation: float = 1.0e4  # Pa: width of the smoothed square root near zero drop


@dataclass(frozen=True)
class ServoValve:
    """Two-stage flow-control servovalve with spool feedback (Moog Type 30 class, ref. [8]).
    Current -> spool as a second-order lag, the usual catalogue approximation (Merritt 1967,
    Hydraulic Control Systems, sec. 5.5; Moog Type 30: ~150 Hz at -90 deg phase)."""

    rated_current: float = 0.015  # A: 15 mA rated current (Type 30 coils: 8..40 mA)
    natural_frequency: float = 2 * np.pi * 150.0  # rad/s
    damping_ratio: float = 0.7  # 1


@dataclass(frozen=True)
class ProportionalValve:
    """Direct-operated proportional valve with electronic spool position control: spool command
    -> spool as a first-order lag, saturated at the maximum opening."""

    time_constant: float = 1.5e-3  # s: fast closed-loop spool position controller


@dataclass(frozen=True)
class PlatformParameters:
    """The whole reference set."""

    joints: JointLayout = field(default_factory=JointLayout)
    top: TopMember = field(default_factory=TopMember)
    limb: Limb = field(default_factory=Limb)
    cylinder: Cylinder = field(default_factory=Cylinder)
    valve: Valve = field(default_factory=Valve)
    servo_valve: ServoValve = field(default_factory=ServoValve)
    proportional_valve: ProportionalValve = field(default_factory=ProportionalValve)
    gravity: float = GRAVITY
    nominal_pose: tuple[float, float, float, float, float, float] = (0.0, 0.0, 1.40, 0.0, 0.0, 0.0)


REFERENCE = PlatformParameters()
