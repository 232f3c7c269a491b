"""The Stewart platform's figure layout (`harness.plot.Layout`), from the vocabulary's names:

1. the commanded axis against its setpoint;
2. the deviations of the other pose axes from their initial value (positions, then angles);
3. the contact force (Environment);
4. limb forces (actuator F solid, controller F_des dashed), chamber pressures (p1 solid, p2 dashed),
   spool openings (actuator xs solid, commanded xs dashed), valve currents;
5. every other recorded quantity, one panel per (variable, unit), up to `MAX_PANELS`.

Per-limb signals are coloured by limb and labelled `limb k`; constant setpoints of the other axes and
the platform's holding forces are left out. `vocabulary_units` gives the units of a CSV read alone
(the run passes the modelDescription units instead).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from fmus.common.vocabulary import (
    ACTUATORS,
    CHAMBER_PRESSURES,
    COMMANDED_WRENCH,
    DESIRED,
    DESIRED_LIMB_FORCE,
    DESIRED_POSE,
    DESIRED_TWIST,
    ENVIRONMENT_WRENCH,
    EXTERNAL_WRENCH,
    HOLDING_FORCE,
    LIMB_FORCE,
    MEASURED_FORCE,
    NORMAL_FORCE,
    POSE,
    POSE_UNITS,
    SPOOL_COMMAND,
    TWIST,
    TWIST_UNITS,
    VALVE_CURRENT,
    WRENCH_UNITS,
)
from harness.plot import (
    DASHED,
    MAX_PANELS,
    SOLID,
    VECTOR_ENTRY,
    Line,
    Panel,
    one_label_per_limb,
    rest_panels,
)


def vocabulary_units(columns: Sequence[str]) -> dict[str, str | None]:
    """Units of the columns the vocabulary knows (pose, twist, wrenches); None for the others.
    For a CSV without its run (the run passes the modelDescription units instead)."""
    known = dict(zip(POSE + DESIRED_POSE, POSE_UNITS * 2, strict=True))
    known.update(zip(TWIST + DESIRED_TWIST, TWIST_UNITS * 2, strict=True))
    for names in (ENVIRONMENT_WRENCH, EXTERNAL_WRENCH, COMMANDED_WRENCH):
        known.update(zip(names, WRENCH_UNITS, strict=True))
    known[NORMAL_FORCE] = "N"
    return {c: known.get(c.split(".", 1)[-1]) for c in columns}


def _split(column: str) -> tuple[str, str, int | None]:
    """(component, base variable, limb number or None): `controller.i[3]` -> (controller, i, 3);
    `actuator3.F` -> (actuator3, F, 3)."""
    comp, _, var = column.partition(".")
    m = VECTOR_ENTRY.match(var)
    if m:
        return comp, m["base"], int(m["k"])
    if comp in ACTUATORS:
        return comp, var, ACTUATORS.index(comp) + 1
    return comp, var, None


def commanded_axis(columns: Mapping[str, Sequence[float]]) -> str | None:
    """The pose axis whose desired value changes during the record (the first one), else None."""
    for axis, desired in zip(POSE, DESIRED_POSE, strict=True):
        for name, values in columns.items():
            if name.endswith(f".{desired}") and len(values) and np.ptp(np.asarray(values, float)) > 0:
                return axis
    return None


#: per-limb quantities, one panel each: (title, quantity, [(variable, style)], what the dashed lines are)
LIMB_PANELS = (
    ("limb forces", "limb force", ((LIMB_FORCE, SOLID), (DESIRED_LIMB_FORCE, DASHED)),
     f"{LIMB_FORCE} solid, {DESIRED_LIMB_FORCE} dashed"),
    ("chamber pressures", "pressure", ((CHAMBER_PRESSURES[0], SOLID), (CHAMBER_PRESSURES[1], DASHED)),
     f"{CHAMBER_PRESSURES[0]} solid, {CHAMBER_PRESSURES[1]} dashed"),
    ("spool openings", "spool", ((SPOOL_COMMAND, SOLID),), "actuator solid, commanded dashed"),
    ("valve currents", "current", ((VALVE_CURRENT, SOLID),), ""),
    ("measured limb forces", "measured limb force", ((MEASURED_FORCE, SOLID),), ""),
)


def choose_panels(
    columns: Sequence[str], units: Mapping[str, str | None], axis: str | None = None
) -> list[Panel]:
    """The figure's panels for the recorded `columns` (`time` ignored) with their `units`; `axis`
    is the commanded pose axis (None: the pose axes are drawn as deviations only)."""
    cols = [c for c in columns if c != "time"]
    split = {c: _split(c) for c in cols}
    used: set[str] = set()
    panels: list[Panel] = []

    def unit(c: str) -> str | None:
        return units.get(c)

    # 1-2: the pose
    pose_cols = {v: c for c, (comp, v, k) in split.items() if v in POSE and k is None}
    desired_cols = {v: c for c, (comp, v, k) in split.items() if v in DESIRED and k is None}
    if axis is not None and axis in pose_cols:
        p = Panel(f"commanded axis {axis}", axis, unit(pose_cols[axis]), [Line(pose_cols[axis], "response")],
                  by_range=True)
        sp = desired_cols.get(DESIRED_POSE[POSE.index(axis)])
        if sp is not None:
            p.lines.append(Line(sp, "setpoint", DASHED))
        panels.append(p)
    for kind in ("m", "rad"):
        names = [a for a in POSE if a in pose_cols and a != axis and unit(pose_cols[a]) == kind]
        if names:
            what = "positions" if kind == "m" else "angles"
            title = f"other {what}" if axis else what
            panels.append(Panel(f"{title}: deviation from the initial value", "deviation", kind,
                                [Line(pose_cols[a], a, deviation=True) for a in names]))
    used.update(pose_cols.values())
    used.update(desired_cols.values())  # the other setpoints are constant lines; the axis's is drawn

    # 3: the contact
    for c, (comp, v, _) in split.items():
        if v == NORMAL_FORCE:
            panels.append(Panel("contact normal force", "normal force", unit(c), [Line(c, comp)]))
            used.add(c)

    # 4: per-limb quantities
    limb_cols = {c: s for c, s in split.items() if s[2] is not None and c not in used}
    used.update(c for c, (_, v, _) in limb_cols.items() if v == HOLDING_FORCE)  # constants
    for title, quantity, members, styles in LIMB_PANELS:
        lines = []
        for var, style in members:
            for c, (comp, v, k) in limb_cols.items():
                if v != var or c in used:
                    continue
                # the controller's xs[k] is the commanded spool opening; the actuator's xs the opening
                st = DASHED if var == SPOOL_COMMAND and comp not in ACTUATORS else style
                lines.append(Line(c, f"limb {k}", st, k))
        if not lines:
            continue
        lines.sort(key=lambda ln: ln.style != SOLID)  # the legend labels the solid lines
        us = {unit(ln.column) for ln in lines}
        for u in sorted(us, key=str):  # one panel per unit, should a quantity mix them
            sel = [ln for ln in lines if unit(ln.column) == u]
            both = len({ln.style for ln in sel}) > 1
            name = f"{title} ({styles})" if both else title
            panels.append(Panel(name, quantity, u, one_label_per_limb(sel)))
            used.update(ln.column for ln in sel)

    # 5: the rest, one panel per (variable, unit)
    panels += rest_panels([c for c in cols if c not in used], units, split.__getitem__, lambda k: f"limb {k}")
    return panels[:MAX_PANELS]




class StewartLayout:
    """`harness.plot.Layout` of the Stewart platform's figures."""

    def panels(self, columns: Sequence[str], units: Mapping[str, str | None],
               axis: str | None = None) -> list[Panel]:
        return choose_panels(columns, units, axis)

    def units(self, columns: Sequence[str]) -> dict[str, str | None]:
        return vocabulary_units(columns)

    def commanded_axis(self, columns: Mapping[str, Sequence[float]]) -> str | None:
        return commanded_axis(columns)


LAYOUT = StewartLayout()
