"""Drawings: the paper's shapes, stable DOT (golden files), and real ``dot`` output."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from click.testing import CliRunner

from abte_dsl.bt import render
from abte_dsl.bt import xml as btxml
from abte_dsl.cli import main
from abte_dsl.errors import AbteError

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = Path(__file__).parent / "golden"
DRAWN = sorted(p for p in (ROOT / "trees").rglob("*.xml") if p.name != "nodes.xml")

SPLICED = """<root BTCPP_format="4" main_tree_to_execute="Command">
  <BehaviorTree ID="Command"><Sequence><CallService/><SubTree ID="ExecutionBehaviors"/></Sequence></BehaviorTree>
  <BehaviorTree ID="ExecutionBehaviors"><Fallback><MoveToTask/><Inverter><IsBlocked/></Inverter></Fallback></BehaviorTree>
</root>"""


@pytest.mark.parametrize("path", DRAWN, ids=lambda p: p.name)
def test_dot_matches_golden_file(path, palette):
    dot = render.to_dot(btxml.read_tree(path, palette), palette).source
    golden = GOLDEN / (path.stem + ".dot")
    if os.environ.get("ABTE_UPDATE_GOLDEN"):
        golden.write_text(dot)
    assert dot == golden.read_text(), "set ABTE_UPDATE_GOLDEN=1 to accept a deliberate change"


def test_paper_convention_shapes(palette):
    dot = render.to_dot(btxml.parse_tree(SPLICED, palette=palette), palette).source
    assert 'n0 [label="→"' in dot and 'label="?"' in dot
    assert "n0_0 [label=CallService" in dot and "shape=ellipse" in dot.split("n0_0 [")[1].split("\n")[0]
    assert "subgraph cluster_n0_1" in dot and 'label="ExecutionBehaviors (evolved)"' in dot and "style=dashed" in dot
    assert 'n0_1_0_1 [label=Inverter' in dot


@pytest.mark.requires("dot")
def test_svg_and_png_are_real_drawings(tmp_path, palette):
    doc = btxml.parse_tree(SPLICED, palette=palette)
    svg = render.render(doc, tmp_path / "t.svg", palette)
    assert ET.parse(svg).getroot().tag.endswith("svg")
    png = render.render(doc, tmp_path / "t.png", palette).read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and int.from_bytes(png[16:20], "big") > 50


def test_without_dot_only_dot_files_work(tmp_path, palette, monkeypatch):
    # Simulates a machine without graphviz by hiding `dot` from PATH; the real renderer is used otherwise.
    monkeypatch.setenv("PATH", str(tmp_path))
    doc = btxml.parse_tree(SPLICED, palette=palette)
    assert render.render(doc, tmp_path / "t.dot", palette).read_text().startswith("digraph")
    with pytest.raises(AbteError, match="apt-get install graphviz"):
        render.render(doc, tmp_path / "t.svg", palette)


@pytest.mark.requires("dot")
def test_render_command(tmp_path):
    out = tmp_path / "fixed.svg"
    result = CliRunner().invoke(main, ["render", str(ROOT / "trees" / "examples" / "fixed_execution.xml"), "-o", str(out)])
    assert result.exit_code == 0, result.stderr
    assert out.stat().st_size > 1000


def test_render_command_refuses_other_formats():
    bad = CliRunner().invoke(main, ["render", str(ROOT / "trees" / "examples" / "fixed_execution.xml"), "-o", "x.gif"])
    assert bad.exit_code == 2 and "use .svg, .png or .dot" in bad.stderr
