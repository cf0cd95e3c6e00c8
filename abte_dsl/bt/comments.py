"""XML comments, kept when a tree file is rewritten (``abte fmt``): each is remembered by the element it
stands before (or, when last, the element it closes), so the canonical writer can put it back there.

Keys: ``("prolog",)`` before ``<root>``; ``("tree", id)`` before a ``<BehaviorTree>``; ``("node", id,
path)`` before a node of that tree (path ``()`` is the tree's root node); ``("end", id, path)`` after
the last child of a node; ``("models",)`` before or inside ``<TreeNodesModel>``; ``("include", path)``
before an ``<include>``; ``("end",)`` at the end of ``<root>``.
"""

from __future__ import annotations

from collections import defaultdict

from lxml import etree

Comments = tuple[tuple[tuple, str], ...]


def _is_comment(item) -> bool:
    return item.tag is etree.Comment


def collect(root) -> Comments:
    """The comments of a parsed BT.CPP document (``root`` is its ``<root>`` element)."""
    found = [(("prolog",), c.text) for c in reversed(list(root.itersiblings(preceding=True))) if _is_comment(c)]
    pending: list[str] = []
    unnamed = 0
    for item in root:
        if _is_comment(item):
            pending.append(item.text)
            continue
        if not isinstance(item.tag, str):
            continue
        if item.tag == "BehaviorTree":
            tree_id = item.get("ID") or f"BehaviorTree_{unnamed}"
            unnamed += item.get("ID") is None
            found += [(("tree", tree_id), text) for text in pending]
            found += _inside(item, tree_id, None)
        elif item.tag == "TreeNodesModel":
            found += [(("models",), text) for text in pending + [c.text for c in item.iter(etree.Comment)]]
        else:
            found += [(("include", item.get("path")), text) for text in pending]
        pending = []
    return tuple(found + [(("end",), text) for text in pending])


def _inside(elem, tree_id: str, path: tuple | None) -> list:
    """Comments among ``elem``'s children; ``path`` is ``elem``'s node path (None: the BehaviorTree)."""
    found, pending, index = [], [], 0
    for item in elem:
        if _is_comment(item):
            pending.append(item.text)
        elif isinstance(item.tag, str):
            child = () if path is None else path + (index,)
            found += [(("node", tree_id, child), text) for text in pending]
            found += _inside(item, tree_id, child)
            pending, index = [], index + 1
    end = ("end", tree_id, path) if path is not None else ("node", tree_id, ())
    return found + [(end, text) for text in pending]


def index(comments: Comments) -> dict[tuple, list[str]]:
    table: dict[tuple, list[str]] = defaultdict(list)
    for key, text in comments:
        table[key].append(text)
    return table


def lines(table: dict[tuple, list[str]], key: tuple, pad: str) -> list[str]:
    return [f"{pad}<!--{text}-->" for text in table.get(key, ())]
