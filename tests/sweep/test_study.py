"""The study SPEC of the repository (ssp/studies/poses_payloads.toml) parses and names real FMU variables."""

from __future__ import annotations

from pathlib import Path

import pytest

from harness.sweep.spec import load_spec

REPO = Path(__file__).resolve().parents[2]
STUDY = REPO / "ssp" / "studies" / "poses_payloads.toml"


def _tables() -> dict[str, dict[str, object]]:
    from fmus.controllers.setpoint.table import SETPOINT_VARIABLES
    from fmus.platform_dynamics.table import VARIABLES as PLATFORM_VARIABLES

    return {"setpoint": {v.name: v for v in SETPOINT_VARIABLES},
            "platform": {v.name: v for v in PLATFORM_VARIABLES}}


def test_study_is_poses_times_payloads() -> None:
    spec = load_spec(STUDY)
    assert spec.mode == "grid" and spec.swept() == ["platform.top_mass", "pose"]
    masses, poses = spec.axes
    assert len(masses.points) >= 3 and len(poses.points) >= 3
    for _labels, values in spec.expand():
        # every variant starts the platform at rest at the setpoint's initial pose and steps z by 2 mm
        for a in ("x", "y", "z", "alpha", "beta", "gamma"):
            assert values[f"platform.{a}0"] == values[f"setpoint.{a}_0"]
            step = 0.002 if a == "z" else 0.0
            assert values[f"setpoint.{a}_1"] == pytest.approx(values[f"setpoint.{a}_0"] + step)


def test_study_names_exist_in_the_fmu_tables() -> None:
    tables = _tables()
    for name in load_spec(STUDY).parameter_names():
        comp, var = name.split(".", 1)
        assert var in tables[comp], f"{name} is not a variable of the {comp} FMU table"
        assert tables[comp][var].causality == "parameter"


@pytest.mark.parametrize("scheme", ["step_rate", "step_force"])
def test_study_checks_against_the_built_archives(scheme: str) -> None:
    archive = REPO / "build" / "ssp" / f"{scheme}.ssp"
    if not archive.exists():
        pytest.skip(f"{archive} not built yet (make build)")
    from harness.sweep.plan import inspect_archive, plan_variants

    planned = plan_variants(load_spec(STUDY), inspect_archive(archive))
    assert len(planned) == 12
