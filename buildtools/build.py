"""Build every FMU of the project with pythonfmu's builder into `build/fmus/<ModelName>.fmu`."""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from buildtools import scenarios
from fmus.common import vocabulary as vocab

REPO_ROOT = Path(__file__).resolve().parent.parent
FMUS_PACKAGE = REPO_ROOT / "fmus"
BUILD_DIR = REPO_ROOT / "build"


@dataclass(frozen=True)
class FmuSource:
    """One FMU: its model name and the adapter script that defines it."""

    model_name: str
    script: Path
    readme: Path

    @property
    def module(self) -> str:
        """The adapter's dotted module name (e.g. `fmus.hydraulics.hydraulic_actuator_fmu`)."""
        return ".".join(self.script.relative_to(REPO_ROOT).with_suffix("").parts)


#: every FMU, documented by the README of its folder
FMU_SOURCES: tuple[FmuSource, ...] = tuple(
    FmuSource(m.name, FMUS_PACKAGE / m.folder / m.adapter, FMUS_PACKAGE / m.folder / "README.md")
    for m in vocab.MODELS
)


def fmu_path(model_name: str, build_dir: Path = BUILD_DIR) -> Path:
    """Where `harness build` puts the FMU of `model_name`."""
    return build_dir / "fmus" / f"{model_name}.fmu"


def build_fmu(source: FmuSource, build_dir: Path = BUILD_DIR) -> Path:
    """Build one FMU; `fmus/common` and the adapter's model code are bundled (fmi_export.bundled_sources)
    so the FMU runs from the archive alone."""
    from buildtools.fmi_export import build_python_fmu

    out_dir = build_dir / "fmus"
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="fmu_docs_") as tmp:
        docs = Path(tmp)
        if source.readme.exists():
            shutil.copy2(source.readme, docs / "README.md")
        path = build_python_fmu(source.script, fmu_path(source.model_name, build_dir), docs)
    from buildtools.fmu_postprocess import adapter_variables, add_documentation

    if source.readme.exists():  # documentation/index.html with the variable table and README images
        add_documentation(path, source.readme, adapter_variables(source.script))
    return path


SSP_SOURCES = REPO_ROOT / "ssp"
#: the name of every scenario (its record: buildtools.scenarios)
SCENARIOS = scenarios.NAMES


def scenario_path(name: str, build_dir: Path = BUILD_DIR) -> Path:
    """Where `harness build` puts the archive of scenario `name`."""
    return build_dir / "ssp" / f"{name}.ssp"


def stale_scenario_sources() -> list[str]:
    """The files of ssp/ that differ from what ssp/generate.py writes from the current FMU tables."""
    import importlib.util
    import sys

    module = sys.modules.get("ssp_generate")
    if module is None:
        spec = importlib.util.spec_from_file_location("ssp_generate", SSP_SOURCES / "generate.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules["ssp_generate"] = module  # dataclasses look their module up there
        spec.loader.exec_module(module)
    return module.differences(SSP_SOURCES)


def build_scenarios(build_dir: Path = BUILD_DIR) -> list[Path]:
    """Pack every scenario of ssp/ with the FMUs it uses into build/ssp/<scenario>.ssp; refuses
    scenario sources that no longer match the FMU tables (their defaults would silently lose)."""
    from buildtools.ssp_pack import pack_scenario
    from harness.errors import HarnessError

    stale = stale_scenario_sources()
    if stale:
        raise HarnessError(
            f"out of date with the FMU tables: {', '.join(stale)}; run `python ssp/generate.py`",
            str(SSP_SOURCES),
        )

    return [
        pack_scenario(SSP_SOURCES / f"{name}.ssd", build_dir / "fmus", scenario_path(name, build_dir))
        for name in SCENARIOS
    ]


def build_all(build_dir: Path = BUILD_DIR, only: set[str] | None = None) -> list[Path]:
    """Build every FMU (or the ones named in `only`); a full build also packs the scenarios."""
    built = []
    for source in FMU_SOURCES:
        if only is not None and source.model_name not in only:
            continue
        if not source.script.exists():
            if only is not None:
                raise FileNotFoundError(f"{source.model_name}: adapter {source.script} does not exist")
            continue
        built.append(build_fmu(source, build_dir))
    if only is None:
        built += build_scenarios(build_dir)
    return built
