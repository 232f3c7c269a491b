"""Post-processing of built FMUs: generated documentation, fmpy validation, the host environment."""

from __future__ import annotations

import shlex
import subprocess
import zipfile
from pathlib import Path

import pytest
from host_support import BuiltFmu, real_fmu

from buildtools.build import FMU_SOURCES
from buildtools.fmu_postprocess import documentation_html, markdown_to_html, readme_images
from buildtools.host_env import format_shell, host_environment
from fmus.common.variables import Variable


def members(fmu: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(fmu) as zf:
        return {name: zf.read(name) for name in zf.namelist()}


def test_toy_documentation_page(toy_fmu: BuiltFmu) -> None:
    page = members(toy_fmu.fmu)["documentation/index.html"].decode()
    assert "<title>ToyHost</title>" in page
    assert '<img src="toy_plot.png" alt="response of x to a ramp input">' in page
    assert "<td><code>u</code></td><td>input</td><td>continuous</td><td>Real</td><td>m/s</td>" in page
    assert "x = x + k * u * h" in page and "<strong>direct feed-through</strong>" in page
    assert "y = k\\,u" in page  # the equation block, verbatim


@pytest.mark.parametrize("source", FMU_SOURCES, ids=lambda s: s.model_name)
def test_every_fmu_validates_after_post_processing(source, tmp_path_factory, toy_fmu: BuiltFmu) -> None:
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(toy_fmu.fmu)) == []
    fmu = real_fmu(source.model_name, tmp_path_factory)
    assert validate_fmu(str(fmu.fmu)) == []
    names = members(fmu.fmu)
    if source.readme.exists():
        assert "documentation/index.html" in names
        for img in readme_images(source.readme.read_text()):
            assert f"documentation/{img}" in names


def test_markdown_subset() -> None:
    md = "\n".join([
        "# Title <x>", "", "Some *em* and **bold** `a<b` [link](http://e.org).", "continued", "",
        "| a | b |", "|---|:-:|", "| 1 | `x|y` |", "", "```", "if a < b:", "```", "",
        "- one", "- two", "", "1. first", "", "![plot](fig/p.png)",
    ])
    out = markdown_to_html(md)
    assert "<h1>Title &lt;x&gt;</h1>" in out
    assert ("<p>Some <em>em</em> and <strong>bold</strong> <code>a&lt;b</code> "
            '<a href="http://e.org">link</a>. continued</p>') in out
    assert "<thead><tr><th>a</th><th>b</th></tr></thead>" in out and "<td>1</td>" in out
    assert "<pre><code>if a &lt; b:</code></pre>" in out
    assert "<ul><li>one</li><li>two</li></ul>" in out and "<ol><li>first</li></ol>" in out
    assert '<img src="fig/p.png" alt="plot">' in out
    assert readme_images(md + "\n![remote](https://x/y.png)") == ["fig/p.png"]


def test_unreferenced_images_go_to_figures() -> None:
    v = (Variable("p", "parameter", 1.0, "m", "a & b"),)
    page = documentation_html("M", v, "text", ["extra.png"])
    assert "<h2>Figures</h2>" in page and '<img src="extra.png"' in page
    assert "<td>a &amp; b</td>" in page


def test_host_environment_is_this_installation() -> None:
    env = host_environment()
    assert (Path(env["PYTHONHOME"]) / "lib").is_dir()
    assert (Path(env["PYTHONPATH"]) / "numpy").is_dir()
    if "LD_PRELOAD" in env:  # only where this Python has a shared libpython
        assert Path(env["LD_PRELOAD"]).is_file()
        assert Path(env["LD_PRELOAD"]).parent == Path(env["LD_LIBRARY_PATH"])


def test_format_shell_round_trips_through_sh() -> None:
    env = {"PYTHONHOME": "/opt/py 3", "PYTHONPATH": "/a'b/site-packages", "OTHER": "$HOME;x"}
    text = format_shell(env)
    assert text.splitlines()[0] == f"export PYTHONHOME={shlex.quote('/opt/py 3')}"
    script = text + 'printf "%s\\n" "$PYTHONHOME" "$PYTHONPATH" "$OTHER"'
    out = subprocess.run(["sh", "-c", script], capture_output=True, text=True, check=True).stdout
    assert out.splitlines() == ["/opt/py 3", "/a'b/site-packages", "$HOME;x"]
