"""The parameters the paper leaves open, their plausible ranges, and the set calibrated on its rate figure.

The paper (Nanua) gives no hydraulic, valve or mass numbers; it says only that the valves are Moog
Type 30 flow-control servovalves (ref. [8]) and that the cylinder damping c "was adjusted to obtain a
response that closely approximated the response from the actual mechanism". `OPEN` lists every
number that moves its two figures (the rate scheme's 0.122 s, the force scheme's 0.058 s) with a
range and the reasoning; `apply` maps a point of that space onto the reference set
(fmus/common/parameters.py), `fmu_sets` onto the scenario archives' parameters. `SETS` are the
points `python -m studies.calibration` chose (paper_set.json; see its docstring and the README):
`JOINT`, calibrated on both figures, is the set the `paper_*` scenarios carry (ssp/generate.py);
`RATE_ONLY`, calibrated on the rate figure alone, stays as documented `--set` values
(`sets_between`).

Pure: imports fmus only (ssp/generate.py imports this module).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path

from fmus.common.parameters import REFERENCE, PlatformParameters
from fmus.common.vocabulary import PLATFORM, actuator
from fmus.controllers.force_controller.force_control import ForceGains
from fmus.controllers.rate_controller.rate_control import RateGains

#: Valve pressure drop at which a servovalve's flow is rated (Moog: 1000 psi = 70 bar across the
#: valve, 35 bar per metering land).
RATED_DROP = 7.0e6  # Pa
ROD_RATIO = 36.0 / 63.0  # rod / bore diameter of the reference cylinder (kept for every bore)
LPM = 1e-3 / 60.0  # m^3/s per l/min


def rated_flow(p: PlatformParameters) -> float:
    """Flow through one land (m^3/s) at full opening and half the rated valve drop."""
    return p.valve.flow_gain * p.valve.max_opening * math.sqrt(0.5 * RATED_DROP)


def _cyl(p: PlatformParameters, **kw: float) -> PlatformParameters:
    return replace(p, cylinder=replace(p.cylinder, **kw))


def _bore(p: PlatformParameters, d: float) -> PlatformParameters:
    a2 = math.pi * d**2 / 4
    return _cyl(p, area_cap=a2, area_rod_side=a2 * (1 - ROD_RATIO**2))


def _mass(p: PlatformParameters, m: float) -> PlatformParameters:
    s = m / p.top.mass  # the same radii of gyration: inertias scale with the mass
    top = replace(p.top, mass=m, Jxx=p.top.Jxx * s, Jyy=p.top.Jyy * s, Jzz=p.top.Jzz * s)
    return replace(p, top=top)


def _flow(p: PlatformParameters, q_lpm: float) -> PlatformParameters:
    ks = q_lpm * LPM / (p.valve.max_opening * math.sqrt(0.5 * RATED_DROP))
    return replace(p, valve=replace(p.valve, flow_gain=ks))


@dataclass(frozen=True)
class OpenParameter:
    """One number the paper does not give: its range (SI unless the unit says otherwise) and why."""

    name: str
    unit: str
    low: float
    high: float
    log: bool  # sample on a log scale
    source: str
    apply: Callable[[PlatformParameters, float], PlatformParameters]
    read: Callable[[PlatformParameters], float]


OPEN: tuple[OpenParameter, ...] = (
    OpenParameter(
        "c", "N.s/m", 2.0e3, 4.0e4, True,
        "viscous damping of the prismatic joint, which the paper fitted to its rig: 0.3 .. 6.4 kN at the "
        "reference cylinder's full-flow speed 0.16 m/s, i.e. 0.5 .. 10 % of its 65 kN stall force (seal "
        "and guide friction of servo cylinders: a few %; the paper's c lumps every loss it fitted)",
        lambda p, v: _cyl(p, damping=v), lambda p: p.cylinder.damping),
    OpenParameter(
        "top_mass", "kg", 100.0, 400.0, True,
        "top member with its payload (inertias scaled with it): a 1.1 m frame of aluminium (~100 kg) to "
        "steel with a payload plate (~400 kg)",
        _mass, lambda p: p.top.mass),
    OpenParameter(
        "beta", "Pa", 0.7e9, 1.6e9, False,
        "effective bulk modulus: mineral oil 1.4 .. 1.8 GPa, lowered by hoses and ~1 % entrained air to "
        "0.7 .. 1.2 GPa (Merritt 1967, sec. 2.6)",
        lambda p, v: _cyl(p, bulk_modulus=v), lambda p: p.cylinder.bulk_modulus),
    OpenParameter(
        "dead_volume", "m3", 2.0e-5, 3.0e-4, True,
        "per chamber: a valve on a manifold at the cylinder (20 cm^3) .. hoses of 1-2 m to a remote "
        "valve (300 cm^3)",
        lambda p, v: _cyl(p, dead_volume_cap=v, dead_volume_rod=v), lambda p: p.cylinder.dead_volume_cap),
    OpenParameter(
        "K1", "m3/(s.Pa)", 1.0e-15, 2.0e-13, True,
        "laminar cross-piston leakage: practically none (0.0006 l/min at 10 MPa) .. a worn seal "
        "(0.12 l/min at 10 MPa)",
        lambda p, v: _cyl(p, leakage=v), lambda p: p.cylinder.leakage),
    OpenParameter(
        "bore", "m", 0.05, 0.08, False,
        "cylinder bore (rod 0.57 of it): ISO 3320 bores 50 .. 80 mm for a platform of this size",
        _bore, lambda p: math.sqrt(4 * p.cylinder.area_cap / math.pi)),
    OpenParameter(
        "f_servo", "Hz", 80.0, 250.0, False,
        "servovalve natural frequency (second-order model, zeta 0.7): Type 30 sizes have their -90 deg "
        "point at ~100 Hz (Series 35) .. 200+ Hz (Series 30/31)",
        lambda p, v: replace(p, servo_valve=replace(p.servo_valve, natural_frequency=2 * math.pi * v)),
        lambda p: p.servo_valve.natural_frequency / (2 * math.pi)),
    OpenParameter(
        "ps", "Pa", 7.0e6, 21.0e6, False,
        "supply pressure: 70 bar .. 210 bar (3000 psi, the Type 30 catalogue's rating pressure)",
        lambda p, v: _cyl(p, supply_pressure=v), lambda p: p.cylinder.supply_pressure),
    OpenParameter(
        "q_rated", "l/min", 5.0, 45.0, True,
        "valve rated flow at 70 bar valve drop (both valves: the paper keeps the same maximum opening): "
        "Type 30 catalogue, Series 30 .. 34 (max rated flow 12 .. 73 l/min at 210 bar)",
        _flow, lambda p: rated_flow(p) / LPM),
    OpenParameter(
        "tau_prop", "s", 1.0e-3, 5.0e-3, True,
        "proportional valve time constant (direct operated, spool position loop): 30 .. 150 Hz",
        lambda p, v: replace(p, proportional_valve=replace(p.proportional_valve, time_constant=v)),
        lambda p: p.proportional_valve.time_constant),
)
BY_NAME = {o.name: o for o in OPEN}


def apply(values: Mapping[str, float], base: PlatformParameters = REFERENCE) -> PlatformParameters:
    """The reference set with the named open parameters replaced (unknown names: KeyError)."""
    p = base
    for name, value in values.items():
        p = BY_NAME[name].apply(p, float(value))
    return p


def reference_values() -> dict[str, float]:
    """The reference set as a point of the open space."""
    return {o.name: o.read(REFERENCE) for o in OPEN}


#: The actuator FMU parameters and where each lives in PlatformParameters (the FMU defaults are
#: the REFERENCE values of the same fields, fmus/hydraulics/actuator.py).
ACTUATOR_FIELDS: dict[str, tuple[str, str]] = {
    "A1": ("cylinder", "area_rod_side"), "A2": ("cylinder", "area_cap"), "b1": ("cylinder", "b1"),
    "b2": ("cylinder", "b2"), "V01": ("cylinder", "dead_volume_rod"), "V02": ("cylinder", "dead_volume_cap"),
    "beta": ("cylinder", "bulk_modulus"), "ps": ("cylinder", "supply_pressure"),
    "pr": ("cylinder", "return_pressure"), "K1": ("cylinder", "leakage"), "c": ("cylinder", "damping"),
    "Ks": ("valve", "flow_gain"), "x_max": ("valve", "max_opening"),
    "i_rated": ("servo_valve", "rated_current"), "omega_v": ("servo_valve", "natural_frequency"),
    "zeta_v": ("servo_valve", "damping_ratio"), "tau_v": ("proportional_valve", "time_constant"),
}
PLATFORM_FIELDS: dict[str, str] = {"top_mass": "mass", "top_Jxx": "Jxx", "top_Jyy": "Jyy", "top_Jzz": "Jzz"}


def component_values(p: PlatformParameters,
                     base: PlatformParameters = REFERENCE) -> dict[str, dict[str, float]]:
    """Per component type ('actuator', 'platform') the FMU parameters that differ from `base`."""
    act = {}
    for name, (group, attr) in ACTUATOR_FIELDS.items():
        v = float(getattr(getattr(p, group), attr))
        if v != float(getattr(getattr(base, group), attr)):
            act[name] = v
    plat = {n: float(getattr(p.top, a)) for n, a in PLATFORM_FIELDS.items()
            if getattr(p.top, a) != getattr(base.top, a)}
    return {"actuator": act, "platform": plat}


def fmu_sets(p: PlatformParameters, n_limbs: int = 6, base: PlatformParameters = REFERENCE) -> list[str]:
    """`--set` overrides that make a scenario archive built on parameter set `base` (default: the
    reference scenarios) run with parameter set `p`."""
    values = component_values(p, base)
    sets = [f"{actuator(k)}.{n}={v!r}" for k in range(1, n_limbs + 1) for n, v in values["actuator"].items()]
    return sets + [f"{PLATFORM}.{n}={v!r}" for n, v in values["platform"].items()]


# --------------------------------------------------------------------------- the calibrated sets
#: The calibrated sets, as `python -m studies.calibration --targets rate,force --apply` wrote them
#: (rounded to 3 digits): per set the open parameters moved from the reference set, the gains of the
#: paper's rule for both schemes and the co-simulated rungs (sqrt(2) ladder from the linear proposals;
#: rate: kp/kv grid of studies.calibration, force: as fmus/controllers/design/gains.py).
SETS_FILE = Path(__file__).with_name("paper_set.json")


@dataclass(frozen=True)
class CalibratedSet:
    """One parameter point with the gains of the paper's rule for both schemes."""

    name: str
    values: dict[str, float]  # the open parameters moved from REFERENCE (OPEN names)
    rate_gains: RateGains
    force_gains: ForceGains
    rate_rung: int
    force_rung: int
    note: str = ""

    def parameters(self) -> PlatformParameters:
        """The reference set with `values` applied."""
        return apply(self.values)

    def as_dict(self) -> dict[str, object]:
        g, f = self.rate_gains, self.force_gains
        return {"values": self.values, "rate_gains": {"kp": g.kp, "kv": g.kv},
                "force_gains": {"Kp": list(f.Kp), "Kv": list(f.Kv), "kf": f.kf},
                "rate_rung": self.rate_rung, "force_rung": self.force_rung, "note": self.note}


def load_sets(path: Path = SETS_FILE) -> dict[str, CalibratedSet]:
    """The calibrated sets of `path` by name."""
    data = json.loads(path.read_text())
    sets = {}
    for name, d in data.items():
        unknown = set(d["values"]) - set(BY_NAME)
        if unknown:
            raise KeyError(f"{path.name}: set {name!r} names unknown open parameters {sorted(unknown)}")
        f = d["force_gains"]
        sets[name] = CalibratedSet(
            name, {k: float(v) for k, v in d["values"].items()},
            RateGains(kp=float(d["rate_gains"]["kp"]), kv=float(d["rate_gains"]["kv"])),
            ForceGains(Kp=tuple(map(float, f["Kp"])), Kv=tuple(map(float, f["Kv"])), kf=float(f["kf"])),
            int(d["rate_rung"]), int(d["force_rung"]), d.get("note", ""))
    return sets


def write_sets(sets: Mapping[str, CalibratedSet], path: Path = SETS_FILE) -> None:
    """Write `sets` as `load_sets` reads them."""
    path.write_text(json.dumps({n: s.as_dict() for n, s in sets.items()}, indent=1) + "\n")


SETS = load_sets()
#: calibrated on both figures (rate 0.122 s, force 0.058 s): the set the paper_* scenarios carry
JOINT = SETS["joint"]
#: calibrated on the rate figure alone (c only): its force figure is a prediction, not a fit
RATE_ONLY = SETS["rate_only"]

#: the set the paper_* scenarios carry (ssp/generate.py) and its gains and rungs
CALIBRATED: dict[str, float] = JOINT.values
CALIBRATED_RATE_GAINS = JOINT.rate_gains  # A/m, A.s/m
CALIBRATED_FORCE_GAINS = JOINT.force_gains  # N/m, N.m/rad; N.s/m, N.m.s/rad; m/N
CALIBRATED_RATE_RUNG = JOINT.rate_rung
CALIBRATED_FORCE_RUNG = JOINT.force_rung


def calibrated_parameters() -> PlatformParameters:
    """The reference set with CALIBRATED applied."""
    return apply(CALIBRATED)
