"""ModelStructure tells the truth at initialisation: each FMU's `<InitialUnknowns>` list, per output,
the inputs it depends on directly, and the FMU behaves so: in initialisation mode (fmpy), an input
perturbed moves every initial output that declares it and no other. `generationTool` names our
exporter."""

from __future__ import annotations

import moving_inputs
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from buildtools.build import FMU_SOURCES, build_fmu
from buildtools.fmu_postprocess import adapter_variables, generation_tool
from fmus.common.vocabulary import POSE

#: operating points per FMU: the case's inputs at this many grid times spread over the case (a
#: clipped current or a tool point out of contact hides a dependency at one point, not at all)
N_POINTS = 12
#: besides the reference case, the settings under which a declared dependency acts: (parameters,
#: inputs) over the case's (the actuator's other initialisations, the force controller's force modes
#: and its pose from the limb lengths, unclipped, a tilted contact plane)
VARIANTS = {
    "HydraulicActuator": [({"init_mode": 1}, {}), ({"init_mode": 2}, {"F_init": 3.0e3})],
    "ForceController": [({"xs_max": 1.0, **{f"force_mode_{a}": True for a in POSE}}, {}),  # no spool clip
                        ({"xs_max": 1.0, "force_mode_z": False, "pose_from_fk": True, "kv_flow": 0.01,
                          "kv_flow_retract": 0.01}, {})],
    "Environment": [({"normal_x": 0.3, "normal_y": -0.2}, {})],
}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("structure_fmus")
    return {s.model_name: build_fmu(s, out) for s in FMU_SOURCES}


@pytest.fixture(params=[s.model_name for s in FMU_SOURCES])
def fmu(request, built):
    return request.param, built[request.param]


def declared_initial(md) -> dict[str, set[str]]:
    """Per initial unknown (output), the names of its declared dependencies."""
    out = {}
    for u in md.initialUnknowns:
        assert u.dependencies is not None, f"{u.variable.name}: no dependencies attribute (= all knowns)"
        out[u.variable.name] = {d.name for d in u.dependencies}
    return out


def test_initial_unknowns_are_the_declared_feed_through(fmu):
    """One source: the adapter's table (`initial_dependencies`, and `depends_on` for the <Outputs>
    that the master reads)."""
    name, path = fmu
    source = next(s for s in FMU_SOURCES if s.model_name == name)
    md = read_model_description(str(path))
    outputs = [v for v in adapter_variables(source.script) if v.causality == "output"]
    assert declared_initial(md) == {v.name: set(v.initial_dependencies) for v in outputs}
    assert {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs} == {
        v.name: set(v.depends_on) for v in outputs}
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    assert set().union(*declared_initial(md).values()) <= inputs
    assert md.generationTool == generation_tool()
    assert md.generationTool.startswith("stewart-cosim fmi_export ")
    assert validate_fmu(str(path)) == []


def observed_initial(path, name: str) -> dict[str, set[str]]:
    """Per output, the inputs whose perturbation in initialisation mode moves it, at any operating
    point of the reference case or of its variants."""
    md = read_model_description(str(path))
    moved: dict[str, set[str]] = {v.name: set() for v in md.modelVariables if v.causality == "output"}
    for parameters, inputs in [({}, {}), *VARIANTS.get(name, [])]:
        for output, by in _moved_in_one_instance(path, md, name, parameters, inputs).items():
            moved[output] |= by
    return moved


def _moved_in_one_instance(path, md, name, parameters, input_overrides) -> dict[str, set[str]]:
    by_name = {v.name: v for v in md.modelVariables}
    outputs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    inputs = [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="structure")
    setters = {"Real": slave.setReal, "Integer": slave.setInteger, "Boolean": slave.setBoolean}

    def set_values(values):
        for key, value in values.items():
            setters[by_name[key].type]([by_name[key].valueReference], [value])

    def get_outputs():
        return np.array(slave.getReal([v.valueReference for v in outputs]))

    moved: dict[str, set[str]] = {v.name: set() for v in outputs}
    case = moving_inputs.case(name)
    starts = {v.name: float(v.start or 0.0) for v in inputs}
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        set_values({**case.parameters, **parameters})
        for k in np.linspace(0, case.n_steps, N_POINTS).astype(int):
            point = {**starts, **moving_inputs.inputs_at_step(name, int(k)), **input_overrides}
            set_values(point)
            base = get_outputs()
            for v in inputs:
                x = point[v.name]
                set_values({v.name: x + 1e-4 * max(abs(x), 1.0)})
                changed = get_outputs() != base
                set_values({v.name: x})
                for out in np.flatnonzero(changed):
                    moved[outputs[out].name].add(v.name)
            assert np.array_equal(get_outputs(), base), "restoring the inputs restores the outputs"
        slave.exitInitializationMode()
        slave.terminate()
    finally:
        slave.freeInstance()
    return moved


def test_initial_outputs_move_with_exactly_their_declared_inputs(fmu):
    name, path = fmu
    declared = declared_initial(read_model_description(str(path)))
    observed = observed_initial(path, name)
    for output, inputs in observed.items():
        undeclared, still = sorted(inputs - declared[output]), sorted(declared[output] - inputs)
        assert inputs == declared[output], f"{name}.{output}: moves with {undeclared}; {still} do not move it"
