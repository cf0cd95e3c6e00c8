"""The schema pass: the shipped ``scenario.xsd`` (beside this module), extended by the elements of the
plugins a scenario names, and libxml2's messages about it, reworded where they are clumsy and given
"did you mean" hints from the schema's own attribute names.
"""

from __future__ import annotations

import re
from functools import cache
from importlib import resources

from lxml import etree

from ...bt.xmlsafe import Source
from ...errors import ScenarioError, did_you_mean
from ...plugins import PluginError


XS = "http://www.w3.org/2001/XMLSchema"
Extensions = tuple[tuple[str, str, str], ...]  # (plugin name, element tag, its XSD declaration)


@cache
def schema(extensions: Extensions = ()) -> etree.XMLSchema:
    """The scenario schema, with the elements of ``extensions`` allowed inside ``<world>``."""
    try:
        return etree.XMLSchema(_document(extensions))
    except etree.XMLSchemaParseError as err:
        names = ", ".join(f"'{plugin}'" for plugin in dict.fromkeys(p for p, _, _ in extensions))
        raise PluginError(f"the schema of plugin {names} is not a valid XSD: {err}") from None


@cache
def _document(extensions: Extensions) -> etree._Element:
    """The shipped ``scenario.xsd``, each extension's declaration added and referenced from the choice
    of ``<world>``'s elements."""
    root = etree.fromstring(resources.files(__package__).joinpath("scenario.xsd").read_bytes())
    world = root.find(f"{{{XS}}}element[@name='world']")
    choice = world.find(f".//{{{XS}}}choice")
    for plugin, tag, text in extensions:
        for declaration in _declarations(plugin, tag, text):
            root.append(declaration)
        etree.SubElement(choice, f"{{{XS}}}element", ref=tag)
    return root


def _declarations(plugin: str, tag: str, text: str) -> list[etree._Element]:
    """A plugin's XSD: an ``<xs:schema>`` document, or its declarations alone (``<xs:element
    name="tag">…``, the ``xs`` prefix then bound for them); refused unless it declares ``tag``."""
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False)
    try:
        holder = etree.fromstring(text.encode(), parser)
    except etree.XMLSyntaxError:
        holder = None
    if holder is None or holder.tag != f"{{{XS}}}schema":
        body = re.sub(r"\A\s*<\?xml[^>]*\?>", "", text)
        try:
            holder = etree.fromstring(f'<xs:schema xmlns:xs="{XS}">{body}</xs:schema>'.encode(), parser)
        except etree.XMLSyntaxError as err:
            raise PluginError(f"plugin '{plugin}': the schema of <{tag}> is not XML: {err.msg}") from None
    found = [e for e in holder if isinstance(e.tag, str)]
    if not any(e.tag == f"{{{XS}}}element" and e.get("name") == tag for e in found):
        raise PluginError(f"plugin '{plugin}': the schema of <{tag}> declares no <xs:element name=\"{tag}\">")
    return found


@cache
def _schema_attributes(extensions: Extensions = ()) -> dict[str, tuple[str, ...]]:
    """Element name to its attribute names, read from the schema, for "did you mean" hints."""
    return {e.get("name"): tuple(a.get("name") for a in e.iter(f"{{{XS}}}attribute"))
            for e in _document(extensions).iter(f"{{{XS}}}element") if e.get("name")}


_SCHEMA_MESSAGE = re.compile(r"Element '([^']+)'(?:, attribute '([^']+)')?: (.*?)\.?$")


def schema_error(source: Source, entry, extensions: Extensions = ()) -> ScenarioError:
    """The first schema violation as ``path:line:col``, in our words where libxml2's are clumsy."""
    elem = element_at(source.root, entry.path or "")
    elem = source.root if elem is None else elem
    m = _SCHEMA_MESSAGE.match(entry.message)
    if not m:
        return ScenarioError(entry.message, source.pos(elem))
    tag, attr, text = m.groups()
    if attr and "is not allowed" in text:
        allowed = _schema_attributes(extensions).get(tag, ())
        return ScenarioError(f"<{tag}> has no attribute '{attr}'", source.pos(elem, attr),
                             did_you_mean(attr, allowed, lambda s: f"'{s}'")
                             or ("its attributes are " + ", ".join(allowed) if allowed else None))
    if text == "This element is not expected" and tag not in _schema_attributes(extensions):
        return ScenarioError(f"<{tag}>: unexpected element", source.pos(elem),
                             'no element of the format or of the scenario\'s plugins; a plugin\'s element needs '
                             'the plugin named: <scenario plugins="…">')
    for pattern, replacement in _REWORDINGS:
        text = pattern.sub(replacement, text)
    return ScenarioError(f"<{tag}>{f' {attr}' if attr else ''}: {text}", source.pos(elem, attr))


_STEP = re.compile(r"([^/\[\]]+)(?:\[([0-9]+)\])?")


def element_at(root: etree._Element, path: str) -> etree._Element | None:
    """The element of libxml2's path ``/scenario/world/obstacle[2]`` (each step a name and its 1-based
    index among its siblings of that name), walked step by step: any name XML allows, even one beyond
    the Basic Multilingual Plane, which lxml's XPath cannot evaluate. None for a path of another shape."""
    steps = [_STEP.fullmatch(step) for step in path.strip("/").split("/")]
    if not steps or None in steps or steps[0][1] != root.tag:
        return None
    elem = root
    for step in steps[1:]:
        named = [child for child in elem if child.tag == step[1]]
        index = int(step[2] or 1) - 1
        if index >= len(named):
            return None
        elem = named[index]
    return elem


def _expected(m: re.Match) -> str:
    what = "missing child element" if m.group(1) else "unexpected element"
    names = [f"<{n.strip()}>" for n in m.group(2).split(",")]
    return f"{what}; expected {'one of ' if len(names) > 1 else ''}{', '.join(names)}"


_REWORDINGS = (
    (re.compile(r"(?:This element is not expected|(Missing child element)\(s\))\. "
                r"Expected is (?:one of )?\( (.*?) \)"), _expected),
    (re.compile(r"\[facet '\w+'\] "), ""),
    (re.compile(r"is not a valid value of the atomic type 'xs:decimal'"), "is not a number"),
    (re.compile(r"is not a valid value of the atomic type 'xs:integer'"), "is not an integer"),
    (re.compile(r"The value '(.*?)' does not match the fixed value constraint '(.*?)'"), r"must be '\2', got '\1'"),
    (re.compile(r"The value '(.*?)' is not an element of the set \{(.*?)\}"), r"'\1' is not one of \2"),
)
