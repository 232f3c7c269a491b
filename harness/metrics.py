"""Step-response metrics of recorded signals (numpy only).

Definitions (commanded step of height d = y_final - y0 at t_step; y_end = the response at the last
sample; the response is measured against where it settles, as MATLAB's stepinfo does, so a scheme
with a steady-state error still has a settling time; r = (y - y0) / (y_end - y0)):

* rise time: time between r first reaching 0.1 and r first reaching 0.9 (linear interpolation
  between samples); NaN if 0.9 is never reached.
* settling time: from t_step to the last instant |y - y_end| > band * |d| (band = 2 % of the
  commanded step), interpolated to the crossing of the band; 0 if never outside; NaN if that is in
  the last 10 % of the record (the response has not shown that it stays settled).
* 5 % settling time (`settling_time_5`): the same with a 5 % band.
* time to 98 % (`time_to_98`): from t_step to the first instant the response has covered 98 % of the
  commanded move, (y - y0) / d >= 0.98 (interpolated; NaN if never): the reading "final position
  reached" of a response that does not settle at the commanded value is the settling time instead.
* overshoot: max(0, max r - 1) as a fraction of the response's final change (0.05 = 5 %).
* steady-state error: y_final - y_end, the commanded final value minus the response at the end.
* peak deviation of another axis: max |q(t) - q(t_step)| over t >= t_step.
* integral deviation of another axis: the integral of |q(t) - q(t_step)| over the fixed window
  [t_step, t_step + window] (window 0.3 s by default, the same for every scenario, so a slow and a
  fast scheme are weighed over the same time; clipped to the record). Unit: axis unit times s.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from fmus.common.vocabulary import PLATFORM, POSE, POSE_UNITS, SETPOINT
from harness.master import timegrid

POSE_AXES = POSE  # the pose axes, from the vocabulary
AXIS_UNITS = dict(zip(POSE, POSE_UNITS, strict=True))
#: Names tried for the setpoint of axis `a` (component `setpoint`), in this order.
SETPOINT_PATTERNS = ("{a}", "{a}_d", "{a}_ref", "{a}_cmd", "{a}_des")


@dataclass(frozen=True)
class StepMetrics:
    """Metrics of one step response (times in s from t_step, except where stated)."""

    t_step: float
    y0: float
    y_final: float
    rise_time: float
    settling_time: float
    overshoot: float
    steady_state_error: float
    settling_time_5: float = math.nan  # s: settling time to a 5 % band
    time_to_98: float = math.nan  # s: first time (y - y0) / (y_final - y0) >= 0.98

    def as_dict(self) -> dict[str, float]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class PoseStepMetrics:
    """Metrics of the commanded axis of the platform pose and the peak deviation of the others."""

    axis: str
    step: StepMetrics
    other_peak_deviation: dict[str, float] = field(default_factory=dict)
    other_integral_deviation: dict[str, float] = field(default_factory=dict)
    window: float = math.nan

    def as_row(self) -> dict[str, float | str]:
        """Flat figures for a results table: axis, the step metrics, peak_dev_<axis>, int_dev_<axis>."""
        row: dict[str, float | str] = {"axis": self.axis, **self.step.as_dict()}
        row.update({f"peak_dev_{ax}": dev for ax, dev in self.other_peak_deviation.items()})
        row.update({f"int_dev_{ax}": dev for ax, dev in self.other_integral_deviation.items()})
        return row

    def summary(self) -> str:
        s = self.step
        unit = AXIS_UNITS.get(self.axis, "")
        lines = [
            f"commanded axis {self.axis}: {s.y0:.6g} -> {s.y_final:.6g} {unit} at t={s.t_step:.6g} s",
            f"  rise time (10-90%)   {s.rise_time:.6g} s",
            f"  settling time (2%)   {s.settling_time:.6g} s",
            f"  settling time (5%)   {s.settling_time_5:.6g} s",
            f"  first at 98% of move {s.time_to_98:.6g} s",
            f"  overshoot            {100 * s.overshoot:.4g} %",
            f"  steady-state error   {s.steady_state_error:.6g} {unit}",
        ]
        for ax, dev in self.other_peak_deviation.items():
            lines.append(f"  peak deviation {ax:<6} {dev:.6g} {AXIS_UNITS.get(ax, '')}")
        for ax, dev in self.other_integral_deviation.items():
            lines.append(
                f"  integral deviation {ax:<6} {dev:.6g} {AXIS_UNITS.get(ax, '')}.s (first {self.window:g} s)"
            )
        return "\n".join(lines)


def _first_crossing(t: np.ndarray, r: np.ndarray, level: float) -> float:
    idx = np.nonzero(r >= level)[0]
    if len(idx) == 0:
        return math.nan
    i = int(idx[0])
    if i == 0 or r[i] == r[i - 1]:
        return float(t[i])
    return float(t[i - 1] + (level - r[i - 1]) * (t[i] - t[i - 1]) / (r[i] - r[i - 1]))


def step_metrics(
    time: Sequence[float] | np.ndarray,
    y: Sequence[float] | np.ndarray,
    t_step: float,
    y0: float,
    y_final: float,
    band: float = 0.02,
) -> StepMetrics:
    """Rise time (10-90 %), settling time (to `band` of the step), overshoot, steady-state error."""
    t = np.asarray(time, dtype=float)
    yy = np.asarray(y, dtype=float)
    if t.shape != yy.shape or t.ndim != 1 or len(t) < 2:
        raise ValueError("time and y must be 1-D arrays of the same length >= 2")
    d = y_final - y0
    if d == 0 or not math.isfinite(d):
        raise ValueError(f"the step height y_final - y0 must be non-zero and finite, got {d}")
    sel = t >= t_step
    if sel.sum() < 2:
        raise ValueError(f"fewer than two samples at or after t_step={t_step}")
    t, yy = t[sel], yy[sel]
    y_end = float(yy[-1])
    change = y_end - y0 if y_end != y0 else d
    r = (yy - y0) / change
    t10, t90 = _first_crossing(t, r, 0.1), _first_crossing(t, r, 0.9)
    rise = t90 - t10 if math.isfinite(t90) else math.nan
    err = np.abs(yy - y_end) / abs(d)
    overshoot = max(0.0, float(np.max(r)) - 1.0)
    return StepMetrics(
        float(t_step), float(y0), float(y_final), float(rise), _settling(t, err, band, t_step), overshoot,
        float(y_final - yy[-1]), _settling(t, err, 0.05, t_step),
        _first_crossing(t, (yy - y0) / d, 0.98) - t_step,
    )


def _settling(t: np.ndarray, err: np.ndarray, band: float, t_step: float) -> float:
    """Time from t_step to the last exit of `err` (relative to the step) from `band`, interpolated."""
    outside = np.nonzero(err > band)[0]
    if len(outside) == 0:
        return 0.0
    i = int(outside[-1])
    e0, e1 = err[i], err[i + 1]
    frac = (e0 - band) / (e0 - e1) if e0 != e1 else 1.0
    settling = float(t[i] + frac * (t[i + 1] - t[i]) - t_step)
    return math.nan if settling > 0.9 * (t[-1] - t_step) else settling


def _setpoint_column(columns: Mapping[str, np.ndarray], axis: str, component: str) -> str | None:
    for pattern in SETPOINT_PATTERNS:
        name = f"{component}.{pattern.format(a=axis)}"
        if name in columns:
            return name
    return None


def is_pose_column(name: str, platform: str = PLATFORM, setpoint: str = SETPOINT) -> bool:
    """The columns `pose_step_metrics` reads: time and those of the platform and the setpoint."""
    return name == "time" or name.startswith((f"{platform}.", f"{setpoint}."))


def pose_step_metrics(
    columns: Mapping[str, Sequence[float] | np.ndarray],
    platform: str = PLATFORM,
    setpoint: str = SETPOINT,
    band: float = 0.02,
    window: float = 0.3,
) -> PoseStepMetrics | None:
    """Metrics of the commanded axis from recorded columns (`time`, `platform.z`, `setpoint.z` ...).

    The commanded axis is the setpoint axis that changes (the largest change relative to its
    scale: 1 m for positions, 1 rad for angles); t_step is the first sample where it differs from
    its initial value, y0 its initial and y_final its final value. If no setpoint column changes,
    the setpoint is compared with the platform's initial pose (a step at t0). None when the
    columns hold no platform pose with a setpoint.
    """
    cols = {k: np.asarray(v, dtype=float) for k, v in columns.items()}
    t = cols.get("time")
    if t is None or len(t) < 2:
        return None
    pairs = {}
    for ax in POSE_AXES:
        sp = _setpoint_column(cols, ax, setpoint)
        if sp is not None and f"{platform}.{ax}" in cols:
            pairs[ax] = (cols[sp], cols[f"{platform}.{ax}"])
    if not pairs:
        return None
    changes = {ax: float(np.max(np.abs(sp - sp[0]))) for ax, (sp, _) in pairs.items()}
    axis = max(changes, key=changes.__getitem__)
    if changes[axis] > 0:
        sp, y = pairs[axis]
        i = int(np.nonzero(np.abs(sp - sp[0]) > 0)[0][0])
        t_step, y0, y_final = float(t[i]), float(sp[0]), float(sp[-1])
    else:
        offsets = {ax: float(abs(sp[-1] - y[0])) for ax, (sp, y) in pairs.items()}
        axis = max(offsets, key=offsets.__getitem__)
        if offsets[axis] == 0:
            return None
        sp, y = pairs[axis]
        t_step, y0, y_final = float(t[0]), float(y[0]), float(sp[-1])
    step = step_metrics(t, pairs[axis][1], t_step, y0, y_final, band)
    sel = t >= t_step
    # the window's end on the samples' grid (the host's time rule, in sample intervals)
    h = float(t[1] - t[0])
    edge = t_step + window
    if h > 0:
        in_window = sel & ((t - edge) / h <= timegrid.tolerance((edge - t[0]) / h))
    else:
        in_window = sel & (t <= edge)
    others, integrals = {}, {}
    for ax in POSE_AXES:
        col = cols.get(f"{platform}.{ax}")
        if ax == axis or col is None:
            continue
        q = col[sel]
        others[ax] = float(np.max(np.abs(q - q[0])))
        dev = np.abs(col[in_window] - q[0])
        tw = t[in_window]
        integrals[ax] = float(np.sum(0.5 * (dev[1:] + dev[:-1]) * np.diff(tw))) if len(tw) > 1 else 0.0
    return PoseStepMetrics(axis, step, others, integrals, window)
