"""BehaviorTree.CPP v4 XML: read any v4 file, check every rule BT.CPP and Groot2 apply, write canonical XML.

Reading accepts the compact (``<MoveToTask/>``) and the explicit (``<Action ID="MoveToTask"/>``) syntax,
several ``<BehaviorTree>``s, ``<include>`` (relative to the including file, confined below a root
folder) and the file's own ``<TreeNodesModel>``, which declares nodes for that file as Groot2 files do.
Every check BT.CPP makes at load, and those it only makes at the first tick (:mod:`.load_rules`), is
made with a ``path:line:col`` position, and a file reports all its errors, as a compiler does. Writing is
canonical compact syntax, so ``to_xml(parse_tree(x))`` is a fixed point.
"""

from __future__ import annotations

from dataclasses import replace
from functools import partial
from pathlib import Path

from lxml import etree

from .. import atomic
from ..errors import AbteError, Errors, TreeError, did_you_mean, raises
from . import comments, script
from .comments import collect
from .document import Document, document
from .load_rules import (
    CONDITIONS,
    GROOT_METADATA,
    Lint,
    check_children,
    check_port,
    check_root_child,
    check_script_ports,
    node_model,
    remapping_errors,
    root_warnings,
    subtree_errors,
    verify_text,
)
from .nodes import BUILTINS, KINDS, NodeModel, Palette, check_name, model_element, models_from_element
from .tinyxml import verify_lines
from .tree import Node
from .xmlsafe import Source, parse_xml, read_xml

MAX_INCLUDE_DEPTH = 16  # files including files
MAX_EXPANDED = 1000  # documents once every include is expanded (each file is parsed once)


# ---------------------------------------------------------------------------------------------- reading

@raises(TreeError)
def read_tree(path: str | Path, palette: Palette = BUILTINS, root_dir: str | Path | None = None,
              like_btcpp: bool = False) -> Document:
    """Read and check a BT.CPP v4 file; includes may not leave ``root_dir`` (default: the file's folder).
    Raises :class:`TreeError` with every error found, in the file's order. ``like_btcpp`` reads it as BT.CPP
    does: only what BT.CPP refuses when it loads a file is an error (no :class:`~.load_rules.Lint`), a bare
    ``&`` is itself, and the file's models declare only SubTrees, its nodes being those of ``palette``
    (BT.CPP's registered ones)."""
    path = Path(path)
    root_dir = Path(root_dir) if root_dir is not None else path.resolve().parent
    return _Reader(palette, root_dir.resolve(), like_btcpp).read(read_xml(path, like_btcpp), path.resolve().parent)


@raises(TreeError)
def parse_tree(text: str | bytes, path: str = "<string>", palette: Palette = BUILTINS,
               base_dir: str | Path | None = None, root_dir: str | Path | None = None,
               like_btcpp: bool = False) -> Document:
    """Parse and check XML text; ``base_dir`` resolves includes (default: the current folder);
    ``like_btcpp`` as for :func:`read_tree`."""
    base = Path(base_dir if base_dir is not None else ".").resolve()
    root = Path(root_dir).resolve() if root_dir is not None else base
    return _Reader(palette, root, like_btcpp).read(parse_xml(text, path, like_btcpp), base)


@raises(TreeError)
def parse_fragment(text: str | bytes, palette: Palette = BUILTINS, path: str = "<fragment>") -> Node:
    """One node element (with its children), e.g. an evolved execution subtree, checked like a file's nodes.

    SubTree references are not resolved here: a fragment has no trees to refer to."""
    source = parse_xml(text, path)
    reader = _Reader(palette, Path(".").resolve())
    node = reader.node(source.root, source, palette)
    reader.errors.raise_all()
    return node


class _Line:
    """An element's line as BT.CPP counts it, formatted (the only use of it) when a message prints it."""

    __slots__ = ("reader", "source", "elem")

    def __init__(self, reader: _Reader, source: Source, elem):
        self.reader, self.source, self.elem = reader, source, elem

    def __int__(self) -> int:
        return self.reader.count_line(self.source, self.elem)

    def __format__(self, spec: str) -> str:
        return format(int(self), spec)

    __str__ = __format__


class _Reader:
    """One read of a file and its includes. Every check of a name, an attribute, a node or a reference
    keeps its error and reading goes on (:class:`Errors`), so the file reports them all. What stops
    reading is what leaves nothing to check: XML that is not well-formed (lxml stops at its first syntax
    error), a top element that is not ``<root>``, an include that cannot be read, a limit."""

    def __init__(self, palette: Palette, root_dir: Path, like_btcpp: bool = False):
        self.base_palette = palette
        self.root_dir = root_dir
        self.like_btcpp = like_btcpp
        self.loaded: dict[Path, tuple[Document, int]] = {}  # each included file, parsed once, and its expanded size
        self.errors = _Found(like_btcpp)
        self.broken: set[str] = set()  # node and tree IDs whose definition had an error: not reported where used
        self._lines: dict[int, tuple[Source, dict]] = {}

    def line(self, source: Source, elem) -> _Line:
        """The element's line as BT.CPP's errors count it (:func:`~.tinyxml.verify_lines`), counted when an
        error prints it: the count prints the whole file as tinyxml2 does, which a file without errors
        never needs."""
        return _Line(self, source, elem)

    def count_line(self, source: Source, elem) -> int:
        if id(source) not in self._lines:
            self._lines[id(source)] = source, verify_lines(source)
        return self._lines[id(source)][1].get(elem, 0)

    def read(self, source: Source, base: Path) -> Document:
        """The document and its includes; raises every error of them all."""
        doc = None
        try:
            doc = self.document(source, base, ())
        except AbteError as stop:
            self.errors.append(stop)
        self.errors.raise_all()
        return doc

    def document(self, source: Source, base: Path, chain: tuple[Path, ...], inherited: Palette | None = None) -> Document:
        """The document of ``source`` and its includes; ``inherited`` is the palette of the file that
        includes it (a Groot2 project declares the nodes of the files it includes)."""
        root = source.root
        if root.tag != "root":
            raise TreeError(f"<{root.tag}> is not a BT.CPP document", source.pos(root),
                            "the top element must be <root BTCPP_format=\"4\">")
        elems = [e for e in root if isinstance(e.tag, str)]
        for e in elems:
            self.errors.attempt(check_root_child, e, source)
        sections = [e for e in elems if e.tag == "TreeNodesModel"]
        self.errors.extend(TreeError("a second <TreeNodesModel>", source.pos(e),
                                     "BT.CPP reads only one; merge their models into the first",
                                     verify_text(self.line(source, e), " Only a single node <TreeNodesModel> is supported"))
                           for e in sections[1:])
        warnings = list(root_warnings(root, source))
        models = tuple(self._models(sections, source, warnings))
        inherited = (inherited or self.base_palette) | (m for m in models if m.kind != "SubTree")
        includes = tuple(self._include(e, source, base, chain, inherited) for e in elems if e.tag == "include")
        self._size(includes, base, source.pos(root))
        attributes = tuple((k, v) for k, v in root.attrib.items() if k not in ("BTCPP_format", "main_tree_to_execute"))
        doc = Document((), "", models, includes, attributes, source.path)
        palette = self.base_palette if self.like_btcpp else doc.palette(inherited)
        named = len(elems) > 1  # BT.CPP names a lone <BehaviorTree> itself, only when it is <root>'s one child
        trees = tuple(t for e in elems if e.tag == "BehaviorTree"
                      if (t := self._behavior_tree(e, source, palette, named)) is not None)
        warnings += [w for _, inc in includes for w in inc.warnings]
        doc = replace(doc, trees=trees, main=self._main(root, source, trees, doc), warnings=tuple(warnings),
                      comments=collect(root))
        self._check_document(doc)
        return doc

    def _models(self, sections, source: Source, warnings: list[str]) -> list[NodeModel]:
        """The first ``<TreeNodesModel>``'s models: SubTree models as BT.CPP reads them; the others, which
        BT.CPP ignores, as far as they can be read (the rest is a warning), and not at all ``like_btcpp``."""
        models = []
        for child in (c for c in sections[0] if isinstance(c.tag, str)) if sections else ():
            if self.like_btcpp and child.tag != "SubTree":
                continue
            model = self.errors.attempt(models_from_element, [child], source, warnings)
            if model is None:
                self.broken.add(child.get("ID") or "")
            else:
                models += model
        return models

    def _include(self, elem, source: Source, base: Path, chain: tuple[Path, ...],
                 inherited: Palette) -> tuple[str, Document]:
        """An included document; one that cannot be read stops reading (its trees and nodes would be
        reported missing everywhere), as a missing ``#include`` stops a C compiler."""
        pos = source.pos(elem)
        if elem.get("ros_pkg") is not None:
            raise TreeError("<include ros_pkg=...> needs ROS", pos, "use a path relative to this file")
        rel = elem.get("path")
        if not rel:
            raise TreeError("<include> has no path", pos)
        target = (base / rel).resolve()
        if not target.is_relative_to(self.root_dir):
            raise TreeError(f"include '{rel}' leaves the folder {self.root_dir}", source.pos(elem, "path"),
                            "included files must lie below the project or scenario folder")
        if target in chain:
            raise TreeError(f"include '{rel}' includes itself", source.pos(elem, "path"))
        if not target.is_file():
            raise TreeError(f"included file '{rel}' does not exist", source.pos(elem, "path"))
        if len(chain) >= MAX_INCLUDE_DEPTH:
            raise TreeError(f"includes nested deeper than {MAX_INCLUDE_DEPTH} files", source.pos(elem, "path"))
        if target not in self.loaded:
            doc = self.document(read_xml(target, self.like_btcpp), target.parent, chain + (target,), inherited)
            self.loaded[target] = doc, self._size(doc.includes, target.parent, source.pos(elem, "path"))
        return rel, self.loaded[target][0]

    def _size(self, includes, base: Path, pos) -> int:
        """How many documents a document with these includes expands to (each counted as often as included)."""
        size = 1 + sum(self.loaded[(base / rel).resolve()][1] for rel, _ in includes)
        if size > MAX_EXPANDED:
            raise TreeError(f"includes expand to more than {MAX_EXPANDED} documents", pos,
                            "include each file once, from one place")
        return size

    def _behavior_tree(self, elem, source: Source, palette: Palette, named: bool) -> Node | None:
        """The tree, or ``None`` when it has no ID or no child (its nodes are checked all the same)."""
        tree_id = self._tree_id(elem, source, palette, named)
        for key in elem.keys():
            if key != "ID" and not key.startswith("_") and key not in GROOT_METADATA:
                self.errors.append(Lint(f"unknown attribute '{key}' on <BehaviorTree>", source.pos(elem, key),
                                        "BT.CPP ignores it"))
        kids = tuple(self.node(c, source, palette) for c in elem if isinstance(c.tag, str))
        if len(kids) != 1:
            named_tree = f'<BehaviorTree ID="{tree_id}">' if tree_id else "<BehaviorTree>"
            btcpp = f"The tag <BehaviorTree> with ID '{elem.get('ID', '')}' must have exactly 1 child"
            self.errors.append(TreeError(f"{named_tree} has {len(kids)} children", source.pos(elem),
                                         "a BehaviorTree has exactly one child; wrap several in a <Sequence>",
                                         verify_text(self.line(source, elem), btcpp)))
        if tree_id is None or not kids:
            self.broken.add(tree_id or "")
            return None
        return Node("BehaviorTree", dict(elem.attrib) | {"ID": tree_id}, kids, source.pos(elem))

    def _tree_id(self, elem, source: Source, palette: Palette, named: bool) -> str | None:
        tree_id = elem.get("ID")
        if tree_id is None and not named:
            return "BehaviorTree_0"  # BT.CPP's own name for it
        line = partial(self.line, source, elem)
        if not tree_id:
            self.errors.append(TreeError("<BehaviorTree> has no ID", source.pos(elem),
                                         "BT.CPP names a <BehaviorTree> only when it is the one element under <root>",
                                         verify_text(line, "The tag <BehaviorTree> must have the attribute [ID]")))
            return None
        if not self.like_btcpp:  # BT.CPP 4.10's rule; 4.8 takes any name
            self.errors.attempt(check_name, tree_id, "tree ID", source.pos(elem, "ID"))
        if tree_id in palette and tree_id != "SubTree":
            self.errors.append(TreeError(f"tree ID '{tree_id}' is also a node ID", source.pos(elem, "ID"),
                                         "BT.CPP cannot tell them apart; rename the tree",
                                         verify_text(line, "The attribute [ID] of tag <BehaviorTree> must not use "
                                                           "the name of a registered Node")))
        return tree_id

    def node(self, elem, source: Source, palette: Palette) -> Node:
        """Convert one element (explicit syntax becomes compact) and check it against the palette; the
        checks of a node that is unknown or of the wrong kind are left out (they would only repeat it)."""
        attrs = dict(elem.attrib)
        tag = attrs.pop("ID", None) or elem.tag if elem.tag in KINDS and elem.tag != "SubTree" else elem.tag
        pos, line = source.pos(elem), partial(self.line, source, elem)
        model = None if tag in self.broken else self.errors.attempt(node_model, elem, tag, attrs, pos, palette, line)
        if model is not None:
            self._check_ports(model, attrs, elem, source)
        node = Node(tag, attrs, tuple(self.node(c, source, palette) for c in elem if isinstance(c.tag, str)), pos,
                    tuple(elem.attrib))
        if model is not None:
            self.errors.attempt(check_children, node, model, line)
        return node

    def _check_ports(self, model: NodeModel, attrs: dict, elem, source: Source) -> None:
        for key in attrs:
            if key in CONDITIONS:
                self.errors.attempt(script.check, attrs[key], key, source.pos(elem, key))
        if model.kind == "SubTree":
            return  # every attribute of a SubTree is a port remapping
        for key in attrs:
            if key not in ("name", "ID") and not key.startswith("_"):
                self.errors.attempt(check_port, model, key, attrs[key], source.pos(elem, key), elem.tag)
        if model.builtin:
            self.errors.attempt(check_script_ports, model.id, attrs, source.pos(elem))

    def _main(self, root, source: Source, trees: tuple[Node, ...], doc: Document) -> str:
        main = root.get("main_tree_to_execute")
        known = doc.all_trees() | {t.get("ID"): t for t in trees}
        if main is None:
            # several trees and no main: a library of subtrees, whose caller names the tree (as in BT.CPP)
            return trees[0].get("ID") if len(trees) == 1 else ""
        if main not in known and main not in self.broken:
            self.errors.append(TreeError(f"main_tree_to_execute names no tree '{main}'",
                                         source.pos(root, "main_tree_to_execute"),
                                         did_you_mean(main, known) or "trees here: " + ", ".join(known),
                                         f"Can't find a tree with name: {main}"))
        return main

    def _check_document(self, doc: Document) -> None:
        seen: dict[str, Node] = {}
        for _, inc in doc.includes:
            seen.update((t.get("ID"), t) for t in inc.trees)
        for t in doc.trees:
            if t.get("ID") in seen:
                self.errors.append(TreeError(f"tree ID '{t.get('ID')}' is defined twice", t.pos))
            seen[t.get("ID")] = t
        self.errors.extend(subtree_errors(doc, self.broken, not self.like_btcpp, self.base_palette.trees))
        if not self.like_btcpp:  # BT.CPP checks only the calls of the trees it creates (the runtime does)
            self.errors.extend(remapping_errors(doc))


class _Found(Errors):
    """The errors found so far; ``like_btcpp`` leaves out the :class:`~.load_rules.Lint`\\ s, which BT.CPP
    loads."""

    def __init__(self, like_btcpp: bool):
        super().__init__()
        self.like_btcpp = like_btcpp

    def append(self, err: AbteError) -> None:
        if not (self.like_btcpp and isinstance(err, Lint)):
            super().append(err)

    def extend(self, errors) -> None:
        for err in errors:
            self.append(err)


# ---------------------------------------------------------------------------------------------- writing

def to_xml(doc: Document, palette: Palette = BUILTINS) -> str:
    """Canonical compact XML: 2-space indent, fixed attribute order, and one ``<TreeNodesModel>`` that
    declares the document's own models, every other non-built-in node its trees use and every leaf a
    plugin registered."""
    notes = comments.index(doc.comments)
    main = f' main_tree_to_execute="{_escape(doc.main)}"' if doc.main else ""
    extra = "".join(f' {k}="{_escape(v)}"' for k, v in doc.attributes)
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', *comments.lines(notes, ("prolog",), ""),
             f'<root BTCPP_format="4"{main}{extra}>']
    for rel, _ in doc.includes:
        lines += [*comments.lines(notes, ("include", rel), "  "), f'  <include path="{_escape(rel)}"/>']
    for tree in doc.trees:
        tree_id = tree.get("ID")
        lines += comments.lines(notes, ("tree", tree_id), "  ")
        lines.append(f"  <BehaviorTree{_attrs(tree)}>")
        _write_node(tree.children[0], 2, lines, notes, tree_id, ())
        lines.append("  </BehaviorTree>")
    models = used_models(doc, doc.palette(palette))
    lines += comments.lines(notes, ("models",), "  ")
    if models:
        lines.append("  <TreeNodesModel>")
        for model in models:
            text = etree.tostring(model_element(model), pretty_print=True, encoding="unicode")
            lines += ["    " + line for line in text.rstrip("\n").split("\n")]
        lines.append("  </TreeNodesModel>")
    lines += comments.lines(notes, ("end",), "  ")
    lines.append("</root>")
    return "\n".join(lines) + "\n"


def used_models(doc: Document, palette: Palette) -> list[NodeModel]:
    """The document's own models plus the custom models of every node its trees use, and every leaf a
    plugin registered (so that Groot2 offers it), in canonical order."""
    chosen = {m.id: m for m in doc.models}
    chosen.update((m.id, m) for m in palette.values() if m.plugin and m.id not in chosen)
    for tree in doc.trees:
        for node in tree.children[0].walk():
            model = palette.get(node.tag)
            if model is not None and not model.builtin:
                chosen.setdefault(model.id, model)
    return sorted(chosen.values(), key=lambda m: (KINDS.index(m.kind), m.id))


def _attrs(node: Node) -> str:
    return "".join(f' {k}="{_escape(v)}"' for k, v in node.attrs)


def _write_node(node: Node, level: int, lines: list[str], notes=None, tree_id: str = "", path: tuple = ()) -> None:
    """``node`` at ``level``; ``notes`` (:func:`comments.index`) puts back the comments of tree ``tree_id``."""
    attrs, pad = _attrs(node), "  " * level
    if notes:
        lines += comments.lines(notes, ("node", tree_id, path), pad)
    if not node.children:
        lines.append(f"{pad}<{node.tag}{attrs}/>")
        return
    lines.append(f"{pad}<{node.tag}{attrs}>")
    for i, child in enumerate(node.children):
        _write_node(child, level + 1, lines, notes, tree_id, path + (i,))
    if notes:
        lines += comments.lines(notes, ("end", tree_id, path), pad + "  ")
    lines.append(f"{pad}</{node.tag}>")


def node_xml(node: Node, level: int = 0) -> str:
    """One node and its children as compact XML (no document around it)."""
    lines: list[str] = []
    _write_node(node, level, lines)
    return "\n".join(lines)


_ESCAPES = str.maketrans({"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;",
                          "\n": "&#10;", "\r": "&#13;", "\t": "&#9;"})


def _escape(value: str) -> str:
    return value.translate(_ESCAPES)


def write_tree(doc: Document, path: str | Path, palette: Palette = BUILTINS) -> None:
    """Write canonical XML atomically (a temporary file renamed into place)."""
    atomic.write_text(path, to_xml(doc, palette))
