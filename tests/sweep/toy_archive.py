"""A small scenario archive of two toy FMUs for the sweep tests and bench/sweep.py.

`setpoint` (SweepToySetpoint, output y) feeds `platform` (SweepToyPlant, input u, output y), so
`harness.metrics.pose_step_metrics` finds the commanded axis `y` exactly as it finds `z` in the
real scenarios. Built with pythonfmu's builder and packed into an SSP 1.0 archive.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO_ROOT = HERE.parent.parent
TOY_SCRIPTS = {
    "SweepToySetpoint": HERE / "toy_fmus" / "sweep_toy_setpoint_fmu.py",
    "SweepToyPlant": HERE / "toy_fmus" / "sweep_toy_plant_fmu.py",
}

SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="sweep_toy"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations">
  <ssd:System name="sweep_toy">
    <ssd:Elements>
      <ssd:Component name="setpoint" source="resources/SweepToySetpoint.fmu">
        <ssd:Connectors>
          <ssd:Connector name="y" kind="output"><ssc:Real unit="m"/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="setpoint">
                <ssv:Parameters>
                  <ssv:Parameter name="t_step"><ssv:Real value="{t_step}"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="platform" source="resources/SweepToyPlant.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real unit="m"/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real unit="m"/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="platform">
                <ssv:Parameters>
                  <ssv:Parameter name="substeps"><ssv:Integer value="{substeps}"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="setpoint" startConnector="y" endElement="platform" endConnector="u"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:Units>
    <ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit>
  </ssd:Units>
  <ssd:DefaultExperiment startTime="0" stopTime="{stop_time}">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:FixedStepAlgorithm baseStepSize="{step}"/>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""


def build_toy_fmus(dest: Path) -> dict[str, Path]:
    """Build both toy FMUs (bundling the project's `fmus` package) into `dest`."""
    from buildtools.fmi_export import build_python_fmu

    dest.mkdir(parents=True, exist_ok=True)
    return {name: build_python_fmu(script, dest / f"{name}.fmu") for name, script in TOY_SCRIPTS.items()}


def build_toy_archive(
    dest: Path,
    name: str = "toy.ssp",
    fmus: dict[str, Path] | None = None,
    stop_time: float = 0.5,
    step: float = 1e-3,
    t_step: float = 0.05,
    substeps: int = 1,
) -> Path:
    """Pack the toy FMUs (built here unless given) and an SSD into `dest/name`."""
    dest = Path(dest)
    fmus = fmus or build_toy_fmus(dest / "fmus")
    ssd = SSD.format(stop_time=stop_time, step=step, t_step=t_step, substeps=substeps)
    path = dest / name
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", ssd)
        for model, fmu in fmus.items():
            zf.write(fmu, f"resources/{model}.fmu")
    return path
