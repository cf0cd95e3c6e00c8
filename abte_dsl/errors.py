"""One error type for every bad input, rendered gcc-style as ``path:line:col: message (hint)``.

The CLI maps :class:`AbteError` to exit status 2 and prints only its text, so a user's mistake never
shows a traceback. A program tells the inputs apart by subclass, one for each kind of file (the kind of
file its position points into): :class:`GrammarError`, :class:`TreeError` (palettes too, and
:class:`ScriptError`, for a script is part of a tree), :class:`ScenarioError`, and :class:`PacketError`
for the handshake's packets, which have no file. A step every format shares (reading the file, parsing
its XML, BT.CPP's name rule) raises a plain :class:`AbteError`, and the reader of each kind, marked
``@raises(Kind)``, gives it its kind on the way out. A file's several errors are one
:class:`AbteErrors` of the kind they share, so ``except ScenarioError`` catches a scenario with three
errors as it catches one with one.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass


@dataclass(frozen=True, order=True)
class Position:
    """Where something stands in a source file; ``line``/``col`` are 1-based, 0 when unknown."""

    path: str = "<string>"
    line: int = 0
    col: int = 0

    def __str__(self) -> str:
        """``path:line:col``, or just ``path`` for a problem with the file as a whole (gcc's style)."""
        return f"{self.path}:{self.line}:{self.col}" if self.line else self.path


NOWHERE = Position()


class AbteError(Exception):
    """A problem with the user's input: where it is, what is wrong, and what is allowed. ``btcpp`` is
    BehaviorTree.CPP's own text for the same refusal, where it has one (``abte_dsl.behaviortree`` raises
    with it first, as code written against BT.CPP expects)."""

    def __init__(self, message: str, pos: Position = NOWHERE, hint: str | None = None, btcpp: str | None = None):
        super().__init__(message)
        self.message = message
        self.pos = pos
        self.hint = hint
        self.btcpp = btcpp

    @property
    def path(self) -> str:
        """The file the problem is in (or the option, ``<string>`` for text read from a string)."""
        return self.pos.path

    @property
    def line(self) -> int:
        """1-based; 0 when unknown, or for a problem with the file as a whole."""
        return self.pos.line

    @property
    def col(self) -> int:
        """1-based; 0 when unknown."""
        return self.pos.col

    def __str__(self) -> str:
        hint = f" ({self.hint})" if self.hint else ""
        return f"{self.pos}: {self.message}{hint}"

    def as_kind(self, kind: type[AbteError]) -> AbteError:
        """This error if it has a kind (:data:`KINDS`), else its message, position and hint as a ``kind``."""
        return self if isinstance(self, KINDS) else kind(self.message, self.pos, self.hint, self.btcpp)


class GrammarError(AbteError):
    """A grammar file's mistake (GE-style BNF): its syntax, its rules, or what a run cannot use."""


class TreeError(AbteError):
    """A tree file's or a node palette's mistake (BehaviorTree.CPP v4 XML), as BT.CPP refuses it at load."""


class ScriptError(TreeError):
    """A script (BT.CPP's scripting language: a ``Script`` node's code, a ``_skipIf``, ...) that does not
    parse. In a tree, its position is the attribute's and the message names the column in the script;
    read alone, the script is ``<script>`` (a newline in it is a blank, so it may run over lines)."""


class ScenarioError(AbteError):
    """A scenario file's mistake, or one of the options that change a scenario as it is read (``--tasks``)."""


class PacketError(AbteError):
    """A handshake packet that breaks the protocol's rules; a packet has no file, so no position."""


class PluginError(AbteError):
    """A plugin (:mod:`abte_dsl.plugins`) that cannot be found, loaded or used: where it was named
    (a scenario's ``plugins``, ``--plugin``, ``ABTE_PLUGINS``, an entry point), what is wrong."""


KINDS = (GrammarError, TreeError, ScenarioError, PacketError, PluginError)  # ScriptError is a TreeError


EXCERPT = 32  # characters of a file's text an error quotes at the most


def excerpt(text: str, most: int = EXCERPT) -> str:
    """``text`` quoted for a message: at most ``most`` characters of it, escaped where not printable,
    and its length when it was cut. An error names what is wrong, never echoes a whole file (a grammar
    path may name any file: its first token is all an error shows of it)."""
    cut = len(text) > most
    shown = repr(text[:most - 1] + "…" if cut else text)
    return f"{shown} ({len(text)} characters)" if cut else shown


def did_you_mean(word: str, choices, spell=str) -> str | None:
    """A click-style suggestion for a misspelt ``word``, or ``None``."""
    from difflib import get_close_matches

    close = get_close_matches(word, sorted(choices), n=1, cutoff=0.6)
    return f"did you mean {spell(close[0])}?" if close else None


def check_choice(value: str, choices, what: str, spell=lambda s: f"'{s}'"):
    """``value`` if it is one of ``choices`` (an enum's member for a string enum, else the name), or
    ``unknown <what> 'value' (did you mean …?)``, with the choices when nothing is close."""
    if value not in tuple(choices):
        raise AbteError(f"unknown {what} '{value}'",
                        hint=did_you_mean(value, choices, spell) or "one of " + ", ".join(choices))
    return choices(value) if isinstance(choices, type) else value


MAX_SHOWN = 20  # errors of one file shown, as gcc's -fmax-errors


class AbteErrors(AbteError):
    """Every problem found in one file, reported together as a compiler does, in the order of the file.
    :func:`together` makes one of the kind its errors share (a :class:`ScenarioErrors` is a
    :class:`ScenarioError`); its position, message and hint are its first error's."""

    def __init__(self, errors):
        files: dict[str, int] = {}  # an included file's errors stay together, where it was first met
        for e in errors:
            files.setdefault(e.pos.path, len(files))
        self.errors = tuple(sorted(errors, key=lambda e: (files[e.pos.path], e.pos.line, e.pos.col)))
        first = self.errors[0]
        super().__init__(first.message, first.pos, first.hint)
        self.args = (self.errors,)  # what pickling rebuilds it from (a worker process's error)

    def as_kind(self, kind: type[AbteError]) -> AbteError:
        return together(e.as_kind(kind) for e in self.errors)

    def __str__(self) -> str:
        shown = [AbteError.__str__(e) for e in self.errors[:MAX_SHOWN]]
        more = len(self.errors) - MAX_SHOWN
        return "\n".join(shown + ([f"{self.pos.path}: {more} more error{'s' * (more > 1)} not shown"] if more > 0 else []))


class GrammarErrors(AbteErrors, GrammarError):
    """Several errors of one grammar file."""


class TreeErrors(AbteErrors, TreeError):
    """Several errors of one tree file (some may be script errors)."""


class ScriptErrors(AbteErrors, ScriptError):
    """Several script errors of one tree file, and nothing else."""


class ScenarioErrors(AbteErrors, ScenarioError):
    """Several errors of one scenario file."""


# Each file kind's collection, narrower kinds first: a tree's script errors and its other errors are
# TreeErrors. (A packet is refused at its first error.)
COLLECTIONS = ((ScriptError, ScriptErrors), (TreeError, TreeErrors), (GrammarError, GrammarErrors),
               (ScenarioError, ScenarioErrors))


def together(errors: Iterable[AbteError]) -> AbteError:
    """The one error, or all of them as one :class:`AbteErrors` of the narrowest kind they all are
    (a plain :class:`AbteErrors` if they are of different kinds, or of none)."""
    errors = [e for err in errors for e in (err.errors if isinstance(err, AbteErrors) else (err,))]
    if len(errors) == 1:
        return errors[0]
    many = next((many for kind, many in COLLECTIONS if all(isinstance(e, kind) for e in errors)), AbteErrors)
    return many(errors)


def raise_all(errors) -> None:
    """Raise the one error, or all of them together (:func:`together`); nothing when there are none."""
    errors = list(errors)
    if errors:
        raise together(errors)


@contextmanager
def raises(kind: type[AbteError]) -> Iterator[None]:
    """A reader of one kind of file, as a decorator (``@raises(TreeError)``) or a ``with`` block: an error
    without a kind raised inside (a step all formats share: reading the file, parsing its XML, a name
    rule) leaves it as a ``kind``; an error of a kind keeps it (a grammar's, met checking a scenario)."""
    try:
        yield
    except AbteError as err:
        kinded = err.as_kind(kind)
        if kinded is err:
            raise
        raise kinded.with_traceback(err.__traceback__) from None


class Errors(list):
    """The errors of one input found so far. Each check runs through :meth:`attempt`, which keeps its error
    and lets reading go on, so that a file reports all its errors together, as a compiler does."""

    def attempt(self, check, *args, default=None):
        """``check(*args)``, or ``default`` with the error kept."""
        try:
            return check(*args)
        except AbteError as err:
            self.append(err)
        return default

    def raise_all(self) -> None:
        raise_all(self)
