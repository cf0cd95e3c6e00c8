"""The command tree's roles as a robot of a real team plays them: on the network bus, watched.

The handshake's steps (:mod:`abte_dsl.command.handshake`) know nothing of deaths or leases; here they
learn: a bidder stops waiting for an auctioneer found dead (the auction then fails for it, and the
orphaned tasks are re-auctioned in standby), an appointment counts as held before it is acknowledged,
and an auctioneer sends its appointment only while it holds its lease (:mod:`.watch`), so an auctioneer
that was paused and found dead cannot hand out tasks someone else is already selling.

``crash`` points are fault injection for tests and drills: the robot kills itself (SIGKILL, as
``kill -9`` would) at that point of its run, after letting what it just sent leave.
"""

from __future__ import annotations

import logging
import math
import os
import signal
import time
from collections.abc import Callable

from ..command.handshake import TA, TI, Auctioneer, Bidder
from ..command.layer import CommandRobot
from ..runtime import Status
from .watch import Watch

log = logging.getLogger(__name__)
EVOLVING_POLL = 0.05  # seconds between looks at an evolution running in its thread, or at the team
CRASH_POINTS = ("joined", "instruction", "appointment", "mission")


def crash(point: str, at: str | None) -> None:
    """Die here (SIGKILL) if ``at`` names this point; what was just sent gets a moment to leave first."""
    if point == at:
        time.sleep(0.3)
        os.kill(os.getpid(), signal.SIGKILL)


class NetRobot(CommandRobot):
    """The command tree on a network bus: EvolveBehaviors stays RUNNING while its evolution's thread works,
    so the auctioneer's branch keeps retransmitting and confirming in real time."""

    def _finish_evolving(self) -> Status:
        return super()._finish_evolving() if self._job.done() else Status.RUNNING

    def wake_at(self) -> float:
        evolving = self._job is not None and self.evolved is None  # done or not: collected at the next tick
        return min(super().wake_at(), self.mailbox.now() + EVOLVING_POLL if evolving else math.inf)


class NetBidder(Bidder):
    """A bidder that gives up on an auctioneer found dead, and holds its tasks before acknowledging them."""

    def __init__(self, mailbox, state, listen_until: float, watch: Watch, chief: str | None,
                 appointed: Callable):
        self.watch, self.chief, self._appointed = watch, chief, appointed
        super().__init__(mailbox, state, listen_until)

    def receive_notification(self) -> Status:
        if self.chief in self.watch.deaths:
            return self._give_up(TI, "the task list")
        return super().receive_notification()

    def wait_allocation(self) -> Status:
        if self.instruction.sender in self.watch.deaths:
            return self._give_up(TA, f"the appointment of {self.instruction.auction}")
        return super().wait_allocation()

    def _give_up(self, kind: str, what: str) -> Status:
        self.mailbox.close(kind)
        log.info("%s: stops waiting for %s: its auctioneer is dead", self.mailbox.robot, what)
        return Status.FAILURE

    def appointed(self, packet) -> None:
        self._appointed(self, packet)

    def wake_at(self) -> float:
        return min(super().wake_at(), self.mailbox.now() + EVOLVING_POLL)


class NetAuctioneer(Auctioneer):
    """An auctioneer that appoints only under its lease, and may be told to crash on the way."""

    def __init__(self, mailbox, auction_id, team, tasks, config, watch: Watch, until: float,
                 crash_at: str | None = None):
        super().__init__(mailbox, auction_id, team, tasks, config)
        self.watch, self.until, self.crash_at = watch, until, crash_at

    def notify(self) -> Status:
        status = super().notify()
        crash("instruction", self.crash_at)
        return status

    def allocate_tasks(self) -> Status:
        if not self.watch.hold_lease(self.until):
            return Status.FAILURE
        if self.crash_at != "appointment":
            return super().allocate_tasks()
        first = next((r for r in self.team if r != self.mailbox.robot), None)
        # half an appointment: to the first bidder alone, then death (this mailbox is never used again)
        self.mailbox.broadcast = lambda packet: self.mailbox.send(first, packet) if first else None
        super().allocate_tasks()
        crash("appointment", self.crash_at)
        return Status.FAILURE

    def wake_at(self) -> float:
        waiting = super().wake_at()
        return waiting if math.isinf(waiting) else min(waiting, self.mailbox.now() + EVOLVING_POLL)
