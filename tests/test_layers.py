"""The package's stages stay layered: no module imports one of a higher stage, and no modules import each
other round a circle, inside a stage or across (lazy and type-checking imports included: each is an
arrow a reader follows, and modules in a circle can only be understood together)."""

from __future__ import annotations

import ast
from collections import deque
from collections.abc import Iterator, Mapping
from pathlib import Path

import pytest

import abte_dsl

PACKAGE = Path(abte_dsl.__file__).parent

# The method's data flow, bottom to top; a module may import its own stage and the ones below.
STAGES = [
    ("errors", "atomic", "compiled"),
    ("bt",),
    ("runtime",),
    ("behaviortree",),
    ("ge",),
    ("command",),
    ("plugins",),
    ("world",),
    ("dynamic",),
    ("methods", "baselines", "bound", "geese"),
    ("pipeline", "team"),
    ("pages", "report", "experiment", "executors", "comparison"),
    ("cli",),
    ("__init__", "__main__"),
]
RANK = {name: rank for rank, names in enumerate(STAGES) for name in names}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def stage(module: str) -> str:
    """``abte_dsl.world.simulate`` -> ``world``; the package itself is its public API (``__init__``)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def imports(source: str, module: str, is_package: bool = False) -> Iterator[tuple[int, str, list[str]]]:
    """Every import of an abte_dsl module in a file, at module level, inside functions or under
    ``TYPE_CHECKING``: its line, the module it names and the names it takes from it."""
    package = module if is_package else module.rsplit(".", 1)[0]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            yield from ((node.lineno, a.name, []) for a in node.names if a.name.split(".")[0] == "abte_dsl")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] == "abte_dsl":
                yield node.lineno, target, [a.name for a in node.names]


def imported(source: str, module: str, is_package: bool = False) -> list[tuple[int, str]]:
    """Every abte_dsl module a file imports, at module level or inside functions, with its line."""
    found = []
    for line, target, names in imports(source, module, is_package):
        # ``from abte_dsl import pipeline`` imports the submodule, so judge by it
        subs = [f"{target}.{name}" for name in names if stage(target) == "__init__"]
        found += [(line, t) for t in (subs or [target])]
    return found


def import_graph(sources: Mapping[str, tuple[str, bool]]) -> dict[str, set[str]]:
    """Each module (its source, and whether it is a package's ``__init__``) and the modules of ``sources``
    it imports; ``from package import module`` is an arrow to that module."""
    graph = {}
    for module, (source, is_package) in sources.items():
        graph[module] = {t for _, target, names in imports(source, module, is_package)
                         for t in ([f"{target}.{n}" for n in names if f"{target}.{n}" in sources] or [target])}
    return graph


def circle_through(start: str, graph: Mapping[str, set[str]]) -> list[str] | None:
    """The shortest chain of imports from ``start`` back to it, or None.

    breadth first from start, remembering where each module was first reached from;
    on an arrow back to start, walk those steps back: start -> ... -> here -> start
    """
    reached_from: dict[str, str | None] = {start: None}
    todo = deque([start])
    while todo:
        here = todo.popleft()
        for there in sorted(graph.get(here, ())):
            if there == start:
                chain = [here]
                while reached_from[chain[-1]] is not None:
                    chain.append(reached_from[chain[-1]])
                return [*reversed(chain), start]
            if there not in reached_from:
                reached_from[there] = here
                todo.append(there)
    return None


def circles(graph: Mapping[str, set[str]]) -> list[list[str]]:
    """Every import circle of ``graph``, once each (by the modules in it), as its shortest chain."""
    found: dict[frozenset[str], list[str]] = {}
    for module in sorted(graph):
        chain = circle_through(module, graph)
        if chain is not None:
            found.setdefault(frozenset(chain), chain)
    return list(found.values())


MODULES = sorted(PACKAGE.rglob("*.py"))


def test_every_module_has_a_stage():
    unknown = {stage(module_name(p)) for p in MODULES} - RANK.keys()
    assert not unknown, f"modules outside every stage: {unknown}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_module_imports_a_higher_stage(path: Path):
    own = stage(module_name(path))
    upward = [f"{path.name}:{line} imports {target}" for line, target in imported(path.read_text(encoding="utf-8"), module_name(path),
                                                          path.name == "__init__.py")
              if RANK.get(stage(target), -1) > RANK[own]]
    assert not upward, upward


def test_the_checker_sees_an_upward_import():
    """The rule can fail: a lazy import of the pipeline from bt, or of the world from the package root, is seen."""
    assert imported("def f():\n    from ..pipeline import run\n", "abte_dsl.bt.probe") == [(2, "abte_dsl.pipeline")]
    assert imported("from abte_dsl import world\n", "abte_dsl.bt.probe") == [(1, "abte_dsl.world")]
    assert RANK[stage("abte_dsl.pipeline")] > RANK[stage("abte_dsl.bt.probe")]


def test_no_modules_import_each_other_round_a_circle():
    graph = import_graph({module_name(p): (p.read_text(encoding="utf-8"), p.name == "__init__.py") for p in MODULES})
    assert not circles(graph), [" -> ".join(chain) for chain in circles(graph)]


def test_the_checker_sees_a_circle():
    """The rule can fail: a pair that imports each other, one side only for a type hint or inside a
    function, is a circle; the same pair importing one way is none."""
    hint = "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .probe_a import Limits\n"
    lazy = "def f():\n    from abte_dsl.ge import probe_a\n"
    for back in (hint, lazy):
        sources = {"abte_dsl.ge.probe_a": ("from .probe_b import grow\n", False),
                   "abte_dsl.ge.probe_b": (back, False), "abte_dsl.ge": ("", True)}
        assert circles(import_graph(sources)) == [["abte_dsl.ge.probe_a", "abte_dsl.ge.probe_b", "abte_dsl.ge.probe_a"]]
    sources["abte_dsl.ge.probe_b"] = ("from .. import errors\n", False)
    assert circles(import_graph(sources)) == []


def test_every_subpackage_says_its_job_and_what_it_may_import():
    for init in PACKAGE.glob("*/__init__.py"):
        doc = ast.get_docstring(ast.parse(init.read_text(encoding="utf-8"))) or ""
        assert "import" in doc, f"{init.relative_to(PACKAGE)} has no docstring naming what it may import"
