"""The system's vocabulary: signal names, models, components and the shared connections.

This is the one place where a name list or a connection of the Stewart-platform system is spelled.
The FMUs' variable tables take their signal names from here; the scenario generator
(ssp/generate.py), the archive checks (studies/scenario_values.py), `harness build`, the monolithic
reference (studies/monolithic.py) and the metrics read the lists and the connections from here.
The schemes' own wiring (what each controller reads and commands) is in fmus/common/schemes.py.

Frames: the pose is the top member's centre of mass in the base frame (x, y, z in m) and its Z-Y-X
Euler angles (alpha, beta, gamma in rad); the twist is the centre-of-mass velocity and the angular
velocity, both in the base frame. Limb k (1..6) joins base joint k to top joint k; a per-limb signal
is named `<name>[k]`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

# --------------------------------------------------------------------------- signals
N_LIMBS = 6
LIMBS = tuple(range(1, N_LIMBS + 1))  # limb numbers as the variable names use them

POSE = ("x", "y", "z", "alpha", "beta", "gamma")
POSE_UNITS = ("m", "m", "m", "rad", "rad", "rad")
TWIST = ("vx", "vy", "vz", "wx", "wy", "wz")
TWIST_UNITS = ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s")
STATE = POSE + TWIST  # what the platform outputs and the force controller / environment read
DESIRED_POSE = tuple(f"{a}_d" for a in POSE)
DESIRED_TWIST = tuple(f"{a}_d" for a in TWIST)
DESIRED = DESIRED_POSE + DESIRED_TWIST  # Setpoint outputs, controller inputs

#: the Environment's contact wrench on the top member (base frame, about the centre of mass)
ENVIRONMENT_WRENCH = ("f_x", "f_y", "f_z", "m_x", "m_y", "m_z")
#: the PlatformDynamics inputs it feeds, in the same order
EXTERNAL_WRENCH = ("f_ext_x", "f_ext_y", "f_ext_z", "m_ext_x", "m_ext_y", "m_ext_z")
WRENCH_UNITS = ("N", "N", "N", "N.m", "N.m", "N.m")
#: the WrenchSetpoint outputs / ForceController inputs: the desired end-effector wrench per pose axis
COMMANDED_WRENCH = ("f_d_x", "f_d_y", "f_d_z", "m_d_alpha", "m_d_beta", "m_d_gamma")


#: the Environment's normal contact force (N, >= 0)
NORMAL_FORCE = "normal_force"
#: the ForceController's weight estimate per pose axis (`ff_x` .. `ff_gamma`)
FEEDFORWARD = tuple(f"ff_{a}" for a in POSE)
#: the ForceController's condition number of H at the measured pose
COND_H = "cond_H"

# per-limb signals (each `<name>[k]` on the platform and the controllers, plain `<name>` on actuator k)
LIMB_LENGTH, LIMB_RATE, LIMB_FORCE, HOLDING_FORCE = "L", "Ldot", "F", "F_hold"
MEASURED_FORCE = "F_meas"
VALVE_CURRENT, SPOOL_COMMAND = "i", "xs"  # RateController output / ForceController output
DESIRED_LIMB_LENGTH, DESIRED_LIMB_RATE = "L_d", "Ldot_d"  # RateController outputs
DESIRED_LIMB_FORCE = "F_des"  # ForceController output
#: a HydraulicActuator's proportional spool command (input) and spool position (output)
SPOOL_POSITION_COMMAND, SPOOL_POSITION = "xs_cmd", "xs"
#: a HydraulicActuator's force to hold at initialisation (input, from the platform's F_hold)
INITIAL_FORCE = "F_init"
#: the PlatformDynamics' mass of the top member (parameter)
TOP_MASS = "top_mass"
#: the RateController's per-limb outputs
RATE_CONTROLLER_OUTPUTS = (VALVE_CURRENT, DESIRED_LIMB_LENGTH, DESIRED_LIMB_RATE)
#: the ForceController's per-limb outputs
FORCE_CONTROLLER_OUTPUTS = (SPOOL_COMMAND, DESIRED_LIMB_FORCE)
#: the PlatformDynamics' per-limb outputs (besides the pose, the twist and F_hold)
PLATFORM_LIMB_OUTPUTS = (LIMB_LENGTH, LIMB_RATE)
#: a HydraulicActuator's outputs: force, measured force, chamber pressures, spool position, flows
ACTUATOR_OUTPUTS = (LIMB_FORCE, MEASURED_FORCE, "p1", "p2", SPOOL_POSITION, "Q2", "Q1")
#: the actuator's chamber pressures
CHAMBER_PRESSURES = ("p1", "p2")


def column(component: str, variable: str) -> str:
    """The recorder's column name of `component.variable`: `platform.z`."""
    return f"{component}.{variable}"


def limb(name: str, k: int) -> str:
    """The variable name of limb k's signal `name`: `L[3]`."""
    return f"{name}[{k}]"


def limb_pattern(name: str) -> str:
    """The per-limb pattern of signal `name` for the variable tables (`variables.vector`): `L[{i}]`."""
    return f"{name}[{{i}}]"


def limb_names(name: str) -> tuple[str, ...]:
    """`name[1]` .. `name[6]`."""
    return tuple(limb(name, k) for k in LIMBS)


# --------------------------------------------------------------------------- models
@dataclass(frozen=True)
class FmuModel:
    """One FMU type: its model name and where its adapter lives (relative to the `fmus` package)."""

    name: str
    folder: str  # e.g. "controllers/setpoint"
    adapter: str  # the adapter script in that folder


PLATFORM_DYNAMICS = FmuModel("PlatformDynamics", "platform_dynamics", "platform_dynamics_fmu.py")
HYDRAULIC_ACTUATOR = FmuModel("HydraulicActuator", "hydraulics", "hydraulic_actuator_fmu.py")
SETPOINT_MODEL = FmuModel("Setpoint", "controllers/setpoint", "setpoint_fmu.py")
RATE_CONTROLLER = FmuModel("RateController", "controllers/rate_controller", "rate_controller_fmu.py")
FORCE_CONTROLLER = FmuModel("ForceController", "controllers/force_controller", "force_controller_fmu.py")
ENVIRONMENT_MODEL = FmuModel("Environment", "environment", "environment_fmu.py")
WRENCH_SETPOINT = FmuModel("WrenchSetpoint", "controllers/wrench_setpoint", "wrench_setpoint_fmu.py")

#: every FMU the project builds, in build order
MODELS: tuple[FmuModel, ...] = (PLATFORM_DYNAMICS, HYDRAULIC_ACTUATOR, SETPOINT_MODEL, RATE_CONTROLLER,
                                FORCE_CONTROLLER, ENVIRONMENT_MODEL, WRENCH_SETPOINT)

# --------------------------------------------------------------------------- components
SETPOINT = "setpoint"
CONTROLLER = "controller"
PLATFORM = "platform"
ENVIRONMENT = "environment"
FORCE_COMMAND = "force_command"


def actuator(k: int) -> str:
    """The component name of limb k's actuator."""
    return f"actuator{k}"


ACTUATORS = tuple(actuator(k) for k in LIMBS)

# --------------------------------------------------------------------------- connections
class Connection(NamedTuple):
    """`src.src_var -> dst.dst_var`."""

    src: str
    src_var: str
    dst: str
    dst_var: str


def equilibrium_start(platform: str = PLATFORM, actuators: tuple[str, ...] = ACTUATORS) -> list[Connection]:
    """`platform.F_hold[k] -> actuator_k.F_init`: each actuator starts holding its share of the load
    (init_mode 2). Optional in an archive; the generator always writes it."""
    return [Connection(platform, limb(HOLDING_FORCE, k), a, INITIAL_FORCE)
            for k, a in enumerate(actuators, start=1)]


def environment_connections(platform: str = PLATFORM, environment: str = ENVIRONMENT) -> list[Connection]:
    """An Environment: the pose and twist in, its contact wrench out to the platform."""
    return [Connection(platform, s, environment, s) for s in STATE] + [
        Connection(environment, out, platform, inp)
        for out, inp in zip(ENVIRONMENT_WRENCH, EXTERNAL_WRENCH, strict=True)
    ]


def force_command_connections(
    force_command: str = FORCE_COMMAND, controller: str = CONTROLLER
) -> list[Connection]:
    """A WrenchSetpoint: the controller's desired end-effector wrench."""
    return [Connection(force_command, s, controller, s) for s in COMMANDED_WRENCH]
