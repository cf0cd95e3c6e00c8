"""Groot2 projects (``.btproj``): ``<root BTCPP_format="4" project_name="…">``, an ``<include path="…"/>``
per tree file, and the project's ``<TreeNodesModel>``. BT.CPP loads one as any file (it ignores
``project_name``); Groot2 opens it as the project's trees and palette.

:func:`read_project_palette` takes a project as a palette: its models and those of its files, with its
files' trees for the SubTrees of the files checked against it. :func:`team_project` writes a team's
trees as one project: each robot's trees renamed after the robot (its main tree is the robot's ID, its
others ``<robot>_<ID>``), so that the team's trees, which share their IDs, open side by side.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path

from .nodes import BUILTINS, NodeModel, Palette
from .tree import Node
from .xml import Document, read_tree, to_xml

SUFFIX = ".btproj"


def read_project_palette(path: str | Path) -> Palette:
    """The built-ins, the models the project and its files declare, and its files' trees."""
    doc = read_tree(path)
    return Palette(doc.palette(BUILTINS).values(), doc.all_trees())


def renamed(doc: Document, robot: str) -> Document:
    """``doc`` with its trees named after ``robot``: the main tree ``robot``, another ``robot_ID``."""
    names = {tree_id: robot if tree_id == doc.main else f"{robot}_{tree_id}" for tree_id in doc.all_trees()}

    def rename(node: Node) -> Node:
        kids = tuple(rename(c) for c in node.children)
        if node.tag == "SubTree" and node.get("ID") in names:
            attrs = dict(node.attrs) | {"ID": names[node.get("ID")]}
            return replace(node, attrs=tuple(attrs.items()), children=kids, order=())
        return replace(node, children=kids)

    trees = tuple(Node("BehaviorTree", {"ID": names[tree_id]}, (rename(root),)) for tree_id, root in doc.all_trees().items())
    return Document(trees, names.get(doc.main, ""), doc.models, path=doc.path)


def team_project(files: Mapping[str, str], models: list[NodeModel], name: str) -> str:
    """The project that includes ``files`` (robot ID to the path of its renamed trees, relative to the
    project) with the team's ``models``."""
    includes = tuple((path, Document((), "")) for path in files.values())
    return to_xml(Document((), "", tuple(models), includes, (("project_name", name),)))
