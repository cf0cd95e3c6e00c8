"""The page's charts written as SVG text directly: a canvas of elements, linear and log scales with their
ticks, axes, markers and legends.

A page holds a dozen charts, and a plotting library spends most of a chart's time laying out text it is
told the place of anyway; here every place is computed once, so a chart costs a millisecond and the same
data gives the same text. Text stays text (findable, small), sized in points of a 72-dpi canvas.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from html import escape

FONT = "DejaVu Sans, Helvetica, Arial, sans-serif"
CHAR = 0.56  # the mean width of a character, in font sizes: for laying out legends and labels
INK = "#222222"


def number(value: float) -> str:
    """A coordinate, to three decimals without trailing zeros."""
    text = f"{value:.3f}".rstrip("0").rstrip(".")
    return "0" if text == "-0" else text


def points(xy: Iterable[tuple[float, float]]) -> str:
    return " ".join(f"{number(x)},{number(y)}" for x, y in xy)


def attributes(attrs: dict) -> str:
    return "".join(f' {k.rstrip("_").replace("_", "-")}="{escape(str(v))}"' for k, v in attrs.items() if v is not None)


def text_width(text: str, size: float) -> float:
    return CHAR * size * len(text)


class Canvas:
    """SVG elements in drawing order; :meth:`svg` is the document."""

    def __init__(self, width: float, height: float) -> None:
        self.width, self.height, self.parts = width, height, []

    def add(self, tag: str, content: str | None = None, **attrs) -> None:
        """An element; ``stroke_width`` is written ``stroke-width``, ``class_`` ``class``; None is left out."""
        self.parts.append(f"<{tag}{attributes(attrs)}/>" if content is None else
                          f"<{tag}{attributes(attrs)}>{content}</{tag}>")

    def text(self, x: float, y: float, words: str, size: float = 8, anchor: str = "start", colour: str = INK,
             rotate: float | None = None, baseline: str = "middle") -> None:
        turn = f"rotate({number(rotate)} {number(x)} {number(y)})" if rotate else None
        self.add("text", escape(words), x=number(x), y=number(y), font_size=number(size), text_anchor=anchor,
                 dominant_baseline=baseline, fill=colour, transform=turn)

    def line(self, x1: float, y1: float, x2: float, y2: float, colour: str = INK, width: float = 0.8, **style) -> None:
        self.add("line", x1=number(x1), y1=number(y1), x2=number(x2), y2=number(y2), stroke=colour,
                 stroke_width=number(width), **style)

    def polyline(self, xy: Sequence[tuple[float, float]], colour: str, width: float = 1.5, **style) -> None:
        if len(xy) > 1:
            self.add("polyline", points=points(xy), fill="none", stroke=colour, stroke_width=number(width),
                     stroke_linejoin="round", **style)

    def rect(self, x: float, y: float, width: float, height: float, **style) -> None:
        self.add("rect", x=number(x), y=number(y), width=number(width), height=number(height), **style)

    def svg(self) -> str:
        return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{number(self.width)}pt" '
                f'height="{number(self.height)}pt" viewBox="0 0 {number(self.width)} {number(self.height)}" '
                f'font-family="{FONT}">' + "".join(self.parts) + "</svg>")


# ---------------------------------------------------------------------------------------------- scales

@dataclass(frozen=True)
class Scale:
    """Data from ``low`` to ``high`` onto the canvas from ``start`` to ``end`` (``end < start`` for y)."""

    low: float
    high: float
    start: float
    end: float
    log: bool = False

    def __call__(self, value: float) -> float:
        f = math.log10 if self.log else float
        span = f(self.high) - f(self.low)
        return self.start + (f(value) - f(self.low)) / span * (self.end - self.start) if span else self.start

    def ticks(self, integer: bool = False) -> list[float]:
        return log_ticks(self.low, self.high) if self.log else linear_ticks(self.low, self.high, integer)


def padded(values: Iterable[float], log: bool = False, margin: float = 0.05) -> tuple[float, float]:
    """The range of the finite ``values`` (positive ones on a log scale) widened by ``margin`` each side."""
    kept = [v for v in values if math.isfinite(v) and (v > 0 or not log)]
    if not kept:
        return (1.0, 10.0) if log else (0.0, 1.0)
    f, back = (math.log10, lambda v: 10 ** v) if log else (float, float)
    low, high = f(min(kept)), f(max(kept))
    pad = (high - low) * margin if high > low else (0.5 if log else abs(low) * 0.05 or 0.5)  # one value: around it
    return back(low - pad), back(high + pad)


def linear_ticks(low: float, high: float, integer: bool = False, most: int = 6) -> list[float]:
    """Round values from ``low`` to ``high``, at most ``most`` + 1 of them: steps of 1, 2, 2.5 or 5 times a
    power of ten (not 2.5 for integers)."""
    if not high > low:
        return [low]
    raw = (high - low) / most
    scale = 10 ** math.floor(math.log10(raw))
    steps = (1, 2, 5, 10) if integer else (1, 2, 2.5, 5, 10)
    step = next(s * scale for s in steps if s * scale >= raw)
    step = max(step, 1.0) if integer else step
    first, last = math.ceil(low / step - 1e-9), math.floor(high / step + 1e-9)
    return [round(k * step, 12) for k in range(first, last + 1)]


def log_ticks(low: float, high: float) -> list[float]:
    """1, 2 and 5 of each decade from ``low`` to ``high`` (only the 1s where that makes more than ten)."""
    decades = range(math.floor(math.log10(low)), math.ceil(math.log10(high)) + 1)
    for subs in ((1, 2, 5), (1,)):
        found = [m * 10.0 ** d for d in decades for m in subs if low <= m * 10.0 ** d <= high]
        if len(found) <= 10:
            return found
    return found


def label(value: float) -> str:
    return f"{value:g}"


# ---------------------------------------------------------------------------------------------- axes

@dataclass(frozen=True)
class Box:
    """The plotting area: left, top, right, bottom on the canvas."""

    left: float
    top: float
    right: float
    bottom: float


def frame(canvas: Canvas, box: Box) -> None:
    canvas.rect(box.left, box.top, box.right - box.left, box.bottom - box.top, fill="none", stroke=INK,
                stroke_width="0.8")


def x_axis(canvas: Canvas, box: Box, scale: Scale, ticks: Iterable[float], title: str, size: float = 7,
           grid: str | None = None) -> None:
    """Ticks and labels under ``box``, the title below them; ``grid`` colours a line across at each tick."""
    for value in ticks:
        x = scale(value)
        if grid:
            canvas.line(x, box.top, x, box.bottom, grid, 0.8)
        canvas.line(x, box.bottom, x, box.bottom + 3.5)
        canvas.text(x, box.bottom + 5, label(value), size, "middle", baseline="hanging")
    if title:
        canvas.text((box.left + box.right) / 2, box.bottom + 7 + 1.6 * size, title, size + 1, "middle",
                    baseline="hanging")


def y_axis(canvas: Canvas, box: Box, scale: Scale, ticks: Iterable[float], title: str, size: float = 7,
           right: bool = False) -> None:
    """Ticks and labels at the left (or right) of ``box``, the title turned along them."""
    edge, out = (box.right, 1) if right else (box.left, -1)
    widest = 0.0
    for value in ticks:
        y = scale(value)
        canvas.line(edge, y, edge + out * 3.5, y)
        canvas.text(edge + out * 5, y, label(value), size, "start" if right else "end")
        widest = max(widest, text_width(label(value), size))
    if title:
        x = edge + out * (9 + widest + size * 0.6)
        canvas.text(x, (box.top + box.bottom) / 2, title, size + 1, "middle", rotate=90 if right else -90)


# ---------------------------------------------------------------------------------------------- marks

def polygon(corners: int, radius: float, turn: float = 0.0, inner: float | None = None) -> list[tuple[float, float]]:
    """A regular polygon (a star with ``inner`` radius between the corners) around the origin, a corner up."""
    step = math.pi / corners
    where = []
    for k in range(2 * corners if inner else corners):
        r = inner if inner and k % 2 else radius
        angle = -math.pi / 2 + turn + k * (step if inner else 2 * step)
        where.append((r * math.cos(angle), r * math.sin(angle)))
    return where


def cross(radius: float, turn: float = 0.0) -> list[tuple[float, float]]:
    """A plus (``turn`` = 45°: an X) with arms a third of its width."""
    a, b = radius, radius / 3
    arm = [(b, -a), (b, -b), (a, -b), (a, b), (b, b), (b, a), (-b, a), (-b, b), (-a, b), (-a, -b), (-b, -b), (-b, -a)]
    c, s = math.cos(turn), math.sin(turn)
    return [(x * c - y * s, x * s + y * c) for x, y in arm]


SHAPES = {"s": lambda r: polygon(4, r * 1.25, math.pi / 4), "D": lambda r: polygon(4, r * 1.2),
          "d": lambda r: [(0, -r * 1.2), (r * 0.7, 0), (0, r * 1.2), (-r * 0.7, 0)],
          "^": lambda r: polygon(3, r * 1.2), "v": lambda r: polygon(3, r * 1.2, math.pi),
          "<": lambda r: polygon(3, r * 1.2, -math.pi / 2), ">": lambda r: polygon(3, r * 1.2, math.pi / 2),
          "p": lambda r: polygon(5, r * 1.1), "h": lambda r: polygon(6, r * 1.1),
          "*": lambda r: polygon(5, r * 1.35, inner=r * 0.55), "P": lambda r: cross(r * 1.2),
          "X": lambda r: cross(r * 1.3, math.pi / 4), "x": lambda r: cross(r * 1.2, math.pi / 4)}


def marker(canvas: Canvas, shape: str, x: float, y: float, size: float, fill: str, edge: str = "none",
           width: float = 0.8) -> None:
    """A marker of matplotlib's letter ``shape`` (``o``, ``s``, ``D``, ``d``, ``^``, ``v``, ``<``, ``>``,
    ``p``, ``h``, ``*``, ``P``, ``X``, ``x``, ``|``) ``size`` points across, centred at (x, y)."""
    r = size / 2
    if shape == "|":
        canvas.line(x, y - r, x, y + r, fill, width)
    elif shape == "o":
        canvas.add("circle", cx=number(x), cy=number(y), r=number(r), fill=fill, stroke=edge,
                   stroke_width=number(width))
    else:
        canvas.add("polygon", points=points((x + dx, y + dy) for dx, dy in SHAPES[shape](r)), fill=fill,
                   stroke=edge, stroke_width=number(width))


@dataclass(frozen=True)
class Entry:
    """One legend entry: its words and how its key is drawn, ``key(canvas, x, y)`` centred there."""

    words: str
    key: object  # Callable[[Canvas, float, float], None]


def legend_width(entries: Sequence[Entry], columns: int, size: float = 7) -> float:
    return sum(column_widths(entries, columns, size))


def column_widths(entries: Sequence[Entry], columns: int, size: float) -> list[float]:
    """Each legend column's width: its key, its widest words and a gap."""
    return [30 + max(text_width(e.words, size) for e in entries[j::columns]) for j in range(min(columns, len(entries)))]


def legend(canvas: Canvas, entries: Sequence[Entry], x: float, y: float, columns: int, size: float = 7,
           centre: bool = False) -> float:
    """``entries`` in rows of ``columns`` from (x, y) (its top left, or top centre), each key 16 points wide
    before its words; the legend's height."""
    if not entries:
        return 0.0
    widths = column_widths(entries, columns, size)
    starts = [sum(widths[:j]) + (x - sum(widths) / 2 if centre else x) for j in range(len(widths))]
    for i, entry in enumerate(entries):
        cx, cy = starts[i % columns], y + size * 1.5 * (i // columns) + size * 0.75
        entry.key(canvas, cx + 8, cy)
        canvas.text(cx + 19, cy, entry.words, size)
    return math.ceil(len(entries) / columns) * size * 1.5
