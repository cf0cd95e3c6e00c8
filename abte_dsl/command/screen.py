"""Admission: which packets a robot is waiting for, and the one reason it refuses any other.

A :class:`Screen` is held by each robot's mailbox and sees every packet after :func:`decode`; it adds the
checks that need the robot's own view. A copy of a packet already admitted is a *duplicate* when it is the
same attempt (the bus doubled it) and *retransmitted* when it is a later attempt (the sender did not hear
an answer): the mailbox answers the latter again, since the first answer may have been lost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .protocol import Packet, Reason, Rejection, decode


@dataclass(frozen=True, slots=True)
class Expectation:
    """What a robot waits for: one kind, in one auction (None: the first one offered), from whom, until when."""

    kind: str
    auction: str | None = None
    senders: frozenset[str] | None = None
    until: float = math.inf


@dataclass
class Screen:
    """One robot's admission rules: which packets it is waiting for, and which it has already seen.

    Not thread-safe on its own; the mailbox calls it under its lock. Checks run in this order, so each
    refused packet has exactly one reason: decode (malformed, version), forged (a sender other than the
    one the bus authenticated), duplicate, retransmitted, then the expectation for its kind (foreign
    auction, unexpected sender, late), then no expectation (late once the robot stopped waiting for that
    kind in that auction, unexpected for a kind it never waited for there, foreign for an auction it does
    not take part in).
    """

    expected: dict[str, Expectation] = field(default_factory=dict)
    seen: set[tuple[str, str, str, int]] = field(default_factory=set)
    admitted: set[tuple[str, str, str]] = field(default_factory=set)
    joined: set[str] = field(default_factory=set)
    closed: set[tuple[str, str]] = field(default_factory=set)

    def expect(self, expectation: Expectation) -> None:
        self.expected[expectation.kind] = expectation
        if expectation.auction is not None:
            self.joined.add(expectation.auction)

    def close(self, kind: str) -> None:
        exp = self.expected.pop(kind, None)
        if exp is not None and exp.auction is not None:
            self.closed.add((kind, exp.auction))

    def admit(self, data: bytes | str, now: float, decoder=decode, sender: str | None = None) -> Packet | Rejection:
        """The packet ``data`` holds if this robot takes it now, else the one reason to refuse it; ``decoder``
        is :func:`~abte_dsl.command.protocol.decode` or a bus's memo of it; ``sender``, when known, is who
        really sent it."""
        packet = decoder(data)
        if isinstance(packet, Rejection):
            return packet
        if sender is not None and packet.sender != sender:
            return Rejection(Reason.FORGED, f"it came from {sender}", packet.kind, packet.auction, packet.sender)
        refusal = self._refusal(packet, now)
        if refusal is not None:
            return Rejection(refusal[0], refusal[1], packet.kind, packet.auction, packet.sender)
        self._accept(packet)
        return packet

    def _refusal(self, packet: Packet, now: float) -> tuple[Reason, str] | None:
        copy = (packet.kind, packet.auction, packet.sender)
        if (*copy, packet.attempt) in self.seen:
            return Reason.DUPLICATE, "already received"
        if copy in self.admitted:
            self.seen.add((*copy, packet.attempt))
            return Reason.RETRANSMITTED, f"attempt {packet.attempt} of a packet already received"
        exp = self.expected.get(packet.kind)
        if exp is None:
            if (packet.kind, packet.auction) in self.closed:
                return Reason.LATE, f"no longer waiting for {packet.kind}"
            if packet.auction in self.joined:
                return Reason.UNEXPECTED, f"not waiting for {packet.kind}"
            return Reason.FOREIGN, f"not taking part in auction {packet.auction}"
        if exp.auction is not None and packet.auction != exp.auction:
            return Reason.FOREIGN, f"taking part in auction {exp.auction}"
        if exp.senders is not None and packet.sender not in exp.senders:
            return Reason.UNEXPECTED, f"{packet.sender} is not in the team"
        if now > exp.until:
            return Reason.LATE, f"arrived at {now:.6g}, deadline {exp.until:.6g}"
        return None

    def _accept(self, packet: Packet) -> None:
        self.seen.add((packet.kind, packet.auction, packet.sender, packet.attempt))
        self.admitted.add((packet.kind, packet.auction, packet.sender))
        self.joined.add(packet.auction)
        exp = self.expected[packet.kind]
        if exp.auction is None:
            self.expected[packet.kind] = Expectation(exp.kind, packet.auction, exp.senders, exp.until)
