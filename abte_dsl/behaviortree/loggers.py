"""BT.CPP's loggers and Groot2 publisher in ``behaviortreepy``'s API, over :mod:`abte_dsl.runtime.loggers`
and :mod:`abte_dsl.runtime.groot2`."""

from __future__ import annotations

from ..errors import AbteError
from .tree import Tree, _runtime_error


class _Attached:
    """Something that watches a tree while it lives (``_part``, closed when it goes)."""

    _part = None

    def set_enabled(self, enabled: bool) -> None:
        self._part.enabled = bool(enabled)

    def __del__(self) -> None:
        if self._part is not None:
            self._part.close()


class StdCoutLogger(_Attached):
    """BT.CPP's console logger: a line per status change while it lives."""

    def __init__(self, tree: Tree):
        from ..runtime.loggers import StdCoutLogger as Logger

        self._part = Logger(tree._watch)

    def flush(self) -> None:
        self._part.flush()


class FileLogger(StdCoutLogger):
    """BT.CPP's FileLogger2: the ``.btlog`` of the tree's status changes at ``filepath`` while it lives."""

    def __init__(self, tree: Tree, filepath: str):
        from ..runtime.loggers import FileLogger2

        try:
            self._part = FileLogger2(tree._watch, filepath, tree._factory._manifests())
        except AbteError as err:
            raise _runtime_error(err) from None


class Groot2Publisher(_Attached):
    """BT.CPP's Groot2 publisher: Groot2's Monitor connects to ``port`` (requests) and ``port + 1``
    (breakpoint notices), on every interface."""

    def __init__(self, tree: Tree, port: int = 1667):
        from ..runtime.groot2 import Publisher

        try:
            self._part = Publisher(tree._watch, port, tree._factory._manifests(), host="*")
        except AbteError as err:
            raise _runtime_error(err) from None

    def max_heartbeat_delay(self) -> int:
        return self._part.max_heartbeat_delay

    def set_max_heartbeat_delay(self, milliseconds: int) -> None:
        self._part.max_heartbeat_delay = int(milliseconds)
