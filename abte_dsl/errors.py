"""One error type for every bad input, rendered gcc-style as ``path:line:col: message (hint)``.

The CLI maps :class:`AbteError` to exit status 2 and prints only its text, so a user's mistake never
shows a traceback.
"""

from __future__ import annotations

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
    """A problem with the user's input: where it is, what is wrong, and what is allowed."""

    def __init__(self, message: str, pos: Position = NOWHERE, hint: str | None = None):
        super().__init__(message)
        self.message = message
        self.pos = pos
        self.hint = hint

    def __str__(self) -> str:
        hint = f" ({self.hint})" if self.hint else ""
        return f"{self.pos}: {self.message}{hint}"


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
    """Every problem found in one file, reported together as a compiler does, in the order of the file."""

    def __init__(self, errors):
        files: dict[str, int] = {}  # an included file's errors stay together, where it was first met
        for e in errors:
            files.setdefault(e.pos.path, len(files))
        self.errors = tuple(sorted(errors, key=lambda e: (files[e.pos.path], e.pos.line, e.pos.col)))
        first = self.errors[0]
        super().__init__(first.message, first.pos, first.hint)

    def __str__(self) -> str:
        shown = [AbteError.__str__(e) for e in self.errors[:MAX_SHOWN]]
        more = len(self.errors) - MAX_SHOWN
        return "\n".join(shown + ([f"{self.pos.path}: {more} more error{'s' * (more > 1)} not shown"] if more > 0 else []))


def raise_all(errors) -> None:
    """Raise the one error, or all of them together; nothing when there are none."""
    errors = [e for err in errors for e in (err.errors if isinstance(err, AbteErrors) else (err,))]
    if len(errors) == 1:
        raise errors[0]
    if errors:
        raise AbteErrors(errors)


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
