"""BT.CPP's status-change loggers over a watched tree (:class:`~.observe.Watch`): the FileLogger2, whose
``.btlog`` Groot2 replays (:mod:`.btlog`), and the console logger (``StdCoutLogger``).

Like BT.CPP's ``StatusChangeLogger``, each subscribes to every node when it is made, reports every change
(to IDLE too) while enabled, and stops when closed. :class:`Recording` keeps a FileLogger2's bytes in
memory, for a run that writes its files afterwards.
"""

from __future__ import annotations

import sys
from pathlib import Path

from lxml import etree

from ..errors import AbteError
from .btlog import Transition, header, tree_xml
from .observe import NodeInfo, Watch
from .status import Status


class _Logger:
    """Subscribed to ``watch`` from its creation until :meth:`close`."""

    def __init__(self, watch: Watch):
        self.watch, self.enabled = watch, True
        watch.subscribers.append(self._changed)

    def _changed(self, now: float, info: NodeInfo, prev: Status, status: Status) -> None:
        if self.enabled:
            self.callback(now, info, prev, status)

    def callback(self, now: float, info: NodeInfo, prev: Status, status: Status) -> None:
        raise NotImplementedError

    def close(self) -> None:
        if self._changed in self.watch.subscribers:
            self.watch.subscribers.remove(self._changed)


class Recording(_Logger):
    """A FileLogger2 kept in memory: :meth:`data` is the ``.btlog`` so far. ``models`` are the factory's
    (:func:`~.btlog.manifest_elements`); ``canonical`` as for :func:`~.btlog.tree_xml`."""

    def __init__(self, watch: Watch, models: dict[str, etree._Element], canonical: bool = False):
        super().__init__(watch)
        xml = tree_xml(watch, models, canonical)
        self.start = _usec(watch.clock())
        self.head = header(xml, self.start)
        self.records: list[bytes] = []

    def callback(self, now: float, info: NodeInfo, prev: Status, status: Status) -> None:
        self.records.append(Transition(_usec(now) - self.start, info.uid, int(status)).pack())

    def data(self) -> bytes:
        return self.head + b"".join(self.records)


class FileLogger2(Recording):
    """BT.CPP's ``FileLogger2``: the ``.btlog`` at ``path`` (which must end so), written as the tree runs
    (everything is on disk after :meth:`flush` or :meth:`close`)."""

    def __init__(self, watch: Watch, path: str | Path, models: dict[str, etree._Element], canonical: bool = False):
        if Path(path).suffix != ".btlog":
            raise AbteError("FileLogger2: the file extension must be [.btlog]", hint="Groot2 opens .btlog files",
                            btcpp="FileLogger2: the file extension must be [.btlog]")
        super().__init__(watch, models, canonical)
        try:
            self.file = open(path, "wb")  # noqa: SIM115 - open while the logger lives, as BT.CPP keeps it
        except OSError as exc:
            super().close()
            raise AbteError(f"cannot write {path}: {exc.strerror}", btcpp="problem opening file in FileLogger2") from None
        self.file.write(self.head)

    def callback(self, now: float, info: NodeInfo, prev: Status, status: Status) -> None:
        self.file.write(Transition(_usec(now) - self.start, info.uid, int(status)).pack())

    def flush(self) -> None:
        self.file.flush()

    def close(self) -> None:
        super().close()
        if not self.file.closed:
            self.file.close()


_COLOURED = {Status.SUCCESS: "\x1b[32mSUCCESS\x1b[0m", Status.FAILURE: "\x1b[31mFAILURE\x1b[0m",
             Status.RUNNING: "\x1b[33mRUNNING\x1b[0m", Status.SKIPPED: "\x1b[34mSKIPPED\x1b[0m",
             Status.IDLE: "\x1b[36mIDLE\x1b[0m"}


class StdCoutLogger(_Logger):
    """BT.CPP's ``StdCoutLogger``: a line on standard output per change, ``[seconds]: name  PREV -> NEW``
    (the name padded to 25 columns, the statuses in BT.CPP's colours)."""

    def callback(self, now: float, info: NodeInfo, prev: Status, status: Status) -> None:
        pad = " " * (25 - min(25, len(info.name)))
        sys.stdout.write(f"[{now:.3f}]: {info.name}{pad} {_COLOURED[prev]} -> {_COLOURED[status]}\n")
        sys.stdout.flush()

    def flush(self) -> None:
        sys.stdout.flush()


def _usec(seconds: float) -> int:
    return int(round(seconds * 1_000_000))
