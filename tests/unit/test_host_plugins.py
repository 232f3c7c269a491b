"""The generic host and its plug-ins: the registration agrees with the vocabulary, the generic host
imports no model code, and the CLI is the top floor."""

from __future__ import annotations

from pathlib import Path

from test_import_cycles import import_graph

from fmus.common.vocabulary import MODELS
from harness.plugins import REGISTERED, plugins_for

ROOT = Path(__file__).resolve().parents[2]
#: the modules that may reach up into the build tooling and the studies: the CLI layer
#: the CLI and the modules of subcommands that work on our own build's FMUs (`harness deploy`/`doctor`
#: read requirements.txt with the build's parser, the one fmi2Instantiate runs)
CLI_LAYER = {"harness.cli", "harness.deploy"}


def test_the_stewart_registration_names_the_vocabularys_models():
    (stewart,) = [r for r in REGISTERED if r.module == "harness.plugins.stewart"]
    assert stewart.models == {m.name for m in MODELS}


def test_a_plugin_is_chosen_by_the_model_names_of_the_system():
    assert plugins_for(["ToySource", "ToyGain"]) == []
    (plugin,) = plugins_for(["ToySource", MODELS[0].name])
    assert plugin.name == "stewart"


def test_the_cli_is_the_top_floor():
    graph = import_graph(ROOT, ("harness",))
    importers_of_cli = sorted(m for m, targets in graph.items() if "harness.cli" in targets)
    assert importers_of_cli == []
    full = import_graph(ROOT)
    reaching_up = sorted(
        m for m, targets in full.items()
        if m.startswith("harness") and m not in CLI_LAYER
        and any(t.split(".")[0] in ("buildtools", "studies") for t in targets)
    )
    assert reaching_up == []


def test_the_generic_host_imports_model_code_only_through_plugins():
    """`harness run` imports harness.cli, harness.run and what they import: none of it may import
    `fmus` except the plug-ins (the other subcommands' modules -- the sweep, deploy/doctor, the build
    tooling, the studies -- and the figures are imported only by those subcommands)."""
    graph = import_graph(ROOT)
    seen, todo = set(), ["harness.run", "harness.cli"]
    while todo:
        m = todo.pop()
        if (m in seen
                or m.startswith(("harness.plugins.", "harness.sweep", "harness.deploy", "buildtools",
                                 "studies"))
                or m in ("harness.plot", "harness.metrics")):
            continue
        seen.add(m)
        todo.extend(graph.get(m, ()))
    assert "harness.run" in seen and "harness.master.execution" in seen
    assert sorted(m for m in seen if m.split(".")[0] == "fmus") == []
