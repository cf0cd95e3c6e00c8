"""What a bus does wrong, on purpose: random loss and duplication (seeded), scripted rules, mute robots.

:class:`Faults` is the configuration; :class:`Link` applies it to each packet, one fate per recipient.
A robot's packet to itself never crosses the radio, so no fault touches it: the auctioneer always hears
its own instruction and appointment, as a real robot's loopback does.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

ACTIONS = ("drop", "duplicate", "delay")


@dataclass(frozen=True)
class Rule:
    """A scripted fault: ``action`` applies to packets matching every given field, the first ``times`` times."""

    action: str
    sender: str | None = None
    to: str | None = None
    kind: str | None = None
    delay: float = 0.0
    times: int | None = None

    def __post_init__(self) -> None:
        if self.action not in ACTIONS:
            raise ValueError(f"fault action {self.action!r}, expected one of {', '.join(ACTIONS)}")

    def matches(self, sender: str, to: str, kind: str) -> bool:
        return all(want is None or want == got
                   for want, got in ((self.sender, sender), (self.to, to), (self.kind, kind)))


@dataclass(frozen=True)
class Faults:
    """What the bus does wrong: random loss and duplication (seeded), scripted rules, robots whose sends vanish.

    A ``muted`` robot is the bidder that never replies. Random faults are reproducible on the simulated
    bus; on the threaded bus the draw order follows the threads' interleaving, so exact counts there come
    from rules.
    """

    drop: float = 0.0
    duplicate: float = 0.0
    seed: int = 0
    rules: tuple[Rule, ...] = ()
    muted: frozenset[str] = frozenset()


class Link:
    """The fault model at work: each packet's fate, reproducible from ``faults.seed``.

    Not thread-safe on its own; the bus calls it under its lock.
    """

    def __init__(self, faults: Faults):
        self.faults = faults
        self._rng = random.Random(faults.seed)
        self._rule_uses = [0] * len(faults.rules)

    def fate(self, sender: str, to: str, kind: str) -> list[float]:
        """The extra delays of the copies that reach ``to``: [] lost, [d] one copy, [d, d] duplicated."""
        if sender == to:
            return [0.0]
        if sender in self.faults.muted:
            return []
        copies, delay = self._ruled(sender, to, kind)
        if copies and self.faults.drop and self._rng.random() < self.faults.drop:
            copies = 0
        if copies and self.faults.duplicate and self._rng.random() < self.faults.duplicate:
            copies += 1
        return [delay] * copies

    def _ruled(self, sender: str, to: str, kind: str) -> tuple[int, float]:
        copies, delay = 1, 0.0
        for i, rule in enumerate(self.faults.rules):
            if rule.matches(sender, to, kind) and (rule.times is None or self._rule_uses[i] < rule.times):
                self._rule_uses[i] += 1
                if rule.action == "drop":
                    copies = 0
                elif rule.action == "duplicate":
                    copies += 1 if copies else 0
                else:
                    delay += rule.delay
        return copies, delay
