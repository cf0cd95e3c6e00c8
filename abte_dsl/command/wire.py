"""What crosses the network between robots, and what a robot checks before it believes any of it.

Every message is three ZeroMQ frames on a CURVE-encrypted connection (:mod:`.netbus`):

- the channel: ``packet`` (a handshake packet, :func:`~.protocol.encode`'s JSON) or ``beat`` (a heartbeat);
- the envelope, 24 bytes: the mission's epoch (16 bytes, made afresh for every mission) and the sender's
  sequence number (8 bytes, big-endian), which grows by one with every message the sender sends;
- the payload.

The sender of a message is the robot whose key authenticated the connection it came on (the ZAP
handler's ``User-Id``), never a name the payload declares. :class:`Guard` then refuses, before any
parsing, a message of another mission's epoch or with a sequence number not above the last one
admitted from that sender (``replayed``: a copy, or an old message sent again), and a sender over its
rate (``flood``: a token bucket per sender, in messages and in bytes), so one robot gone wrong can
neither replay the past nor drown the others' heartbeats.

A heartbeat (:func:`read_beat`) is compact JSON: ``{"v": 2, "at", "phase", "held", "done", "late",
"acks", "dead", "auction"}``: when it was sent (wall clock), what the robot is doing, the tasks it holds,
has accomplished and has executed late, for every peer it hears the ``at`` of the latest heartbeat it
received from it (the acknowledgements a lease is made of: :mod:`abte_dsl.team.watch`), the robots it
found dead, and the highest auction number it knows.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass

from .protocol import Reason

PACKET, BEAT = b"packet", b"beat"
CHANNELS = (PACKET, BEAT)
EPOCH_BYTES = 16
HEAD_BYTES = EPOCH_BYTES + 8
BEAT_VERSION = 2
MAX_BEAT_BYTES = 64 * 1024


def envelope(epoch: bytes, seq: int) -> bytes:
    """The second frame of a message: the mission's epoch and the sender's sequence number."""
    return epoch + seq.to_bytes(8, "big")


def read_envelope(head: bytes) -> tuple[bytes, int] | None:
    """(epoch, sequence number), or None for a frame that is not an envelope."""
    if len(head) != HEAD_BYTES:
        return None
    return head[:EPOCH_BYTES], int.from_bytes(head[EPOCH_BYTES:], "big")


def parse_epoch(text: str) -> bytes:
    """A mission epoch from its hex form (32 hex digits), or ValueError."""
    epoch = bytes.fromhex(text)
    if len(epoch) != EPOCH_BYTES:
        raise ValueError(f"an epoch is {EPOCH_BYTES} bytes ({2 * EPOCH_BYTES} hex digits)")
    return epoch


def new_epoch() -> bytes:
    import secrets

    return secrets.token_bytes(EPOCH_BYTES)


# ------------------------------------------------------------------------------------------ admission

@dataclass(frozen=True)
class Limits:
    """What one sender may cost a robot: messages and bytes per second (token buckets with these bursts),
    and how many messages may wait in the socket per connection (ZeroMQ's receive high-water mark)."""

    rate: float = 200.0
    burst: float = 400.0
    byte_rate: float = 16 * 1024 * 1024
    byte_burst: float = 32 * 1024 * 1024
    queue: int = 100


class _Bucket:
    """A token bucket: ``rate`` tokens a second, at most ``burst`` saved up."""

    __slots__ = ("rate", "burst", "tokens", "at")

    def __init__(self, rate: float, burst: float, now: float):
        self.rate, self.burst, self.tokens, self.at = rate, burst, burst, now

    def take(self, amount: float, now: float) -> bool:
        self.tokens = min(self.burst, self.tokens + (now - self.at) * self.rate)
        self.at = now
        if self.tokens < amount:
            return False
        self.tokens -= amount
        return True


class Guard:
    """One robot's checks on authenticated messages, per sender: epoch, sequence, rate. Not thread-safe:
    the receiving thread alone calls it."""

    def __init__(self, epoch: bytes, limits: Limits = Limits(), clock=time.monotonic):
        self.epoch, self.limits, self.clock = epoch, limits, clock
        self.last: dict[str, int] = {}
        self._buckets: dict[str, tuple[_Bucket, _Bucket]] = {}

    def check(self, sender: str, frames: list[bytes]) -> tuple[Reason, str] | None:
        """Why this message from ``sender`` is refused, or None to admit it (its sequence number is then
        the last one seen from ``sender``)."""
        if len(frames) != 3 or frames[0] not in CHANNELS:
            return Reason.MALFORMED, "not a packet or a heartbeat (channel, envelope, payload)"
        head = read_envelope(frames[1])
        if head is None:
            return Reason.MALFORMED, f"an envelope of {len(frames[1])} bytes, not {HEAD_BYTES}"
        epoch, seq = head
        if epoch != self.epoch:  # before the rate: a robot left over from another mission spends nothing of this one's
            return Reason.REPLAYED, "from another mission (epoch)"
        if not self._afford(sender, sum(len(f) for f in frames)):
            return Reason.FLOOD, f"over the rate of {self.limits.rate:g} messages or " \
                                 f"{self.limits.byte_rate / 2 ** 20:g} MiB a second"
        if seq <= self.last.get(sender, 0):
            return Reason.REPLAYED, f"sequence number {seq}, already past {self.last[sender]}"
        self.last[sender] = seq
        return None

    def _afford(self, sender: str, size: int) -> bool:
        now = self.clock()
        buckets = self._buckets.get(sender)
        if buckets is None:
            lim = self.limits
            buckets = self._buckets[sender] = (_Bucket(lim.rate, lim.burst, now),
                                               _Bucket(lim.byte_rate, lim.byte_burst, now))
        messages, volume = buckets
        return messages.take(1, now) and volume.take(size, now)


# ------------------------------------------------------------------------------------------ heartbeats

class Beat(dict):
    """A heartbeat as read from the wire (see the module docstring); its sender is the authenticated one."""


def _names(value) -> bool:
    return isinstance(value, list) and all(isinstance(t, str) and t for t in value)


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


BEAT_FIELDS = {
    "v": lambda v: v == BEAT_VERSION,
    "at": _number,
    "phase": lambda v: isinstance(v, str) and bool(v),
    "held": _names, "done": _names, "late": _names, "dead": _names,
    "acks": lambda v: isinstance(v, dict) and all(isinstance(k, str) and _number(t) for k, t in v.items()),
    "auction": lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 0,
}


def beat_bytes(fields: Mapping) -> bytes:
    """A heartbeat's payload: ``fields`` (every one of :data:`BEAT_FIELDS` but ``v``) as compact JSON."""
    return json.dumps({"v": BEAT_VERSION, **fields}, separators=(",", ":"), allow_nan=False).encode()


def read_beat(data: bytes) -> Beat | str:
    """A heartbeat, or why these bytes are not one (never raises; the reason never quotes the bytes)."""
    if len(data) > MAX_BEAT_BYTES:
        return f"{len(data)} bytes, more than {MAX_BEAT_BYTES}"
    try:
        obj = json.loads(data)
    except (ValueError, RecursionError) as err:
        return f"not JSON ({type(err).__name__})"
    if not isinstance(obj, dict) or set(obj) != set(BEAT_FIELDS):
        return f"not a heartbeat object ({', '.join(BEAT_FIELDS)})"
    if obj["v"] != BEAT_VERSION:
        return f"heartbeat version {str(obj['v'])[:20]}, this side speaks {BEAT_VERSION}"
    bad = [name for name, ok in BEAT_FIELDS.items() if not ok(obj[name])]
    return f"heartbeat field {bad[0]} has the wrong type" if bad else Beat(obj)
