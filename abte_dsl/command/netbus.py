"""The bus over a network: each robot in its own process, at its own ZeroMQ endpoint.

A :class:`NetBus` is one robot's end of the team's link. It binds a PULL socket at the robot's address and
connects a PUSH socket to every other robot's; a message is two frames, the channel and the payload:

- ``packet``: a handshake packet, the same JSON bytes the other buses carry (:func:`~.protocol.encode`).
  The fault model (:class:`~.faults.Faults`: drop, duplicate, delay, mute) is applied at the sender, per
  recipient, as on the other buses; ``corrupt`` flips one byte of a copy at the sender. On receipt the
  socket refuses anything over :data:`~.protocol.MAX_PACKET_BYTES` and the robot's mailbox screens the
  rest (:class:`~.screen.Screen`), so a malformed packet is counted, never raised.
- ``beat``: a heartbeat, ``{"v": 1, "sender": ..., "seq": n, "phase": ..., "done": [task ids], "late":
  [task ids]}`` (tasks accomplished, and executed after their time limit), checked
  by :func:`read_beat`. A robot not heard for ``deadline`` seconds is dead to its peers (:meth:`NetBus.silent`).

The clock is the wall clock (``time.time``), so the handshake's absolute deadlines mean the same thing in
every process: on one machine exactly, across machines as far as their clocks agree (NTP). Every address is
checked by :func:`check_address`: loopback unless the caller allows others. A receiving thread delivers
packets to the robot's mailbox; it stops, and the sockets close without lingering, on :meth:`NetBus.close`.
"""

from __future__ import annotations

import json
import random
import re
import threading
import time
from collections import Counter
from collections.abc import Iterable, Mapping

import zmq

from ..errors import AbteError
from .bus import ThreadedBus
from .faults import Faults
from .protocol import MAX_PACKET_BYTES, Reason

__all__ = ["Beat", "NetBus", "check_address", "read_beat"]

PACKET, BEAT = b"packet", b"beat"
BEAT_VERSION = 1
MAX_BEAT_BYTES = 64 * 1024
LOOPBACK = ("127.0.0.1", "localhost", "::1", "[::1]")
ADDRESS = re.compile(r"tcp://(?P<host>\[[0-9a-fA-F:]+\]|[A-Za-z0-9.*-]+):(?P<port>\d{1,5})")
POLL_MS = 50  # how often the receiving thread looks whether it should stop


def check_address(text: str, remote: bool = False) -> str:
    """``tcp://HOST:PORT``, or an :class:`AbteError`; a host other than loopback only when ``remote``."""
    match = ADDRESS.fullmatch(text)
    if match is None or not 0 < int(match["port"]) < 65536:
        raise AbteError(f"bus address {text!r}", hint="write tcp://HOST:PORT, e.g. tcp://127.0.0.1:5601")
    if not remote and match["host"] not in LOOPBACK:
        raise AbteError(f"bus address {text} is not on this machine",
                        hint="endpoints bind to loopback unless told otherwise: pass --remote to allow others")
    return text


class Beat(dict):
    """A heartbeat as read from the wire: ``sender``, ``seq``, ``phase``, ``done``, ``late`` (see :func:`read_beat`)."""


def read_beat(data: bytes) -> Beat | str:
    """A heartbeat, or why these bytes are not one (never raises)."""
    if len(data) > MAX_BEAT_BYTES:
        return f"{len(data)} bytes, more than {MAX_BEAT_BYTES}"
    try:
        obj = json.loads(data)
    except (ValueError, RecursionError) as err:
        return f"not JSON: {err}"
    if not isinstance(obj, dict) or set(obj) != {"v", "sender", "seq", "phase", "done", "late"}:
        return "not a heartbeat object (v, sender, seq, phase, done, late)"
    if obj["v"] != BEAT_VERSION:
        return f"heartbeat version {obj['v']!r}, this side speaks {BEAT_VERSION}"
    good = (isinstance(obj["sender"], str) and obj["sender"] and isinstance(obj["phase"], str)
            and isinstance(obj["seq"], int) and not isinstance(obj["seq"], bool) and obj["seq"] >= 0
            and all(isinstance(obj[k], list) and all(isinstance(t, str) and t for t in obj[k]) for k in ("done", "late")))
    return Beat(obj) if good else "a heartbeat field has the wrong type"


class NetBus(ThreadedBus):
    """One robot's end of a ZeroMQ bus: its own mailbox, and every other robot of ``addresses`` reachable.

    ``addresses`` maps each robot (team order) to ``tcp://HOST:PORT``; this robot binds its own, which
    :func:`check_address` accepts only on loopback unless ``remote``. Robots taken off the bus with
    :meth:`leave` (found dead) are skipped by broadcasts.
    """

    def __init__(self, robot: str, addresses: Mapping[str, str], faults: Faults = Faults(), *,
                 corrupt: float = 0.0, deadline: float = 2.0, remote: bool = False):
        super().__init__(faults)
        if robot not in addresses:
            raise AbteError(f"robot {robot} has no bus address", hint="give every robot of the team an address")
        self.robot, self.deadline, self.corrupt = robot, deadline, corrupt
        self.addresses = {r: check_address(a, remote) for r, a in addresses.items()}
        self._gone: set[str] = set()
        self._rng = random.Random(f"{faults.seed}:corrupt:{robot}")
        self._beats: dict[str, tuple[float, Beat]] = {}
        self._refused: Counter[str] = Counter()
        self._sending = threading.Lock()
        self._context = zmq.Context()
        self._inbox = self._socket(zmq.PULL)
        self._inbox.setsockopt(zmq.MAXMSGSIZE, MAX_PACKET_BYTES + 2 * len(PACKET))
        self._inbox.bind(self.addresses[robot])
        self._peers = {r: self._connect(a) for r, a in self.addresses.items() if r != robot}
        self.join(robot)
        self._stop = threading.Event()
        self._receiver = threading.Thread(target=self._receive, daemon=True, name=f"bus-{robot}")
        self._receiver.start()

    def _socket(self, kind: int) -> zmq.Socket:
        sock = self._context.socket(kind)
        sock.setsockopt(zmq.LINGER, 0)
        return sock

    def _connect(self, address: str) -> zmq.Socket:
        sock = self._socket(zmq.PUSH)
        sock.setsockopt(zmq.SNDHWM, 1000)
        sock.connect(address)
        return sock

    # ---- membership and time
    def now(self) -> float:
        return time.time()

    @property
    def members(self) -> tuple[str, ...]:
        return tuple(r for r in self.addresses if r not in self._gone)

    def reaches(self, robot: str) -> bool:
        return robot in self.addresses and robot not in self._gone

    def leave(self, robot: str) -> None:
        self._gone.add(robot)

    # ---- sending
    def schedule(self, to: str, data: bytes, delay: float) -> None:
        if to == self.robot:
            super().schedule(to, data, delay)
            return
        if self.corrupt and self._rng.random() < self.corrupt:
            data = _flip(data, self._rng)
        if delay <= 0:
            self._push(to, PACKET, data)
            return
        timer = threading.Timer(delay, self._push, (to, PACKET, data))
        timer.daemon = True
        with self._lock:
            self._timers.append(timer)
        timer.start()

    def _push(self, to: str, channel: bytes, data: bytes) -> None:
        """Hand two frames to ``to``'s socket; a full queue (a peer gone for long) loses them, never blocks."""
        with self._sending:
            if self._stop.is_set():
                return
            try:
                self._peers[to].send_multipart((channel, data), zmq.NOBLOCK)
            except zmq.Again:
                self._count("dropped")

    def beat(self, seq: int, phase: str, done: Iterable[str] = (), late: Iterable[str] = ()) -> None:
        """Tell every live peer this robot is alive, what it is doing, and which tasks it has finished."""
        data = json.dumps({"v": BEAT_VERSION, "sender": self.robot, "seq": seq, "phase": phase,
                           "done": list(done), "late": list(late)}).encode()
        for to in self.members:
            with self._lock:
                fate = to != self.robot and self._link.fate(self.robot, to, "Heartbeat")
            if fate:
                self._push(to, BEAT, data)

    # ---- receiving
    def _receive(self) -> None:
        while not self._stop.is_set():
            try:
                if not self._inbox.poll(POLL_MS):
                    continue
                frames = self._inbox.recv_multipart(zmq.NOBLOCK)
            except (zmq.Again, zmq.ContextTerminated, zmq.ZMQError):
                continue
            self._arrive(frames)

    def _arrive(self, frames: list[bytes]) -> None:
        if len(frames) == 2 and frames[0] == PACKET:
            self.mailbox(self.robot).deliver(frames[1])
            return
        beat = read_beat(frames[1]) if len(frames) == 2 and frames[0] == BEAT else "not a packet or a heartbeat"
        if isinstance(beat, str):
            self._refused["heartbeat"] += 1
            self.note_rejection(Reason.MALFORMED)
            return
        with self._lock:
            self._beats[beat["sender"]] = (self.now(), beat)

    def heard(self) -> dict[str, Beat]:
        """The latest heartbeat of every robot heard from."""
        with self._lock:
            return {r: beat for r, (_, beat) in self._beats.items()}

    def silent(self, since: float) -> tuple[str, ...]:
        """The live peers (team order) not heard for ``deadline`` seconds, counting from ``since`` for
        those never heard at all."""
        now = self.now()
        with self._lock:
            last = {r: at for r, (at, _) in self._beats.items()}
        return tuple(r for r in self.members
                     if r != self.robot and now - max(last.get(r, since), since) > self.deadline)

    def close(self) -> None:
        """Stop receiving, let delayed packets go, close the sockets (nothing lingers)."""
        self.flush(0.5)
        self._stop.set()
        self._receiver.join(2 * POLL_MS / 1000 + 1.0)
        with self._sending:
            for sock in (self._inbox, *self._peers.values()):
                sock.close(0)
        self._context.term()

    def __enter__(self) -> NetBus:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _flip(data: bytes, rng: random.Random) -> bytes:
    """``data`` with one byte changed: what a bad link does to a packet."""
    i = rng.randrange(len(data))
    return data[:i] + bytes([data[i] ^ 0x5A]) + data[i + 1:]
