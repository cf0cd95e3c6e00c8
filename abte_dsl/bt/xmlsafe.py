"""Hardened XML reading for every format we load (trees, palettes, scenarios).

lxml is configured to expand no entities, read no DTD and touch no network; a document type
declaration is refused outright, so entity bombs and external entities are errors, not expansions.
Input size is capped, and libxml2's nesting limit turns a 100,000-deep document into a clear error.
lxml knows lines but not columns, so :class:`Source` finds each start tag (and attribute) in the text
to report ``path:line:col``.
"""

from __future__ import annotations

import codecs
import re
from dataclasses import dataclass, field
from pathlib import Path

from lxml import etree

from .. import atomic
from ..errors import AbteError, Position

MAX_BYTES = 16 * 1024 * 1024
MAX_DEPTH = 256  # libxml2's own limit without XML_PARSE_HUGE


def _parser() -> etree.XMLParser:
    return etree.XMLParser(
        resolve_entities=False,
        no_network=True,
        load_dtd=False,
        dtd_validation=False,
        huge_tree=False,
        remove_blank_text=False,
    )


@dataclass
class Source:
    """A parsed XML document that can say where any of its elements stands."""

    root: etree._Element
    path: str
    lines: list[str]
    _columns: dict = field(default_factory=dict, repr=False)
    _code: list[str] = field(default_factory=list, repr=False)  # the lines with comments blanked

    def pos(self, elem: etree._Element, attr: str | None = None) -> Position:
        line, col = self._start(elem)
        if attr is not None:
            found = self._find_attr(line, col, attr)
            if found:
                line, col = found
        return Position(self.path, line, col)

    def _start(self, elem) -> tuple[int, int]:
        if not self._columns:
            self._index()
        return self._columns.get(elem, (elem.sourceline or 0, 0))

    def _index(self) -> None:
        """Walk start tags in document order with one cursor through the text (tags may span lines)."""
        lines = self._code = _masked(self.lines)
        line, offset = 0, 0
        for elem in self.root.iter():
            if not isinstance(elem.tag, str) or not elem.sourceline:
                continue
            tag = re.compile(r"<" + re.escape(elem.tag) + r"(?=[\s/>]|$)")
            for i in range(line, min(elem.sourceline, len(lines))):
                m = tag.search(lines[i], offset if i == line else 0)
                if m:
                    line, offset = i, m.end()
                    self._columns[elem] = (i + 1, m.start() + 1)
                    break

    def _find_attr(self, line: int, col: int, attr: str) -> tuple[int, int] | None:
        pattern = re.compile(r"(?<![\w:.-])" + re.escape(attr) + r"\s*=")
        start = max(col - 1, 0)
        for i in range(line - 1, min(line + 50, len(self._code))):
            m = pattern.search(self._code[i], start if i == line - 1 else 0)
            if m:
                return i + 1, m.start() + 1
        return None


_HIDDEN = re.compile(r"<!--.*?-->|<!\[CDATA\[.*?\]\]>|<\?.*?\?>", re.S)


def _masked(lines: list[str]) -> list[str]:
    """The text with comments, CDATA and processing instructions blanked out (newlines kept)."""
    text = _HIDDEN.sub(lambda m: re.sub(r"[^\n]", " ", m.group()), "\n".join(lines))
    return text.split("\n")


# a "&" that starts no entity or character reference: tinyxml2 (BT.CPP) reads it as itself
_BARE_AMPERSAND = re.compile(rb"&(?!(?:amp|lt|gt|quot|apos|#[0-9]+|#x[0-9a-fA-F]+);)")


# Byte-order marks, and "<" in UTF-16 or UTF-32 without one (XML 1.0, appendix F), longest first
ENCODINGS = ((codecs.BOM_UTF32_LE, "utf-32"), (codecs.BOM_UTF32_BE, "utf-32"), (b"<\x00\x00\x00", "utf-32-le"),
             (b"\x00\x00\x00<", "utf-32-be"), (codecs.BOM_UTF16_LE, "utf-16"), (codecs.BOM_UTF16_BE, "utf-16"),
             (b"<\x00", "utf-16-le"), (b"\x00<", "utf-16-be"))
_ENCODING_DECL = re.compile(rb"\A(\s*<\?xml[^>]*?)\s+encoding\s*=\s*(?:\"[^\"]*\"|'[^']*')")


def as_utf8(data: bytes, partial: bool = False) -> bytes:
    """``data`` in UTF-8: a UTF-16 or UTF-32 document (by its byte-order mark or its first ``<``) decoded,
    its declaration's encoding dropped, so that every check on the bytes (the DOCTYPE refusal, the columns,
    what kind of file it is) sees the text the parser reads. ``partial``: ``data`` is a file's first bytes."""
    encoding = next((name for mark, name in ENCODINGS if data.startswith(mark)), None)
    if encoding is None:
        return data
    text = codecs.getincrementaldecoder(encoding)("replace").decode(data, final=not partial)
    return _ENCODING_DECL.sub(rb"\1", text.encode("utf-8"), count=1)


def parse_xml(text: str | bytes, path: str = "<string>", tolerant: bool = False) -> Source:
    """Parse ``text`` safely; raise :class:`AbteError` with a position on anything malformed or hostile (a
    plain one: trees, palettes and scenarios are all read here, and each format's reader gives it its kind).
    ``tolerant`` reads a bare ``&`` as tinyxml2 does, as itself (BT.CPP's own tutorials write
    ``code="a && b"``)."""
    data = text.encode("utf-8") if isinstance(text, str) else as_utf8(text)
    original = data
    if tolerant:
        data = _BARE_AMPERSAND.sub(b"&amp;", data)
    if len(data) > MAX_BYTES:
        raise AbteError(f"file is {len(data)} bytes, over the {MAX_BYTES}-byte limit", Position(path, 1, 1))
    doctype = re.search(rb"<!DOCTYPE", data)
    if doctype:
        line = data.count(b"\n", 0, doctype.start()) + 1
        col = doctype.start() - (data.rfind(b"\n", 0, doctype.start()) + 1) + 1
        raise AbteError(
            "document type declarations are not allowed",
            Position(path, line, col),
            "DTDs and entities are disabled so that entity bombs and external entities cannot load",
        )
    try:
        root = etree.fromstring(data, _parser())
    except etree.XMLSyntaxError as err:
        raise _syntax_error(err, path) from None
    return Source(root, path, original.decode("utf-8", errors="replace").splitlines())


def read_xml(path: str | Path, tolerant: bool = False) -> Source:
    """Parse the file ``path`` (a regular file of at most :data:`MAX_BYTES`; FIFOs and devices are refused)."""
    return parse_xml(atomic.read_bytes(path, MAX_BYTES), str(path), tolerant)


def _syntax_error(err: etree.XMLSyntaxError, path: str) -> AbteError:
    line, col = err.position if err.position else (0, 0)
    message = (err.msg or str(err)).split(", line ")[0].strip()
    if "Excessive depth" in message or "depth" in message.lower() and "huge" in message.lower():
        return AbteError(f"elements nested deeper than {MAX_DEPTH} levels", Position(path, line, col),
                         "behavior trees this deep cannot be loaded safely")
    hint = "write & as &amp; (BT.CPP reads a bare & as itself; other XML tools, Groot2 too, refuse it)" \
        if "EntityRef" in message else None
    return AbteError(f"malformed XML: {message}", Position(path, line, col), hint)
