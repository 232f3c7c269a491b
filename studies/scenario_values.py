"""A scenario archive as the monolithic model needs it: who is who, and every parameter value.

The values come from the archive itself, exactly as `harness run` would apply them: every
component starts from its FMU's declared start values (modelDescription.xml, read by
`harness.run.prepare`), overridden by the bound SSV values and then by `--set`-style overrides
(`component.parameter=value`, parsed by the harness's own parser). Nothing is taken from a second
copy of the parameters.

The wiring must be the standard one of ssp/generate.py (rate or force scheme); anything else is
refused with `WiringError` listing the missing and the unexpected connections.
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from fmus.common import vocabulary as vocab
from fmus.common.schemes import Scheme
from fmus.common.vocabulary import HOLDING_FORCE, INITIAL_FORCE
from harness.errors import ProblemsError
from harness.run import RunOptions, prepare
from harness.validate import coerce

#: model name of each role
SETPOINT_MODEL = vocab.SETPOINT_MODEL.name
PLATFORM_MODEL = vocab.PLATFORM_DYNAMICS.name
ACTUATOR_MODEL = vocab.HYDRAULIC_ACTUATOR.name
RATE_MODEL = vocab.RATE_CONTROLLER.name
FORCE_MODEL = vocab.FORCE_CONTROLLER.name
ENVIRONMENT_MODEL = vocab.ENVIRONMENT_MODEL.name
WRENCH_SETPOINT_MODEL = vocab.WRENCH_SETPOINT.name
N_LIMBS = vocab.N_LIMBS

Conn = tuple[str, str, str, str]  # (src, src_var, dst, dst_var)


class WiringError(ValueError):
    """The archive is not the standard system of ssp/generate.py (components or connections)."""


@dataclass(frozen=True)
class SystemSpec:
    """A scenario reduced to what the monolithic model needs.

    `values[component]` holds every parameter and input of that component (start values overridden
    by the bindings and the overrides); `actuators[k]` is the component of limb k + 1;
    `f_init_connected[k]` tells whether limb k + 1's `F_init` is fed by `platform.F_hold[k + 1]`.
    """

    name: str
    scheme: Scheme
    setpoint: str
    controller: str
    platform: str
    actuators: tuple[str, ...]
    values: dict[str, dict[str, object]]
    f_init_connected: tuple[bool, ...]
    start_time: float
    stop_time: float | None
    step_size: float | None
    environment: str | None = None  # the Environment component (force-control scenarios)
    force_command: str | None = None  # the WrenchSetpoint component

    def component_values(self, component: str) -> dict[str, object]:
        return self.values[component]


def standard_connections(
    scheme: Scheme | str, setpoint: str, controller: str, platform: str, actuators: Sequence[str]
) -> tuple[set[Conn], set[Conn]]:
    """(required, optional) connections of the standard wiring (ssp/generate.py `scenario`).

    Optional: `platform.F_hold[k] -> actuator_k.F_init` (the equilibrium start of init_mode 2).
    """
    actuators = tuple(actuators)
    required = set(Scheme.parse(scheme).connections(setpoint=setpoint, controller=controller,
                                                    platform=platform, actuators=actuators,
                                                    with_equilibrium_start=False))
    return required, set(vocab.equilibrium_start(platform, actuators))


def _one(by_model: dict[str, list[str]], model: str, label: str) -> str:
    found = by_model.get(model, [])
    if len(found) != 1:
        raise WiringError(f"{label}: expected exactly one {model} component, found {len(found)} {found}")
    return found[0]


def _show(conns: set[Conn], limit: int = 6) -> str:
    items = sorted(f"{a}.{b} -> {c}.{d}" for a, b, c, d in conns)
    more = f" ... ({len(items) - limit} more)" if len(items) > limit else ""
    return ", ".join(items[:limit]) + more


def identify(
    label: str, models: dict[str, str], connections: Sequence[Conn]
) -> tuple[Scheme, str, str, str, tuple[str, ...]]:
    """(scheme, setpoint, controller, platform, actuators in limb order) of a system, or WiringError.

    `models`: component name -> model name. The scheme follows from the controller present; the
    limb of an actuator from the connection `platform.L[k] -> actuator.L`; then the connections
    must be exactly the standard ones (plus the optional F_hold -> F_init links).
    """
    by_model: dict[str, list[str]] = {}
    for comp, model in models.items():
        by_model.setdefault(model, []).append(comp)
    known = {SETPOINT_MODEL, PLATFORM_MODEL, ACTUATOR_MODEL, RATE_MODEL, FORCE_MODEL, ENVIRONMENT_MODEL,
             WRENCH_SETPOINT_MODEL}
    unknown = sorted(c for c, m in models.items() if m not in known)
    if unknown:
        raise WiringError(
            f"{label}: components of unknown models {unknown} (not a Stewart platform scenario)"
        )
    rate, force = by_model.get(RATE_MODEL, []), by_model.get(FORCE_MODEL, [])
    if len(rate) + len(force) != 1:
        raise WiringError(
            f"{label}: expected one controller (RateController or ForceController), found {rate + force}"
        )
    controller = (rate + force)[0]
    scheme = Scheme.of_controller(models[controller])
    setpoint = _one(by_model, SETPOINT_MODEL, label)
    platform = _one(by_model, PLATFORM_MODEL, label)
    acts = by_model.get(ACTUATOR_MODEL, [])
    if len(acts) != N_LIMBS:
        raise WiringError(f"{label}: expected {N_LIMBS} HydraulicActuator components, found {len(acts)}")
    limb_of: dict[str, int] = {}
    for src, sv, dst, dv in connections:
        if src == platform and dst in acts and dv == "L" and sv.startswith("L["):
            try:
                k = int(sv[2:-1])
            except ValueError:
                continue
            if dst in limb_of and limb_of[dst] != k:
                raise WiringError(f"{label}: actuator {dst} is fed by two limb lengths")
            limb_of[dst] = k
    by_limb = {k: a for a, k in limb_of.items()}
    missing_limbs = [k for k in vocab.LIMBS if k not in by_limb]
    if missing_limbs or len(by_limb) != N_LIMBS:
        raise WiringError(
            f"{label}: cannot tell which actuator drives limbs {missing_limbs} "
            f"(expected platform.L[k] -> actuator.L for k = 1..6)"
        )
    actuators = tuple(by_limb[k] for k in vocab.LIMBS)
    required, optional = standard_connections(scheme, setpoint, controller, platform, actuators)
    required |= extra_connections(by_model, label, platform, controller)
    actual = set(connections)
    missing = required - actual
    extra = actual - required - optional
    if missing or extra:
        parts = [f"{label}: not the standard {scheme}-scheme wiring of ssp/generate.py"]
        if missing:
            parts.append(f"missing {len(missing)}: {_show(missing)}")
        if extra:
            parts.append(f"unexpected {len(extra)}: {_show(extra)}")
        raise WiringError("; ".join(parts))
    return scheme, setpoint, controller, platform, actuators


def extra_connections(
    by_model: dict[str, list[str]], label: str, platform: str, controller: str
) -> set[Conn]:
    """The required connections of an Environment (pose and twist in, wrench out to the platform) and
    of a WrenchSetpoint (the controller's desired wrench), when the system has them (at most one each)."""
    required: set[Conn] = set()
    if by_model.get(ENVIRONMENT_MODEL):
        required |= set(vocab.environment_connections(platform, _one(by_model, ENVIRONMENT_MODEL, label)))
    if by_model.get(WRENCH_SETPOINT_MODEL):
        command = _one(by_model, WRENCH_SETPOINT_MODEL, label)
        required |= set(vocab.force_command_connections(command, controller))
    return required


def read_system(path: Path | str, sets: Sequence[str] = ()) -> SystemSpec:
    """Read an archive (.ssp or folder) into a `SystemSpec` (harness's reader, checks and --set parser).

    Raises harness.errors.ProblemsError if `harness run` would refuse the archive or an override,
    WiringError if it is not the standard system.
    """
    path = Path(path)
    with tempfile.TemporaryDirectory(prefix="studies_") as tmp:
        prep = prepare(path, Path(tmp), RunOptions(sets=tuple(sets), progress=False))
        if prep.problems:
            raise ProblemsError(prep.problems)
        scenario = prep.scenario
        models = {}
        values: dict[str, dict[str, object]] = {}
        for comp in scenario.components.values():
            model = prep.loaded.models[comp.source]
            models[comp.name] = model.model_name
            vals: dict[str, object] = {}
            for info in model.variables.values():
                if info.causality in ("parameter", "input") and info.start is not None:
                    vals[info.name] = coerce(info.start, info)
            for name, value in prep.parameters.get(comp.name, []):
                vals[name] = value
            values[comp.name] = vals
        conns = [(c.src, c.src_var, c.dst, c.dst_var) for c in prep.connections]
        scheme, setpoint, controller, platform, actuators = identify(str(path), models, conns)
        role = {m: c for c, m in models.items() if m in (ENVIRONMENT_MODEL, WRENCH_SETPOINT_MODEL)}
        linked = set(conns)
        f_init = tuple(
            vocab.Connection(platform, vocab.limb(HOLDING_FORCE, k), a, INITIAL_FORCE) in linked
            for k, a in enumerate(actuators, start=1)
        )
        return SystemSpec(
            scenario.name,
            scheme,
            setpoint,
            controller,
            platform,
            actuators,
            values,
            f_init,
            prep.start,
            prep.stop,
            prep.step,
            role.get(ENVIRONMENT_MODEL),
            role.get(WRENCH_SETPOINT_MODEL),
        )
