"""Examples in docs/ are real: each snippet matches a file the project ships, and that file loads."""

from __future__ import annotations

import json
import sys
import re
from pathlib import Path

from abte_dsl.bt import xml as btxml

ROOT = Path(__file__).resolve().parent.parent


def snippets(doc: str, lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", (ROOT / "docs" / doc).read_text(), re.S)


def test_formats_excerpts_stand_in_their_files():
    grammar, = snippets("formats.md", "bnf")
    scenario = snippets("formats.md", "xml")[0]
    assert grammar in (ROOT / "grammars" / "abte_template.bnf").read_text()
    assert scenario in (ROOT / "scenarios" / "tiny.xml").read_text()


def test_formats_tree_example_is_the_shipped_file(palette):
    snippet = snippets("formats.md", "xml")[1]
    shown = btxml.parse_tree(snippet, palette=palette)
    shipped = btxml.read_tree(ROOT / "trees" / "examples" / "fixed_execution.xml", palette)
    assert shown.trees == shipped.trees and shown.main == shipped.main


def test_interop_python_example_runs(monkeypatch):
    (example,) = snippets("interop.md", "python")
    monkeypatch.chdir(ROOT)
    exec(compile(example, "docs/interop.md", "exec"), {})


# ------------------------------------------------------------------------------------------- docs/api.md

API = ROOT / "docs" / "api.md"


def test_api_script_writes_what_abte_run_writes(project):
    from click.testing import CliRunner

    from abte_dsl.cli import main

    script = snippets("api.md", "python")[0]
    exec(compile(script, "docs/api.md", "exec"), {})
    cli = CliRunner().invoke(main, ["run", "scenarios/tiny.xml", "--seed", "3", "--workers", "1", "--out", "out/cli"])
    assert cli.exit_code == 0, cli.output
    assert folder(project / "out" / "api") == folder(project / "out" / "cli")


def folder(path: Path) -> dict[str, object]:
    """Every file of a run folder by its relative path: its bytes, or for evolution.csv its rows without
    the wall-clock ``seconds`` column; the wall times of timings.json and of the report's table of them
    are left out."""
    import csv

    found = {}
    for file in sorted(p for p in path.rglob("*") if p.is_file() and p.name != "timings.json"):
        if file.name == "report.html":
            found[file.name] = re.sub(r"<h3>Time per stage</h3>.*?</table>", "", file.read_text())
        elif file.name == "evolution.csv":
            rows = list(csv.reader(file.open()))
            drop = rows[0].index("seconds")
            found[file.name] = [row[:drop] + row[drop + 1:] for row in rows]
        else:
            found[str(file.relative_to(path))] = file.read_bytes()
    return found


def test_api_examples_run_as_shown(project):
    import doctest

    test = doctest.DocTestParser().get_doctest(API.read_text(encoding="utf-8"), {}, "docs/api.md", str(API), 0)
    report: list[str] = []
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    runner.run(test, out=report.append)
    assert runner.failures == 0 and len(test.examples) > 20, "".join(report)


def test_every_public_name_is_documented():
    import abte_dsl

    text = API.read_text(encoding="utf-8")
    assert [name for name in abte_dsl.__all__ if f"`{name}" not in text and f"abte.{name}(" not in text] == []


def test_public_names_are_their_modules_objects():
    import importlib

    import abte_dsl

    assert sorted(abte_dsl.__all__) == sorted(set(abte_dsl.__all__)) and "read_scenario" in dir(abte_dsl)
    for module, names in abte_dsl._MODULES.items():
        for name in names:
            assert getattr(abte_dsl, name) is getattr(importlib.import_module(module), name), name
    try:
        abte_dsl.read_scenery
    except AttributeError as err:
        assert "no attribute 'read_scenery'" in str(err)
    else:
        raise AssertionError("an unknown name must raise AttributeError")


def test_type_checkers_see_the_public_names_as_imports():
    """The ``if TYPE_CHECKING:`` imports of ``__init__.py`` name exactly ``_MODULES``, each as a re-export
    (``X as X``), so a type checker or an IDE sees every public name's real type; the installed package
    says it has annotations (``py.typed``, PEP 561)."""
    import ast
    import tomllib

    import abte_dsl

    tree = ast.parse((ROOT / "abte_dsl" / "__init__.py").read_text(encoding="utf-8"))
    block, = [n for n in tree.body if isinstance(n, ast.If) and getattr(n.test, "id", None) == "TYPE_CHECKING"]
    imports = {f"abte_dsl.{n.module}": tuple(a.name for a in n.names) for n in block.body if n.level == 1}
    assert all(isinstance(n, ast.ImportFrom) for n in block.body)
    assert all(a.asname == a.name for n in block.body for a in n.names)
    assert imports == abte_dsl._MODULES and list(imports) == list(abte_dsl._MODULES)
    package_data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert "py.typed" in package_data["abte_dsl"] and (ROOT / "abte_dsl" / "py.typed").is_file()


def test_import_abte_dsl_imports_nothing_else():
    """Only ``compiled.py`` comes with it, to check the build with ``os.stat`` (so nothing heavy from the
    standard library either, seen in an interpreter without ``site``, which imports some of it itself)."""
    import os
    import subprocess
    import sys

    code = "import abte_dsl, sys; print(sorted(m for m in sys.modules if m.startswith(('abte_dsl', 'lxml'))))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "['abte_dsl', 'abte_dsl.compiled']"
    code = "import sys; before = set(sys.modules); import abte_dsl; print(*sorted(set(sys.modules) - before))"
    out = subprocess.run([sys.executable, "-S", "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)}).stdout
    assert {"abte_dsl", "abte_dsl.compiled"} <= set(out.split())
    assert set(out.split()) & {"pathlib", "re", "typing", "importlib.util", "importlib.abc", "lxml"} == set()


# ------------------------------------------------------------------------------------------- vocabulary

def table_rows(text: str) -> dict[str, list[str]]:
    """Markdown table rows by their first cell (backticks stripped): the other cells."""
    rows = {}
    for line in text.splitlines():
        if line.startswith("| `"):
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip()[1:-1])]
            rows[cells[0].strip("`")] = cells[1:]
    return rows


def ticked(cell: str) -> list[str]:
    """The backticked words of a table cell."""
    return re.findall(r"`([^`]+)`", cell)


def vocabulary() -> dict[str, tuple[str, ...]]:
    from abte_dsl.command.auction import Order
    from abte_dsl.experiment import EXPERIMENTS
    from abte_dsl.methods import Method
    from abte_dsl.world.options import Runtime

    return {"Method": tuple(Method), "Order": tuple(Order), "Runtime": tuple(Runtime), "EXPERIMENTS": tuple(EXPERIMENTS)}


def test_api_vocabulary_table_lists_exactly_the_enums():
    rows = table_rows(API.read_text(encoding="utf-8"))
    assert {name: tuple(ticked(rows[name][0])) for name in vocabulary()} == vocabulary()


def test_cli_doc_and_readme_list_exactly_the_choices():
    words = vocabulary()
    cli = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    for option, name in (("--method", "Method"), ("--order", "Order"), ("--runtime", "Runtime")):
        shown = set(re.findall(rf"^\| `{option} ([a-z0-9|\\-]+)`", cli, re.M))
        assert shown == {"\\|".join(words[name])}, option
    assert re.search(r"`--methods LIST` \| `[^`]*` \| comma-separated methods \((.*?)\)", cli)[1] == ", ".join(
        f"`{m}`" for m in words["Method"])
    figures = re.search(r"reproduces one of the paper's sweeps — (.*?), or `all`", cli, re.S)[1]
    assert tuple(re.findall(r"`([a-z-]+)`", figures)) == words["EXPERIMENTS"]
    text = (ROOT / "docs" / "experiments.md").read_text(encoding="utf-8")
    assert tuple(n for n, cells in table_rows(text).items() if cells[0].startswith("Fig.")) == words["EXPERIMENTS"]
    assert re.search(r"\(any of (`[a-z0-9-]+`(?:, `[a-z0-9-]+`)*)\)", text)[1] == ", ".join(f"`{m}`" for m in words["Method"])
    assert re.search(r"`--order`\s+\(`([a-z`/]+)`\)", text)[1] == "`/`".join(words["Order"])
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for option, name in (("--method", "Method"), ("--order", "Order"), ("--runtime", "Runtime")):
        assert set(re.findall(rf"\[{option} ([a-z0-9-]+(?:/[a-z0-9-]+)+)\]", readme)) == {"/".join(words[name])}, option


def test_the_cli_choices_and_the_scenario_schema_are_the_enums():
    import click
    from lxml import etree

    from abte_dsl.cli import main
    from abte_dsl.comparison import COMPARISONS
    from abte_dsl.experiment import SUITES

    words = vocabulary()
    ctx = click.Context(main)
    choices = {p.name: tuple(p.type.choices) for name in main.list_commands(ctx)
               for p in main.get_command(ctx, name).params if isinstance(p.type, click.Choice)}
    # --method is open to plugins' methods (tests/test_plugins.py): no fixed choice
    assert choices == {"order": words["Order"], "runtime": words["Runtime"],
                       "name": (*words["EXPERIMENTS"], *SUITES, *COMPARISONS), "bus_kind": ("zmq",)}
    xsd = etree.parse(str(ROOT / "abte_dsl" / "world" / "scenario" / "scenario.xsd"))
    ns = {"xs": "http://www.w3.org/2001/XMLSchema"}
    orders = xsd.xpath("//xs:attribute[@name='order']//xs:enumeration/@value", namespaces=ns)
    assert tuple(orders) == words["Order"]


def test_pipeline_stages_name_what_their_packages_hold():
    """Every type and function docs/pipeline.md's stage table names is defined in that stage."""
    import importlib
    import pkgutil

    missing = []
    for stage, cells in table_rows((ROOT / "docs" / "pipeline.md").read_text(encoding="utf-8")).items():
        packages = [importlib.import_module(name) for name in ticked(f"`{stage}`")]
        modules = [*packages, *(importlib.import_module(info.name) for package in packages
                                if hasattr(package, "__path__") and package.__name__ != "abte_dsl"
                                for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."))]
        missing += [f"{stage}: {name}" for name in ticked(cells[1]) + ticked(cells[2])
                    if not any(hasattr(module, name) for module in modules)]
    assert missing == []


def test_readme_python_example_runs(project):
    """The README's run from Python, on the tiny world instead of the paper's (the same code, seconds)."""
    (example,) = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(encoding="utf-8"), re.S)
    assert "scenarios/disaster_rescue.xml" in example
    exec(compile(example.replace("disaster_rescue", "tiny"), "README.md", "exec"), {})
    assert json.loads((project / "out" / "metrics.json").read_text())["scenario"] == "tiny"


def test_api_option_tables_list_the_records_fields():
    from dataclasses import fields

    from abte_dsl.pipeline import RunOptions
    from abte_dsl.world.options import SimulationOptions

    rows = table_rows(API.read_text(encoding="utf-8"))
    for record in (RunOptions, SimulationOptions):
        shown = re.findall(r"(?:^|\), )`([a-z_]+)` \(", rows[record.__name__][0])
        assert shown == [f.name for f in fields(record)], record.__name__


# ------------------------------------------------------------------------------------------- docs/extending.md

EXTENDING = ROOT / "docs" / "extending.md"


def test_extending_examples_run_as_shown(project):
    import doctest

    text = EXTENDING.read_text(encoding="utf-8")
    test = doctest.DocTestParser().get_doctest(text, {}, "docs/extending.md", str(EXTENDING), 0)
    report: list[str] = []
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    try:
        runner.run(test, out=report.append)
    finally:
        sys.path[:] = [p for p in sys.path if p != "examples/charging"]
    assert runner.failures == 0 and len(test.examples) > 10, "".join(report)


def test_extending_command_lines_say_what_they_show(project):
    """Each ``$ abte …`` line of docs/extending.md, run as shown: its exit status and what it prints."""
    import os
    import subprocess

    blocks = snippets("extending.md", "sh")
    examples = [block.split("\n$ ") for block in blocks]
    ran = 0
    for block in blocks:
        for command, *shown in (part.split("\n") for part in ("\n" + block).split("\n$ ")[1:]):
            line, _, note = command.partition("   # exit ")
            env = {**os.environ, "PYTHONPATH": "examples/charging"} if line.startswith("PYTHONPATH=") else None
            argv = line.removeprefix("PYTHONPATH=examples/charging ").split()
            if argv[0] != "abte" or "run" in argv:
                continue  # the runs are tests/test_plugins.py's, which check their results
            done = subprocess.run([sys.executable, "-m", "abte_dsl", *argv[1:]], capture_output=True, text=True,
                                  env=env, cwd=project)
            assert done.returncode == int(note or 0), line
            assert (done.stdout + done.stderr).strip() == "\n".join(s for s in shown if s).strip(), line
            ran += 1
    assert examples and ran == 2
