"""The control schemes of the paper's system as values: each knows its controller model, its valves,
what it feeds back and what it commands, and so its connections.

A scheme parses from and prints as its name (`Scheme("rate")`, `str(Scheme.FORCE) == "force"`, and
it compares and hashes as that string), so the names users see (CLI values, CSV columns, archive
names) stay the contract. It lives in `fmus/common` because the FMUs' design code, the scenario
generator, the studies and the host all read it, and `fmus` imports neither `studies` nor `harness`.
The control laws themselves stay with their owners (the controller FMUs, the linear analysis, the
monolithic reference); they look their law up by scheme instead of comparing names.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from fmus.common import vocabulary as vocab
from fmus.common.vocabulary import Connection, FmuModel, limb


@dataclass(frozen=True)
class SchemeTraits:
    """What distinguishes one scheme's wiring and models."""

    controller: FmuModel
    valve_type: int  # the actuators' `valve_type` (fmus.hydraulics.valves: 1 servovalve, 2 proportional)
    valve_order: int  # the valve's dynamic states per limb (servovalve: spool position and velocity)
    actuator_feedback: tuple[str, ...]  # actuator outputs read by the controller as `<name>[k]`
    limb_feedback: tuple[str, ...]  # platform per-limb outputs read by the controller
    command: tuple[str, str]  # (controller output `<name>[k]`, actuator input) per limb
    pose_feedback: bool  # the controller reads the platform's pose and twist


class Scheme(StrEnum):
    """A control scheme; its value is the name users see."""

    RATE = "rate"
    FORCE = "force"

    @classmethod
    def parse(cls, text: str | Scheme) -> Scheme:
        """The scheme named `text` (ValueError naming the choices otherwise)."""
        try:
            return cls(text)
        except ValueError:
            raise ValueError(f"unknown scheme {text!r} (expected one of {[s.value for s in cls]})") from None

    @classmethod
    def of_controller(cls, model_name: str) -> Scheme:
        """The scheme whose controller is the model `model_name` (ValueError otherwise)."""
        for scheme in cls:
            if scheme.controller.name == model_name:
                return scheme
        raise ValueError(f"no scheme has the controller model {model_name!r}")

    @property
    def traits(self) -> SchemeTraits:
        return _TRAITS[self]

    @property
    def controller(self) -> FmuModel:
        """The controller FMU of the scheme."""
        return self.traits.controller

    @property
    def valve_type(self) -> int:
        return self.traits.valve_type

    @property
    def valve_order(self) -> int:
        return self.traits.valve_order

    def connections(
        self,
        *,
        setpoint: str = vocab.SETPOINT,
        controller: str = vocab.CONTROLLER,
        platform: str = vocab.PLATFORM,
        actuators: tuple[str, ...] = vocab.ACTUATORS,
        with_equilibrium_start: bool = True,
    ) -> list[Connection]:
        """Every connection of the paper's system under this scheme, in the order the generator writes
        them."""
        if len(actuators) != vocab.N_LIMBS:
            raise ValueError(f"expected {vocab.N_LIMBS} actuators, got {len(actuators)}")
        t = self.traits
        out, into = t.command
        conns = [Connection(setpoint, s, controller, s) for s in vocab.DESIRED]
        hold = {c.dst: c for c in vocab.equilibrium_start(platform, actuators)}
        for k, act in enumerate(actuators, start=1):
            conns += [
                Connection(platform, limb(vocab.LIMB_LENGTH, k), act, vocab.LIMB_LENGTH),
                Connection(platform, limb(vocab.LIMB_RATE, k), act, vocab.LIMB_RATE),
                Connection(act, vocab.LIMB_FORCE, platform, limb(vocab.LIMB_FORCE, k)),
            ]
            if with_equilibrium_start:
                conns.append(hold[act])
            conns += [Connection(act, s, controller, limb(s, k)) for s in t.actuator_feedback]
            conns += [Connection(platform, limb(s, k), controller, limb(s, k)) for s in t.limb_feedback]
            conns.append(Connection(controller, limb(out, k), act, into))
        if t.pose_feedback:
            conns += [Connection(platform, s, controller, s) for s in vocab.STATE]
        return conns


_TRAITS = {
    Scheme.RATE: SchemeTraits(
        controller=vocab.RATE_CONTROLLER, valve_type=1, valve_order=2, actuator_feedback=(),
        limb_feedback=vocab.PLATFORM_LIMB_OUTPUTS, command=(vocab.VALVE_CURRENT, vocab.VALVE_CURRENT),
        pose_feedback=False),
    Scheme.FORCE: SchemeTraits(
        controller=vocab.FORCE_CONTROLLER, valve_type=2, valve_order=1,
        actuator_feedback=(vocab.MEASURED_FORCE,), limb_feedback=vocab.PLATFORM_LIMB_OUTPUTS,
        command=(vocab.SPOOL_COMMAND, vocab.SPOOL_POSITION_COMMAND), pose_feedback=True),
}

#: every scheme, in the order the studies report them
SCHEMES: tuple[Scheme, ...] = tuple(Scheme)


def scheme_connections(scheme: str | Scheme, **names) -> list[Connection]:
    """The connections of `scheme` (a Scheme or its name); keyword arguments as `Scheme.connections`."""
    return Scheme.parse(scheme).connections(**names)
