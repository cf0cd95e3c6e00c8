"""How tinyxml2, BT.CPP's XML library, prints a document: the text BT.CPP writes (``WriteTreeToXML``, which
the FileLogger2's ``.btlog`` and the Groot2 publisher carry) and the lines its load errors name.

BT.CPP checks a file (``VerifyXML``) after printing it with tinyxml2's ``XMLPrinter`` and parsing the print
again, so "Error at line 4" counts lines of that print, not of the file. The print puts each element on a
line of its own, indented four spaces a level, drops the blank text between elements, keeps other text
inline (an element with text keeps its children on the text's line) and writes attribute values with
``& < > " '`` escaped and newlines as they are. :class:`Printer` is ``XMLPrinter``, call for call;
:func:`verify_lines` gives each element of a file read by :mod:`.xmlsafe` the line BT.CPP names.
"""

from __future__ import annotations

import re

from lxml import etree

from .xmlsafe import Source

_ATTRIBUTE = str.maketrans({"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&apos;"})
_TEXT = str.maketrans({"&": "&amp;", "<": "&lt;", ">": "&gt;"})


class Printer:
    """tinyxml2's ``XMLPrinter`` (not compact): ``open``, ``attribute``, ``text``, ``close``, as its
    ``OpenElement``, ``PushAttribute``, ``PushText`` and ``CloseElement``; :attr:`line` is the line the
    last opened element starts on."""

    def __init__(self) -> None:
        self.parts: list[str] = []
        self.depth, self.text_depth = 0, -1
        self.first, self.just_opened = True, False
        self.stack: list[str] = []
        self.newlines = 0  # in what is written so far
        self.line = 1

    def _write(self, text: str) -> None:
        self.parts.append(text)
        self.newlines += text.count("\n")

    def _seal(self) -> None:
        if self.just_opened:
            self.just_opened = False
            self._write(">")

    def _new_line(self) -> None:
        if self.text_depth < 0 and not self.first:
            self._write("\n" + "    " * self.depth)

    def open(self, name: str) -> None:
        self._seal()
        self.stack.append(name)
        self._new_line()
        self.line = self.newlines + 1
        self._write("<" + name)
        self.just_opened, self.first = True, False
        self.depth += 1

    def attribute(self, name: str, value: str) -> None:
        self._write(f' {name}="{value.translate(_ATTRIBUTE)}"')

    def text(self, text: str) -> None:
        self.text_depth = self.depth - 1
        self._seal()
        self._write(text.translate(_TEXT))

    def comment(self, text: str) -> None:
        self._markup(f"<!--{text}-->")

    def declaration(self, text: str) -> None:
        self._markup(f"<?{text}?>")

    def _markup(self, text: str) -> None:
        self._seal()
        self._new_line()
        self.first = False
        self._write(text)

    def close(self) -> None:
        self.depth -= 1
        name = self.stack.pop()
        if self.just_opened:
            self._write("/>")
        else:
            if self.text_depth < 0:
                self._write("\n" + "    " * self.depth)
            self._write(f"</{name}>")
        if self.text_depth == self.depth:
            self.text_depth = -1
        if self.depth == 0:
            self._write("\n")
        self.just_opened = False

    def result(self) -> str:
        return "".join(self.parts)


_DECLARATION = re.compile(r"\A\ufeff?\s*<\?(xml\b.*?)\?>", re.S)
_VALUE = re.compile(r"""=\s*("[^"]*"|'[^']*')""")


def verify_lines(source: Source) -> dict:
    """Each element of ``source`` (the lxml element) to its line in tinyxml2's print of the file, which is
    the line BT.CPP's ``VerifyXML`` names in its errors."""
    printer, lines = Printer(), {}
    declaration = _DECLARATION.match("\n".join(source.lines[:50]))
    if declaration:
        printer.declaration(declaration.group(1))

    def opened(elem) -> None:
        lines[elem] = printer.line
        printer.newlines += _raw_newlines(source, elem)

    for before in reversed(list(source.root.itersiblings(preceding=True))):
        print_element(printer, before)
    print_element(printer, source.root, opened)
    return lines


def print_element(printer: Printer, elem, opened=None) -> None:
    """``elem`` (lxml), its attributes, text and children, as tinyxml2 prints a parsed element;
    ``opened(elem)`` is called after each element's start tag and attributes."""
    if isinstance(elem, etree._Comment):
        printer.comment(elem.text or "")
    elif isinstance(elem, etree._ProcessingInstruction):
        printer.declaration(f"{elem.target} {elem.text or ''}".rstrip())
    else:
        printer.open(elem.tag)
        for key, value in elem.attrib.items():
            printer.attribute(key, value)
        if opened is not None:
            opened(elem)
        if elem.text and elem.text.strip():
            printer.text(elem.text)
        for child in elem:
            print_element(printer, child, opened)
        printer.close()
    if elem.tail and elem.tail.strip() and elem.getparent() is not None:
        printer.text(elem.tail)


def _raw_newlines(source: Source, elem) -> int:
    """Newlines written as they are inside the element's attribute values: lxml reads each as a blank (XML's
    attribute normalisation), tinyxml2 keeps it, so the print has a line more for each."""
    line, col = source.pos(elem).line, source.pos(elem).col
    if not line:
        return 0
    tag = "\n".join(source.lines[line - 1:line + 50])[max(col - 1, 0):]
    end = _tag_end(tag)
    return sum(value.count("\n") for value in _VALUE.findall(tag[:end]))


def _tag_end(text: str) -> int:
    """Where the start tag at the head of ``text`` ends (its ``>`` outside quotes)."""
    quote = None
    for i, c in enumerate(text):
        if quote:
            quote = None if c == quote else quote
        elif c in "'\"":
            quote = c
        elif c == ">":
            return i
    return len(text)
