"""Monolithic reference: every component's equations in one stiff ODE, integrated with Radau (no FMI).

The system is read from a scenario archive (`studies.scenario_values.read_system`: FMU start values,
bound SSV values, `--set` overrides) and mapped with the same pure functions the FMU adapters use
(`geometry_from_values`, `rigid_body_parameters`, `initial_pose`, `actuator_parameters`,
`setpoint_parameters`, `rate_gains`, `force_settings`), so the reference and the FMUs cannot drift
apart. The right-hand side calls the pure models directly:

* platform: `RigidBodyModel.ode_rhs([pose; twist], F)` and `limb_lengths_and_rates`;
* actuator k: `actuator.derivatives(state, inputs)`, `force(...)` -> F[k], `measured_force` -> F_meas[k];
* setpoint: `setpoint(params, t)`;
* environment (force-control scenarios): `environment_wrench(contact, push, t, pose, twist)` as the
  platform's external wrench; force command: `commanded_wrench(hold, timing, t)` as the controller's
  desired wrench (the co-simulation holds both over a step; the contact's edges are not breakpoints,
  the push's and the command's are);
* controller, a static law evaluated at t (continuous time; the co-simulation's zero-order hold
  converges to it as h -> 0): the FMUs' own law objects `RateControlLaw.evaluate(...)` -> i or
  `ForceControlLaw.evaluate(..., sample=False)` -> xs_cmd (its weight estimate handed in from the
  continuous-time integral below, its forward-kinematics seed the exact pose).

State y = [pose (6); twist (6); (p1, p2, xs, vs) x 6 limbs; (force scheme with gravity_ff) the
integral of the measured wrench H F_meas over [t_ff_start, t_ff_end] (6)]. The feed-forward wrench
is w_ff = integral / (t_ff_end - t_ff_start) after the window and 0 before and during it: the
continuous-time equivalent of the controller's sample average. A window that is the start time alone
(t_ff_start = t_ff_end = t0) is the one sample of the initial state, applied from t0 on (the
co-simulation applies it from the second step).

Integration: piecewise between the discontinuities (setpoint step / move edges, feed-forward window
edges), each piece with Radau (rtol 1e-9 by default, an absolute tolerance scaled per state), dense
output kept so the solution can be evaluated at any time (e.g. on a co-simulation's grid).

Initial state: the platform at rest at its initial pose; actuator k with the limb length L_k(pose0)
and `actuator.initial_state` for its init_mode (0 given pressures; 1 equilibrium holding F_hold;
2 equilibrium holding F_init, which is the platform's holding force of limb k at the initial pose
when `platform.F_hold[k]` feeds it, else the F_init value of the archive).

`pose_from_fk` (the force controller measuring the pose by forward kinematics from L) is honoured:
the measured pose is FK of the exact limb lengths with the controller's geometry, the twist H^-T Ldot.
"""

from __future__ import annotations

import time as _time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from fmus.common.geometry_table import geometry_from_values
from fmus.common.kinematics import jacobian_H
from fmus.common.schemes import Scheme
from fmus.common.vocabulary import (
    ACTUATOR_OUTPUTS,
    COMMANDED_WRENCH,
    COND_H,
    DESIRED,
    DESIRED_LIMB_FORCE,
    ENVIRONMENT_WRENCH,
    FEEDFORWARD,
    HOLDING_FORCE,
    N_LIMBS,
    NORMAL_FORCE,
    PLATFORM_LIMB_OUTPUTS,
    POSE,
    RATE_CONTROLLER_OUTPUTS,
    SPOOL_COMMAND,
    TWIST,
    column,
    limb,
)
from fmus.controllers.force_controller.force_control import (
    ForceControlLaw,
)
from fmus.controllers.force_controller.table import force_settings
from fmus.controllers.rate_controller.rate_control import RateControlLaw
from fmus.controllers.rate_controller.table import rate_gains
from fmus.controllers.setpoint.setpoint import SINE, SMOOTH, STEP, setpoint
from fmus.controllers.setpoint.table import setpoint_parameters
from fmus.controllers.wrench_setpoint.table import command_profile, commanded_wrench
from fmus.environment.contact import environment_wrench
from fmus.environment.table import plane_contact, push_schedule
from fmus.hydraulics.actuator import (
    INIT_EQUILIBRIUM_INPUT,
    ActuatorInputs,
    ActuatorState,
    derivatives,
    flows,
    force,
    measured_force,
)
from fmus.hydraulics.table import actuator_parameters, initial_actuator_state
from fmus.platform_dynamics.rigid_body import RigidBodyModel
from fmus.platform_dynamics.table import initial_pose, rigid_body_parameters
from harness.results import write_columns
from studies.scenario_values import SystemSpec, read_system

#: evaluation times inside a piece are kept this far from its end, so a step profile (which counts
#: as reached 1 ns before t_start) is seen on the right side of the breakpoint
_EDGE = 1e-8

#: typical magnitude of each kind of state (for the absolute tolerance atol = rtol * scale)
STATE_SCALES = {
    "position": 1.0,  # m
    "angle": 1.0,  # rad
    "velocity": 0.1,  # m/s
    "rate": 0.1,  # rad/s
    "pressure": 1.0e7,  # Pa
    "spool": 5.0e-4,  # m
    "spool_rate": 0.5,  # m/s
    "wrench_integral": 1.0e3,  # N s
}


@dataclass(frozen=True)
class Piece:
    """A time interval without discontinuities and the switches that hold on it."""

    t0: float
    t1: float
    ff_window: bool  # integrate the measured wrench
    ff_active: bool  # add w_ff = integral / window length


#: (valve current, spool command) of the six limbs
Commands = tuple[np.ndarray, np.ndarray]


class RateReference:
    """The RateController's law (the FMU's `RateControlLaw`) as the monolithic model runs it."""

    gravity_ff = False
    takes_wrench_command = False

    def __init__(self, model: MonolithicModel, cv: dict[str, object]) -> None:
        self.gains = rate_gains(cv)
        self.law = RateControlLaw(model.controller_geometry, self.gains)

    def command(self, t: float, y: np.ndarray, piece: Piece | None, pose: np.ndarray, twist: np.ndarray,
                L: np.ndarray, Ldot: np.ndarray, F_meas: np.ndarray, pose_d: np.ndarray,
                twist_d: np.ndarray, ydot: np.ndarray, out: dict[str, np.ndarray]) -> Commands:
        """(valve current, spool command) per limb; the controller's outputs into `out`."""
        current, L_d, Ldot_d = self.law.evaluate(pose_d, twist_d, L, Ldot)
        out.update(i=current, L_d=L_d, Ldot_d=Ldot_d)
        return current, np.zeros(N_LIMBS)

    @staticmethod
    def columns(controller: str, s: dict[str, np.ndarray], cols: dict[str, np.ndarray]) -> None:
        """The controller's output columns into `cols`."""
        for var in RATE_CONTROLLER_OUTPUTS:
            for k in range(N_LIMBS):
                cols[column(controller, limb(var, k + 1))] = s[var][:, k]


class ForceReference:
    """The ForceController's law (the FMU's `ForceControlLaw`) as the monolithic model runs it: the
    weight estimate is taken in continuous time (the state's integral), so the law runs without its
    sampled estimator and is handed w_ff each time."""

    takes_wrench_command = True

    def __init__(self, model: MonolithicModel, cv: dict[str, object]) -> None:
        self.model = model
        self.gains, self.limits, self.options = force_settings(cv)
        self.gravity_ff = self.options.gravity_ff
        self.wrench_d = np.array([float(cv[n]) for n in COMMANDED_WRENCH])
        self.law = ForceControlLaw(
            model.controller_geometry,
            self.gains,
            self.limits,
            replace(self.options, gravity_ff=False),
            model.pose0,
        )
        point = self.options.t_ff_end == self.options.t_ff_start == model.spec.start_time
        if self.gravity_ff and not (self.options.t_ff_end > self.options.t_ff_start or point):
            raise ValueError(
                "monolithic model: the feed-forward window must have a positive length or be the "
                f"start time alone (t_ff_start {self.options.t_ff_start}, "
                f"t_ff_end {self.options.t_ff_end})"
            )

    def command(self, t: float, y: np.ndarray, piece: Piece | None, pose: np.ndarray, twist: np.ndarray,
                L: np.ndarray, Ldot: np.ndarray, F_meas: np.ndarray, pose_d: np.ndarray,
                twist_d: np.ndarray, ydot: np.ndarray, out: dict[str, np.ndarray]) -> Commands:
        """(valve current, spool command) per limb; the controller's outputs into `out` and the weight
        integral's rate into `ydot`."""
        m = self.model
        # continuous time has no previous sample: the exact pose seeds forward kinematics
        self.law.seed_pose = pose
        w_ff = np.zeros(6)
        if self.gravity_ff:
            if piece is None or piece.ff_window or piece.ff_active:
                pose_m, _ = self.law.measured_pose_twist(pose, twist, L, Ldot, move_seed=False)
                H = jacobian_H(m.controller_geometry, pose_m)
            if piece is not None and piece.ff_window:
                ydot[m.i_int :] = H @ F_meas
            if piece is not None and piece.ff_active:
                length = self.options.t_ff_end - self.options.t_ff_start
                w_ff = y[m.i_int :] / length if length > 0 else m.w_ff_point
        wrench_d = self.wrench_d
        if m.command is not None:
            wrench_d = commanded_wrench(*m.command, m._inside(t, piece))
        self.law.w_ff = w_ff
        law = self.law.evaluate(t, pose_d, twist_d, pose, twist, F_meas, L, Ldot, wrench_d, sample=False)
        out.update(xs_cmd=law.xs, F_des=law.F_des, cond_H=np.array(law.cond_H), w_ff=w_ff)
        return np.zeros(N_LIMBS), law.xs

    @staticmethod
    def columns(controller: str, s: dict[str, np.ndarray], cols: dict[str, np.ndarray]) -> None:
        """The controller's output columns into `cols`."""
        for var, key in ((SPOOL_COMMAND, "xs_cmd"), (DESIRED_LIMB_FORCE, "F_des")):
            for k in range(N_LIMBS):
                cols[column(controller, limb(var, k + 1))] = s[key][:, k]
        cols[column(controller, COND_H)] = s["cond_H"]
        for j, name in enumerate(FEEDFORWARD):
            cols[column(controller, name)] = s["w_ff"][:, j]


#: the reference law of each scheme
REFERENCE_LAWS: dict[Scheme, type[RateReference] | type[ForceReference]] = {
    Scheme.RATE: RateReference, Scheme.FORCE: ForceReference}


class MonolithicModel:
    """The whole system of one scenario as an ODE `rhs(t, y, piece)`."""

    def __init__(self, spec: SystemSpec) -> None:
        self.spec = spec
        self.scheme = spec.scheme
        pv = spec.values[spec.platform]
        self.geometry = geometry_from_values(pv)
        self.rigid = RigidBodyModel(self.geometry, rigid_body_parameters(pv))
        self.pose0 = initial_pose(pv)
        self.rigid.check_pose(self.pose0, what="initial pose (x0..gamma0)")
        self.actuators = [actuator_parameters(spec.values[a]) for a in spec.actuators]
        self.setpoint_params = setpoint_parameters(spec.values[spec.setpoint])
        cv = spec.values[spec.controller]
        self.controller_geometry = geometry_from_values(cv)
        self.reference = REFERENCE_LAWS[self.scheme](self, cv)  # the controller's law, by scheme
        self.gravity_ff = self.reference.gravity_ff
        # environment (contact + push) and force command of the force-control scenarios (issue 15)
        self.contact = self.push = self.command = None
        if spec.environment is not None:
            ev = spec.values[spec.environment]
            self.contact, self.push = plane_contact(ev), push_schedule(ev)
        if spec.force_command is not None:
            if not self.reference.takes_wrench_command:
                raise ValueError("monolithic model: a WrenchSetpoint needs the ForceController")
            self.command = command_profile(spec.values[spec.force_command])
        #: the weight estimate of a window that is the start time alone: one sample of the initial state
        self.w_ff_point: np.ndarray | None = None
        self.n_states = 12 + 4 * N_LIMBS + (6 if self.gravity_ff else 0)
        self.i_act = 12
        self.i_int = 12 + 4 * N_LIMBS
        self.n_rhs = 0

    # ------------------------------------------------------------------ set-up
    def holding_forces(self) -> np.ndarray:
        """Actuator forces (N) holding the platform at rest at the initial pose (PlatformDynamics F_hold)."""
        return self.rigid.holding_forces(self.pose0)

    def initial_state(self) -> np.ndarray:
        """y0: the platform at rest at its initial pose, each actuator started by its init_mode."""
        y = np.zeros(self.n_states)
        y[:6] = self.pose0
        L0, _ = self.rigid.limb_lengths_and_rates(self.pose0, np.zeros(6))
        hold = None
        for k, name in enumerate(self.spec.actuators):
            v = self.spec.values[name]
            F_init = float(v["F_init"])  # the input's start value, unless it is connected to F_hold
            if int(v["init_mode"]) == INIT_EQUILIBRIUM_INPUT and self.spec.f_init_connected[k]:
                hold = self.holding_forces() if hold is None else hold
                F_init = float(hold[k])
            s = initial_actuator_state(v, float(L0[k]), F_init)
            y[self.i_act + 4 * k : self.i_act + 4 * k + 4] = (s.p1, s.p2, s.xs, s.vs)
        return y

    def atol(self, rtol: float) -> np.ndarray:
        """Absolute tolerance per state: rtol times the state's typical magnitude (STATE_SCALES)."""
        s = STATE_SCALES
        scale = [s["position"]] * 3 + [s["angle"]] * 3 + [s["velocity"]] * 3 + [s["rate"]] * 3
        scale += [s["pressure"], s["pressure"], s["spool"], s["spool_rate"]] * N_LIMBS
        if self.gravity_ff:
            scale += [s["wrench_integral"]] * 6
        return rtol * np.array(scale)

    def breakpoints(self) -> list[float]:
        """Times where an input of the ODE jumps or changes its law (setpoint, feed-forward window)."""
        sp = self.setpoint_params
        out = []
        if sp.profile in (STEP, SINE):
            out.append(sp.t_start)
        elif sp.profile == SMOOTH:
            out += [sp.t_start, sp.t_start + sp.duration]
        if self.gravity_ff:
            out += [self.reference.options.t_ff_start, self.reference.options.t_ff_end]
        for start, duration, rise in self._pulses():
            out += [start, start + rise, start + duration - rise, start + duration]
        return sorted(set(out))

    def _pulses(self) -> list[tuple[float, float, float]]:
        """(start, duration, rise) of the push and of the force command (their edges are breakpoints)."""
        out = []
        if self.push is not None and self.push.magnitude != 0.0:
            out.append((self.push.start, self.push.duration, self.push.rise))
        if self.command is not None:
            out.append(self.command[1])
        return out

    def pieces(self, t0: float, t1: float) -> list[Piece]:
        """[t0, t1] split at the breakpoints inside it."""
        edges = [t0, *(b for b in self.breakpoints() if t0 < b < t1), t1]
        out = []
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            mid = 0.5 * (a + b)
            win = act = False
            if self.gravity_ff:
                options = self.reference.options
                win = options.t_ff_start <= mid <= options.t_ff_end
                act = mid > options.t_ff_end
            out.append(Piece(a, b, win, act))
        return out

    # ------------------------------------------------------------------ the right-hand side
    @staticmethod
    def _inside(t: float, piece: Piece | None) -> float:
        if piece is not None and piece.t1 - piece.t0 > 2 * _EDGE:
            return min(max(t, piece.t0), piece.t1 - _EDGE)
        return t

    def _desired(self, t: float, piece: Piece | None) -> tuple[np.ndarray, np.ndarray]:
        return setpoint(self.setpoint_params, self._inside(t, piece))

    def evaluate(self, t: float, y: np.ndarray, piece: Piece | None = None) -> dict[str, np.ndarray]:
        """Every signal of the system at (t, y): dy/dt under "ydot" plus the FMUs' outputs."""
        self.n_rhs += 1
        pose, twist = y[:6], y[6:12]
        L, Ldot = self.rigid.limb_lengths_and_rates(pose, twist)
        pose_d, twist_d = self._desired(t, piece)
        states = [
            ActuatorState(*y[self.i_act + 4 * k : self.i_act + 4 * k + 4].tolist()) for k in range(N_LIMBS)
        ]
        F_meas = np.array([measured_force(s, float(L[k]), float(Ldot[k]), p)
                           for k, (s, p) in enumerate(zip(states, self.actuators, strict=True))])
        out: dict[str, np.ndarray] = {"pose_d": pose_d, "twist_d": twist_d, "L": L, "Ldot": Ldot}
        ydot = np.zeros(self.n_states)
        cmd_i, cmd_x = self.reference.command(t, y, piece, pose, twist, L, Ldot, F_meas, pose_d, twist_d,
                                              ydot, out)
        F = np.empty(N_LIMBS)
        Ll, Ldl, il, xl = L.tolist(), Ldot.tolist(), cmd_i.tolist(), cmd_x.tolist()
        for k, (s, p) in enumerate(zip(states, self.actuators, strict=True)):
            r = derivatives(s, ActuatorInputs(il[k], xl[k], Ll[k], Ldl[k]), p)
            j = self.i_act + 4 * k
            ydot[j : j + 4] = (r.dp1, r.dp2, r.dxs, r.dvs)
            F[k] = force(s, Ll[k], Ldl[k], p)
        wrench = None
        if self.contact is not None:
            env = environment_wrench(self.contact, self.push, self._inside(t, piece), pose, twist)
            wrench = env.wrench
            out.update(f_ext=env.wrench, normal_force=np.array(env.contact.normal_force))
        ydot[:12] = self.rigid.ode_rhs(y[:12], F, wrench)
        out.update(ydot=ydot, F=F, F_meas=F_meas, states=states)
        return out

    def rhs(self, t: float, y: np.ndarray, piece: Piece | None = None) -> np.ndarray:
        """dy/dt."""
        return self.evaluate(t, y, piece)["ydot"]

    # ------------------------------------------------------------------ integration
    def simulate(
        self,
        stop_time: float | None = None,
        start_time: float | None = None,
        rtol: float = 1e-9,
        interval: float | None = None,
        method: str = "Radau",
    ) -> MonolithicResult:
        """Integrate from the initial state; sample the result every `interval` (default: the
        archive's step) on t0 + k * interval, including both ends."""
        t0 = self.spec.start_time if start_time is None else float(start_time)
        t1 = self.spec.stop_time if stop_time is None else float(stop_time)
        if t1 is None or not t1 > t0:
            raise ValueError(f"monolithic model: need a stop time after the start time {t0}, got {t1}")
        y = self.initial_state()
        if self.gravity_ff and self.reference.options.t_ff_end == self.reference.options.t_ff_start:
            sample = self.evaluate(t0, y)  # the one sample: the measured wrench of the initial state
            self.w_ff_point = jacobian_H(self.controller_geometry, y[:6]) @ sample["F_meas"]
        atol = self.atol(rtol)
        segments: list[tuple[Piece, object]] = []
        wall0 = _time.perf_counter()
        self.n_rhs = 0
        n_steps = 0
        for piece in self.pieces(t0, t1):
            sol = solve_ivp(
                self.rhs,
                (piece.t0, piece.t1),
                y,
                method=method,
                rtol=rtol,
                atol=atol,
                dense_output=True,
                args=(piece,),
            )
            if not sol.success:
                raise RuntimeError(
                    f"monolithic model: {method} failed on [{piece.t0}, {piece.t1}]: {sol.message}"
                )
            segments.append((piece, sol.sol))
            n_steps += len(sol.t) - 1
            y = sol.y[:, -1]
        wall = _time.perf_counter() - wall0
        dt = interval if interval is not None else (self.spec.step_size or (t1 - t0) / 1000)
        n = int(round((t1 - t0) / dt))
        grid = t0 + dt * np.arange(n + 1)
        grid[-1] = min(grid[-1], t1)
        return MonolithicResult(self, segments, grid, wall, n_steps, self.n_rhs)


@dataclass
class MonolithicResult:
    """The solution: dense output over [t0, t1] and the main signals sampled on `time`."""

    model: MonolithicModel
    segments: list[tuple[Piece, object]]
    time: np.ndarray
    wall_time: float
    n_steps: int
    n_rhs: int
    _signals: dict[str, np.ndarray] | None = field(default=None, repr=False)

    # ---------------------------------------------------------------- dense output
    def state(self, t: float | Sequence[float] | np.ndarray) -> np.ndarray:
        """y at time(s) t: (n_states,) for a scalar, (len(t), n_states) for an array."""
        scalar = np.ndim(t) == 0
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        ends = np.array([p.t1 for p, _ in self.segments])
        idx = np.minimum(np.searchsorted(ends, ts, side="left"), len(self.segments) - 1)
        out = np.empty((len(ts), self.model.n_states))
        for j in np.unique(idx):
            sel = idx == j
            out[sel] = self.segments[j][1](ts[sel]).T
        return out[0] if scalar else out

    def piece_at(self, t: float) -> Piece:
        """The piece with t0 <= t < t1 (the last one for its end): at a breakpoint the new law holds,
        as in the co-simulation (the setpoint steps at t_start)."""
        for p, _ in self.segments:
            if t < p.t1:
                return p
        return self.segments[-1][0]

    def pose_at(self, t: float | np.ndarray) -> np.ndarray:
        """Pose [x..gamma] at time(s) t."""
        s = self.state(t)
        return s[..., :6]

    # ---------------------------------------------------------------- sampled signals
    @property
    def signals(self) -> dict[str, np.ndarray]:
        """Arrays on `time`: pose, twist (n, 6), L, Ldot, F, F_meas, p1, p2, xs, Q1, Q2 (n, 6),
        pose_d, twist_d, and the controller's outputs (rate: i, L_d, Ldot_d; force: xs_cmd, F_des,
        w_ff, cond_H)."""
        if self._signals is None:
            Y = self.state(self.time)
            rows = []
            for t, y in zip(self.time.tolist(), Y, strict=True):
                sig = self.model.evaluate(t, y, self.piece_at(t))
                sts = sig.pop("states")
                q = [flows(s, p) for s, p in zip(sts, self.model.actuators, strict=True)]
                sig.update(
                    pose=y[:6],
                    twist=y[6:12],
                    p1=np.array([s.p1 for s in sts]),
                    p2=np.array([s.p2 for s in sts]),
                    xs=np.array([s.xs for s in sts]),
                    Q1=np.array([a for a, _ in q]),
                    Q2=np.array([b for _, b in q]),
                )
                sig.pop("ydot")
                rows.append(sig)
            self._signals = {k: np.array([r[k] for r in rows]) for k in rows[0]}
        return self._signals

    @property
    def pose(self) -> np.ndarray:
        return self.signals["pose"]

    @property
    def forces(self) -> np.ndarray:
        """Actuator (limb) forces F (n, 6), N."""
        return self.signals["F"]

    @property
    def pressures(self) -> tuple[np.ndarray, np.ndarray]:
        """(p1, p2), each (n, 6), Pa."""
        return self.signals["p1"], self.signals["p2"]

    def columns(self) -> dict[str, np.ndarray]:
        """The signals under the column names of `harness run` (`time`, `platform.z`, ...)."""
        spec, s = self.model.spec, self.signals
        cols: dict[str, np.ndarray] = {"time": self.time}
        desired = np.hstack([s["pose_d"], s["twist_d"]])
        for j, name in enumerate(DESIRED):
            cols[column(spec.setpoint, name)] = desired[:, j]
        c = spec.controller
        self.model.reference.columns(c, s, cols)
        for k, a in enumerate(spec.actuators):
            for var in ACTUATOR_OUTPUTS:
                cols[column(a, var)] = s[var][:, k]
        p = spec.platform
        for j, a in enumerate(POSE):
            cols[column(p, a)] = s["pose"][:, j]
        for j, a in enumerate(TWIST):
            cols[column(p, a)] = s["twist"][:, j]
        for var in PLATFORM_LIMB_OUTPUTS:
            for k in range(N_LIMBS):
                cols[column(p, limb(var, k + 1))] = s[var][:, k]
        hold = self.model.holding_forces()
        for k in range(N_LIMBS):
            cols[column(p, limb(HOLDING_FORCE, k + 1))] = np.full(len(self.time), hold[k])
        if spec.environment is not None:
            for j, name in enumerate(ENVIRONMENT_WRENCH):
                cols[column(spec.environment, name)] = s["f_ext"][:, j]
            cols[column(spec.environment, NORMAL_FORCE)] = s["normal_force"]
        return cols

    def write_csv(self, path: Path | str) -> Path:
        """Write `columns()` as a CSV in the format of `harness run` (header, repr of the doubles)."""
        return write_columns(path, self.columns())


def monolithic(
    archive: Path | str,
    sets: Sequence[str] = (),
    stop_time: float | None = None,
    rtol: float = 1e-9,
    interval: float | None = None,
) -> MonolithicResult:
    """Read `archive` (with `--set`-style overrides) and integrate it monolithically."""
    return MonolithicModel(read_system(archive, sets)).simulate(stop_time, rtol=rtol, interval=interval)


def max_deviation(
    reference: MonolithicResult, time: np.ndarray, values: np.ndarray, column: int
) -> float:
    """max_t |values(t) - reference state[column](t)| over the given samples."""
    ref = reference.state(np.asarray(time, dtype=float))[:, column]
    return float(np.max(np.abs(np.asarray(values, dtype=float) - ref)))


__all__ = [
    "STATE_SCALES",
    "MonolithicModel",
    "MonolithicResult",
    "Piece",
    "max_deviation",
    "monolithic",
]
