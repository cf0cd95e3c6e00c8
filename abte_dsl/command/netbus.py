"""The bus over a network: each robot in its own process, at its own ZeroMQ endpoint, trusting no one
without a team key.

A :class:`NetBus` is one robot's end of the team's link. It binds a PULL socket at the robot's address
and connects a PUSH socket to every other robot's, all of them CURVE-encrypted and authenticated
(:mod:`.keys`): the PULL socket is a CURVE server whose ZAP handler admits only the team's public keys
and names the robot each one belongs to, and each PUSH socket is a CURVE client that talks only to the
peer holding the secret key of that peer's public key. A process without a team key, on another host
or on this one, cannot deliver a byte to a robot, nor read one. The handshake failures it causes are
counted (``refused_connections``) and logged a line at most every few seconds.

What crosses the connections is :mod:`.wire`'s: channel, envelope (the mission's epoch, the sender's
sequence number), payload. A message's sender is the robot whose key authenticated it; the
:class:`~.wire.Guard` refuses replays and floods before anything is parsed, the mailbox's screen
refuses a handshake packet that names another sender (``forged``) and the rest of what it refuses on
every bus, and :func:`~.wire.read_beat` checks heartbeats. A refused message is counted (``bus`` in a
robot's part) and logged once per peer per interval with its size and reason (:class:`~.bus.RefusalLog`),
never raised and never quoted in full. The fault model (:class:`~.faults.Faults`: drop, duplicate, delay,
mute) is applied at the sender, per recipient, as on the other buses; ``corrupt`` changes one byte of
a copy's payload at the sender.

The clock is the wall clock (``time.time``), so the handshake's absolute deadlines mean the same thing in
every process: on one machine exactly, across machines as far as their clocks agree (NTP). Every address is
checked by :func:`check_address`: loopback unless the caller allows others. A receiving thread delivers
packets to the robot's mailbox and keeps the latest heartbeat of each peer; it stops, and the sockets
close without lingering, on :meth:`NetBus.close`.
"""

from __future__ import annotations

import logging
import random
import re
import threading
import time
from collections import Counter
from collections.abc import Mapping

import zmq
from zmq.auth.thread import ThreadAuthenticator

from ..errors import AbteError
from .bus import ThreadedBus
from .faults import Faults
from .keys import TeamKeys
from .protocol import MAX_PACKET_BYTES, Reason
from .wire import BEAT, PACKET, Beat, Guard, Limits, beat_bytes, envelope, read_beat

__all__ = ["NetBus", "check_address"]

log = logging.getLogger(__name__)

LOOPBACK = ("127.0.0.1", "localhost", "::1", "[::1]")
ADDRESS = re.compile(r"tcp://(?P<host>\[[0-9a-fA-F:]+\]|[A-Za-z0-9.*-]+):(?P<port>\d{1,5})")
POLL_MS = 50  # how often the receiving thread looks whether it should stop
ZAP_DOMAIN = "abte"
HANDSHAKE_FAILED = zmq.EVENT_HANDSHAKE_FAILED_NO_DETAIL | zmq.EVENT_HANDSHAKE_FAILED_PROTOCOL  # (AUTH: ZAP's)


def check_address(text: str, remote: bool = False) -> str:
    """``tcp://HOST:PORT``, or an :class:`AbteError`; a host other than loopback only when ``remote``."""
    match = ADDRESS.fullmatch(text)
    if match is None or not 0 < int(match["port"]) < 65536:
        raise AbteError(f"bus address {text!r}", hint="write tcp://HOST:PORT, e.g. tcp://127.0.0.1:5601")
    if not remote and match["host"] not in LOOPBACK:
        raise AbteError(f"bus address {text} is not on this machine",
                        hint="endpoints bind to loopback unless told otherwise: pass --remote to allow others")
    return text


class _TeamAuthenticator(ThreadAuthenticator):
    """ZAP for one robot's endpoint: a CURVE client is admitted when its key is a team robot's, and its
    ``User-Id`` is that robot's id; every refusal is counted and reported to ``refused(address)``."""

    def __init__(self, context: zmq.Context, keys: TeamKeys, refused):
        super().__init__(context, log=logging.getLogger("zmq.auth"))
        self.keys, self.refused, self._address = keys, refused, "?"
        self.certs[ZAP_DOMAIN] = {key: True for key in keys.team.values()}

    def curve_user_id(self, client_public_key: bytes) -> str:
        from zmq.utils import z85

        return self.keys.robot_of(z85.encode(client_public_key)) or ""

    async def handle_zap_message(self, msg: list[bytes]) -> None:
        self._address = msg[3].decode("ascii", "replace")[:64] if len(msg) > 3 else "?"
        await super().handle_zap_message(msg)

    def _send_zap_reply(self, request_id, status_code, status_text, user_id="anonymous") -> None:
        if status_code != b"200":
            self.refused(self._address, "its key is not one of the team's")
        super()._send_zap_reply(request_id, status_code, status_text, user_id)


class NetBus(ThreadedBus):
    """One robot's end of a ZeroMQ bus: its own mailbox, and every other robot of ``addresses`` reachable.

    ``addresses`` maps each robot (team order) to ``tcp://HOST:PORT``; this robot binds its own, which
    :func:`check_address` accepts only on loopback unless ``remote``. ``keys`` are this robot's key pair
    and the team's public keys, ``epoch`` the mission's (every robot of one mission has the same).
    Robots taken off the bus with :meth:`leave` (found dead) are skipped by broadcasts, and what they
    send is refused as unexpected; heartbeats still go to them, so that they learn they were left.
    """

    def __init__(self, robot: str, addresses: Mapping[str, str], keys: TeamKeys, epoch: bytes,
                 faults: Faults = Faults(), *, corrupt: float = 0.0, remote: bool = False, limits: Limits = Limits()):
        super().__init__(faults)
        if robot not in addresses:
            raise AbteError(f"robot {robot} has no bus address", hint="give every robot of the team an address")
        missing = [r for r in addresses if r not in keys.team]
        if missing or keys.robot != robot:
            raise AbteError(f"no key for {' '.join(missing) or robot}", hint="every robot of the team needs a key")
        self.robot, self.corrupt, self.keys, self.epoch = robot, corrupt, keys, epoch
        self.addresses = {r: check_address(a, remote) for r, a in addresses.items()}
        self.refused_connections = 0
        self._gone: set[str] = set()
        self._rng = random.Random(f"{faults.seed}:corrupt:{robot}")
        self._beats: dict[str, tuple[float, Beat]] = {}
        self._guard = Guard(epoch, limits)
        self._seq = 0
        self._sending = threading.Lock()
        self._context = zmq.Context()
        self._auth = _TeamAuthenticator(self._context, keys, self._refuse_connection)
        self._auth.start()
        self._inbox = self._server(limits)
        self._monitor = self._inbox.get_monitor_socket(HANDSHAKE_FAILED)
        self._inbox.bind(self.addresses[robot])
        self._peers = {r: self._connect(r, a) for r, a in self.addresses.items() if r != robot}
        self.join(robot)
        self._stop = threading.Event()
        self._receiver = threading.Thread(target=self._receive, daemon=True, name=f"bus-{robot}")
        self._receiver.start()

    def _socket(self, kind: int) -> zmq.Socket:
        sock = self._context.socket(kind)
        sock.setsockopt(zmq.LINGER, 0)
        sock.curve_publickey, sock.curve_secretkey = self.keys.public, self.keys.secret
        return sock

    def _server(self, limits: Limits) -> zmq.Socket:
        sock = self._socket(zmq.PULL)
        sock.curve_server = True
        sock.zap_domain = ZAP_DOMAIN.encode()
        sock.setsockopt(zmq.ZAP_ENFORCE_DOMAIN, 1)  # no ZAP handler, no connection: fail closed
        sock.setsockopt(zmq.MAXMSGSIZE, MAX_PACKET_BYTES + 64)
        sock.setsockopt(zmq.RCVHWM, limits.queue)
        return sock

    def _connect(self, robot: str, address: str) -> zmq.Socket:
        sock = self._socket(zmq.PUSH)
        sock.curve_serverkey = self.keys.team[robot]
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
        """Hand a message to ``to``'s socket, with the next sequence number; a full queue (a peer gone
        for long) loses it, never blocks."""
        with self._sending:
            if self._stop.is_set():
                return
            self._seq += 1
            try:
                self._peers[to].send_multipart((channel, envelope(self.epoch, self._seq), data), zmq.NOBLOCK)
            except zmq.Again:
                self._count("dropped")

    def beat(self, fields: Mapping) -> None:
        """A heartbeat (:func:`~.wire.beat_bytes`) to every other robot, those left too."""
        data = beat_bytes(fields)
        for to in self.addresses:
            with self._lock:
                fate = to != self.robot and self._link.fate(self.robot, to, "Heartbeat")
            if fate:
                self._push(to, BEAT, data)

    # ---- receiving
    def _receive(self) -> None:
        poller = zmq.Poller()
        poller.register(self._inbox, zmq.POLLIN)
        poller.register(self._monitor, zmq.POLLIN)
        while not self._stop.is_set():
            try:
                ready = dict(poller.poll(POLL_MS))
                if self._monitor in ready:
                    self._monitor.recv_multipart(zmq.NOBLOCK)
                    self._refuse_connection("?", "the handshake failed (no team key)")
                if self._inbox in ready:
                    self._arrive(self._inbox.recv_multipart(zmq.NOBLOCK, copy=False))
            except (zmq.Again, zmq.ContextTerminated, zmq.ZMQError):
                continue

    def _arrive(self, frames: list[zmq.Frame]) -> None:
        sender = frames[0].get("User-Id")
        data = [f.bytes for f in frames]
        size = sum(len(d) for d in data)
        if sender not in self.addresses or sender == self.robot:
            self._refuse(sender or "?", Reason.FORGED, "not authenticated as a robot of the team", size)
            return
        refusal = self._guard.check(sender, data)
        if refusal is None and sender in self._gone and data[0] == PACKET:
            refusal = Reason.UNEXPECTED, f"{sender} was found dead"
        if refusal is not None:
            self._refuse(sender, *refusal, size)
        elif data[0] == PACKET:
            self.mailbox(self.robot).deliver(data[2], sender)
        else:
            self._heartbeat(sender, data[2])

    def _heartbeat(self, sender: str, data: bytes) -> None:
        beat = read_beat(data)
        if isinstance(beat, str):
            self._refuse(sender, Reason.MALFORMED, f"heartbeat: {beat}", len(data))
            return
        with self._lock:
            self._beats[sender] = (self.now(), beat)
            self._activity += 1

    def _refuse(self, sender: str, reason: Reason, detail: str, size: int) -> None:
        self.note_rejection(reason)
        self.refusals.note(self.robot, sender, logging.WARNING,
                           f"{self.robot} refused a message from {sender}: {reason.value} ({size} bytes): {detail}")

    def _refuse_connection(self, address: str, why: str) -> None:
        with self._lock:
            self.refused_connections += 1
        self.refusals.note(self.robot, f"connection {address}", logging.WARNING,
                           f"{self.robot} refused a connection from {address}: {why}")

    def heard(self) -> dict[str, tuple[float, Beat]]:
        """The latest heartbeat of every robot heard from, with when it arrived (bus clock)."""
        with self._lock:
            return dict(self._beats)

    def close(self) -> None:
        """Stop receiving, let delayed packets go, close the sockets (nothing lingers)."""
        self.flush(0.5)
        self._stop.set()
        self._receiver.join(2 * POLL_MS / 1000 + 1.0)
        with self._sending:
            self._inbox.disable_monitor()
            for sock in (self._monitor, self._inbox, *self._peers.values()):
                sock.close(0)
        self._auth.stop()
        self._context.term()

    def __enter__(self) -> NetBus:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _flip(data: bytes, rng: random.Random) -> bytes:
    """``data`` with one byte changed: what a bad link does to a packet."""
    i = rng.randrange(len(data))
    return data[:i] + bytes([data[i] ^ 0x5A]) + data[i + 1:]
