"""Every scenario the project ships, one record each.

The SSP generator (ssp/generate.py) writes `ssp/<name>.ssd` from the record, `harness build` packs
`build/ssp/<name>.ssp` for each, the README's scenario table is rendered from them
(`python -m buildtools.readme_tables`) and the tests iterate over them. Adding a scenario is adding
a record here (and, if it needs new parameter values, its .ssv files in the generator).

A record names the parameter file of each component role: `setpoint`, `controller`, `actuator`
(one file for all six), `platform` and each extra component (`environment`, `force_command`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

from fmus.common import vocabulary as vocab
from fmus.common.schemes import Scheme
from fmus.hydraulics.valves import PROPORTIONAL, SERVO

#: the roles of the paper's system, in the order the generator writes the components
ACTUATOR_ROLE = "actuator"
BASE_ROLES = (vocab.SETPOINT, vocab.CONTROLLER, ACTUATOR_ROLE, vocab.PLATFORM)
#: the components a scenario may add to the paper's system, in the order the generator writes them
EXTRA_COMPONENTS = (vocab.ENVIRONMENT, vocab.FORCE_COMMAND)
#: README wording of the actuators' valves, by the actuators' `valve_type`
VALVES = {SERVO: "two-stage servovalves (current)", PROPORTIONAL: "proportional valves (spool command)"}


@dataclass(frozen=True)
class Scenario:
    """One scenario: its system (scheme, valves, extra components, parameter files) and experiment."""

    name: str  # the archive's name: build/ssp/<name>.ssp
    scheme: Scheme
    valves: int  # the actuators' valve_type (fmus.hydraulics.valves)
    files: Mapping[str, str]  # component role -> .ssv file in ssp/
    stop: float  # s: the DefaultExperiment's stop time
    step: float  # s: the default (osp:FixedStepAlgorithm) base step
    controller: str  # what the controller does, as the README table says it
    extras: tuple[str, ...] = ()  # components added to the paper's system (EXTRA_COMPONENTS)
    note: str = field(default="", compare=False)  # why the step / stop time (for the reader)

    def __post_init__(self) -> None:
        object.__setattr__(self, "files", MappingProxyType(dict(self.files)))
        unknown = set(self.extras) - set(EXTRA_COMPONENTS)
        if unknown:
            raise ValueError(f"scenario {self.name}: unknown extra components {sorted(unknown)}")
        roles = set(BASE_ROLES) | set(self.extras)
        if set(self.files) != roles:
            raise ValueError(f"scenario {self.name}: parameter files for {sorted(self.files)}, "
                             f"expected one for each of {sorted(roles)}")
        if self.valves != self.scheme.valve_type:
            raise ValueError(f"scenario {self.name}: the {self.scheme} scheme drives valve type "
                             f"{self.scheme.valve_type}, not {self.valves}")

    @property
    def components(self) -> tuple[str, ...]:
        """Every component name, in the order the generator writes them."""
        return (vocab.SETPOINT, vocab.CONTROLLER, *vocab.ACTUATORS, vocab.PLATFORM, *self.extras)

    def file_of(self, component: str) -> str:
        """The .ssv bound to `component` (the six actuators share one)."""
        return self.files[ACTUATOR_ROLE if component in vocab.ACTUATORS else component]


def _paper(base: Scenario, stop: float, step: float) -> Scenario:
    """The calibrated twin of a reference scenario: its paper_* controller, actuator and platform files."""
    files = {role: f if role == vocab.SETPOINT else f"paper_{f}" for role, f in base.files.items()}
    return replace(base, name=f"paper_{base.name}", files=files, stop=stop, step=step,
                   controller=f"{base.controller}, with the parameter set calibrated on both of the "
                              "paper's figures (the joint set) and the gains of the paper's rule "
                              "(see Results)")


def _files(controller: str, actuator: str, setpoint: str = "setpoint_paper_move.ssv",
           platform: str = "platform.ssv", **extras: str) -> dict[str, str]:
    return {vocab.SETPOINT: setpoint, vocab.CONTROLLER: controller, ACTUATOR_ROLE: actuator,
            vocab.PLATFORM: platform, **extras}


_RATE_FILES = _files("rate_controller.ssv", "actuator_servovalve.ssv")
_FORCE_FILES = _files("force_controller.ssv", "actuator_proportional.ssv")

# The paper's move: z 1.400 -> 1.402 m at t = 0.1 s. Base steps: the largest (of 1e-4, 2e-4, 5e-4,
# 1e-3, 2e-3 s) that keep the co-simulated z within 1 % of the move (20 um) of the monolithic
# reference at all times for both master algorithms with the default coupling (`python -m
# studies.accuracy`, README Accuracy).
STEP_RATE = Scenario("step_rate", Scheme.RATE, SERVO, _RATE_FILES, 2.5, 1e-3, "RateController (eq. 9)",
                     note="Jacobi diverges at 2e-3 s")
STEP_FORCE = Scenario("step_force", Scheme.FORCE, PROPORTIONAL, _FORCE_FILES, 0.4, 5e-4,
                      "ForceController (eqs. 10-11)", note="1e-3 s is far beyond 20 um")
STEP_FORCE_FF = Scenario("step_force_ff", Scheme.FORCE, PROPORTIONAL,
                         {**_FORCE_FILES, vocab.CONTROLLER: "force_controller_ff.ssv"}, 0.4, 5e-4,
                         "ForceController with gravity feed-forward")

# The calibrated sets (studies/paper_set.py): stop times that show the settled response, and the
# smaller steps their higher gains need.
PAPER_STEP_RATE = _paper(STEP_RATE, 0.6, 5e-4)
PAPER_STEP_FORCE = _paper(STEP_FORCE, 0.4, 2e-4)
PAPER_STEP_FORCE_FF = _paper(STEP_FORCE_FF, 0.4, 2e-4)

# Force control: the paper's system plus an environment (and, for the force scheme, a force command).
_CONTACT_ENV = {vocab.ENVIRONMENT: "environment_contact.ssv"}
_PUSH_ENV = {vocab.ENVIRONMENT: "environment_push.ssv"}
CONTACT_FORCE = Scenario(
    "contact_force", Scheme.FORCE, PROPORTIONAL,
    _files("force_controller_contact.ssv", "actuator_proportional.ssv", "setpoint_hold.ssv", **_CONTACT_ENV,
           **{vocab.FORCE_COMMAND: "force_command_contact.ssv"}),
    0.7, 1e-4, "ForceController, z in force mode: approach, press 2 kN (ramped), release",
    (vocab.ENVIRONMENT, vocab.FORCE_COMMAND), note="Gauss-Seidel beyond 20 um at 2e-4 s")
CONTACT_RATE = Scenario(
    "contact_rate", Scheme.RATE, SERVO,
    _files("rate_controller.ssv", "actuator_servovalve.ssv", "setpoint_contact_rate.ssv", **_CONTACT_ENV),
    1.5, 1e-3, "RateController told to go to the surface + 2 kN / k", (vocab.ENVIRONMENT,))
REDUCED_GRAVITY = Scenario(
    "reduced_gravity", Scheme.FORCE, PROPORTIONAL,
    _files("force_controller_free.ssv", "actuator_proportional.ssv", "setpoint_hold.ssv", **_PUSH_ENV,
           **{vocab.FORCE_COMMAND: "force_command_gravity.ssv"}),
    0.5, 1e-4, "ForceController, x, y, z in force mode (zero g), 300 N push",
    (vocab.ENVIRONMENT, vocab.FORCE_COMMAND),
    note="free floating, not comparable with the monolithic reference: contact_force's step")
REDUCED_GRAVITY_RATE = Scenario(
    "reduced_gravity_rate", Scheme.RATE, SERVO,
    _files("rate_controller.ssv", "actuator_servovalve.ssv", "setpoint_hold.ssv", **_PUSH_ENV),
    0.5, 1e-3, "RateController holding, the same push", (vocab.ENVIRONMENT,))

#: every scenario, in the order the build packs and the README lists them
SCENARIOS: tuple[Scenario, ...] = (
    STEP_RATE, STEP_FORCE, STEP_FORCE_FF, PAPER_STEP_RATE, PAPER_STEP_FORCE, PAPER_STEP_FORCE_FF,
    CONTACT_FORCE, CONTACT_RATE, REDUCED_GRAVITY, REDUCED_GRAVITY_RATE,
)
#: the scenarios by name
BY_NAME: Mapping[str, Scenario] = MappingProxyType({s.name: s for s in SCENARIOS})
#: the scenario names (the archives `harness build` writes)
NAMES: tuple[str, ...] = tuple(BY_NAME)


def scenario_named(name: str) -> Scenario:
    """The record of scenario `name` (KeyError naming the known ones otherwise)."""
    try:
        return BY_NAME[name]
    except KeyError:
        raise KeyError(f"unknown scenario {name!r} (known: {', '.join(NAMES)})") from None


def markdown_table(scenarios: tuple[Scenario, ...] = SCENARIOS) -> str:
    """The README's scenario table."""
    rows = ["| scenario | controller | valves | added components | stop | default step |",
            "|---|---|---|---|---|---|"]
    for s in scenarios:
        extras = ", ".join(f"`{c}`" for c in s.extras) or "-"
        rows.append(f"| `{s.name}` | {s.controller} | {VALVES[s.valves]} | {extras} | {_seconds(s.stop)} "
                    f"| {_seconds(s.step)} |")
    return "\n".join(rows) + "\n"


def _seconds(value: float) -> str:
    """`2.5 s`, `5e-4 s`."""
    if value >= 0.01:
        return f"{value:g} s"
    mantissa, exponent = f"{value:e}".split("e")
    return f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)} s"
