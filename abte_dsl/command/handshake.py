"""The command layer's two roles as resumable steps: what the command tree's auction leaves call.

Auctioneer (the robot that received the tasks)::

    Notify -> ReceiveInformation -> CalculateBid -> AllocateTasks -> ConfirmAllocation

Bidder (every robot, the auctioneer included)::

    ReceiveNotification -> SendInformation -> WaitAllocation

The link loses and doubles packets, so the two packets the auctioneer sends are retransmitted, each at
most ``tries`` times in all, evenly spaced over its window: the TaskInstruction to every robot that has
not replied by the next try (the reply is its acknowledgement), the TaskAppointment to every bidder that
has not acknowledged it with an AppointmentAck. A bidder's mailbox answers each retransmission again
(:meth:`~abte_dsl.command.bus.Mailbox.reply`), since its first answer may be the packet that was lost.

What the auctioneer could not appoint is never silently lost: :meth:`Auctioneer.confirmed` is the
allocation in which the tasks of a bidder that never acknowledged its appointment are unallocated. They
are not sold again to someone else -- the appointment may have arrived and only every acknowledgement been
lost, and then the bidder holds them -- so no task is ever held by two robots.

Every step returns a runtime :class:`~abte_dsl.runtime.Status`. A blocking step (ReceiveNotification,
ReceiveInformation, WaitAllocation, ConfirmAllocation) never blocks: it returns RUNNING until its packets
are in the mailbox or its deadline passes, and ``wake_at()`` tells the tick loop when waiting stops being
useful or the next try is due, so the loop sleeps on the mailbox (threaded bus) or jumps the clock
(simulated bus) instead of spinning. The command tree's leaves are these methods themselves (see
:mod:`abte_dsl.command.layer`).

The auctioneer sorts the replies into team order before the auction, so the arrival order -- which threads
make random -- never changes the allocation: both buses give the same result.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ..runtime import Status
from .auction import Allocation, Assignment, Order, auction
from .bus import Mailbox
from .protocol import (AppointmentAck, CapabilityInstruction, RobotState, TaskAppointment, TaskInstruction,
                       TaskSpec)

log = logging.getLogger(__name__)

TI, CI, TA, ACK = TaskInstruction.kind, CapabilityInstruction.kind, TaskAppointment.kind, AppointmentAck.kind


@dataclass(frozen=True)
class HandshakeConfig:
    """Auction order, the two waits in bus seconds (replies after Notify, then the appointment), how
    many times in all each of the auctioneer's packets may be sent to a robot that has not answered, and
    whether the allocation keeps every bid (robots x tasks of them) or only each round's summary."""

    order: str = Order.PRIORITY
    reply_timeout: float = 1.0
    appoint_timeout: float = 1.0
    tries: int = 10
    bids: bool = False

    def __post_init__(self) -> None:
        if isinstance(self.tries, bool) or not isinstance(self.tries, int) or self.tries < 1:
            raise ValueError(f"tries must be a whole number >= 1, not {self.tries!r}")


class Retries:
    """A retransmission schedule: after the first send at ``start``, ``tries - 1`` more, one per ``interval``."""

    def __init__(self, start: float, interval: float, tries: int):
        self.next_at, self.interval, self.left = start + interval, interval, tries - 1
        self.attempt = 1

    def due(self, now: float) -> bool:
        """True (and the attempt counted) when the next retransmission is due."""
        if self.left <= 0 or now < self.next_at:
            return False
        self.left, self.attempt, self.next_at = self.left - 1, self.attempt + 1, self.next_at + self.interval
        return True

    def wake_at(self) -> float:
        return self.next_at if self.left > 0 else math.inf


class Auctioneer:
    """The auctioneer's steps for one auction (one object per auction id)."""

    def __init__(self, mailbox: Mailbox, auction_id: str, team: Sequence[str], tasks: Sequence[TaskSpec],
                 config: HandshakeConfig = HandshakeConfig()):
        self.mailbox, self.auction_id, self.config = mailbox, auction_id, config
        self.team, self.tasks = tuple(team), tuple(tasks)
        self.states: dict[str, RobotState] = {}
        self.acknowledged: set[str] = set()
        self.reply_by = self.appoint_by = math.inf
        self.allocation: Allocation | None = None
        self._instruction: TaskInstruction | None = None
        self._appointment: TaskAppointment | None = None
        self._retries: Retries | None = None  # of the packet being waited on, None when not waiting
        self._until = math.inf

    def notify(self) -> Status:
        """Open the door for replies, then broadcast the tasks (in that order, so no fast reply is late)."""
        now = self.mailbox.now()
        self.reply_by = now + self.config.reply_timeout
        self.appoint_by = self.reply_by + self.config.appoint_timeout
        self.mailbox.expect(CI, self.auction_id, self.team, self.reply_by)
        self._wait(now, self.reply_by, self.config.reply_timeout)
        self._instruction = TaskInstruction(self.auction_id, self.mailbox.robot, self.tasks, self.reply_by,
                                            self.appoint_by)
        self.mailbox.broadcast(self._instruction)
        return Status.SUCCESS

    def receive_information(self) -> Status:
        """RUNNING until every robot of the team replied or the reply deadline passed; then SUCCESS.

        While it waits, the instruction goes again to the robots that have not replied, when a try is due.
        """
        self._collect()
        silent = [r for r in self.team if r not in self.states]
        if silent and self.mailbox.now() < self.reply_by:
            self._resend(self._instruction, silent)
            return Status.RUNNING
        self.mailbox.close(CI)  # close, then drain: a reply admitted just before closing still counts
        self._collect()
        self._retries = None
        missing = [r for r in self.team if r not in self.states]
        if missing:
            log.info("auction %s: no reply from %s by %.6g", self.auction_id, ", ".join(missing), self.reply_by)
        return Status.SUCCESS

    def _collect(self) -> None:
        for packet in self.mailbox.take_all(CI):
            self.states[packet.sender] = packet.state

    def calculate_bid(self) -> Status:
        """Run the SSI auction over the states received, in team order."""
        states = [self.states[r] for r in self.team if r in self.states]
        self.allocation = auction(states, self.tasks, self.config.order, self.config.bids)
        return Status.SUCCESS

    def allocate_tasks(self) -> Status:
        """Broadcast the appointment (task ids per robot, in execution order); every bidder must acknowledge it."""
        plan = self.allocation.plan()
        assignments = tuple((r, plan.get(r, ())) for r in self.team)
        unallocated = tuple(t.id for t in self.allocation.unallocated)
        self._appointment = TaskAppointment(self.auction_id, self.mailbox.robot, assignments, unallocated)
        self.mailbox.expect(ACK, self.auction_id, tuple(self.states), self.appoint_by)
        self._wait(self.mailbox.now(), self.appoint_by, self.config.appoint_timeout)
        self.mailbox.broadcast(self._appointment)
        return Status.SUCCESS

    def confirm_allocation(self) -> Status:
        """RUNNING until every bidder acknowledged the appointment or its deadline passed; then SUCCESS.

        While it waits, the appointment goes again to the bidders that have not acknowledged, when a try is
        due. SUCCESS either way: what stayed unacknowledged is reported by :meth:`confirmed`.
        """
        self._collect_acks()
        if self.unacknowledged and self.mailbox.now() < self.appoint_by:
            self._resend(self._appointment, self.unacknowledged)
            return Status.RUNNING
        self.mailbox.close(ACK)
        self._collect_acks()
        self._retries = None
        if self.unacknowledged:
            log.info("auction %s: %s never acknowledged the appointment", self.auction_id,
                     ", ".join(self.unacknowledged))
        return Status.SUCCESS

    def _collect_acks(self) -> None:
        self.acknowledged.update(packet.sender for packet in self.mailbox.take_all(ACK))

    @property
    def unacknowledged(self) -> tuple[str, ...]:
        """The bidders (team order) whose acknowledgement of the appointment has not arrived."""
        return tuple(r for r in self.team if r in self.states and r not in self.acknowledged)

    def confirmed(self) -> Allocation | None:
        """The allocation with the tasks of every unacknowledged bidder moved to the unallocated ones."""
        silent = set(self.unacknowledged)
        if self.allocation is None or not silent:
            return self.allocation
        kept = tuple(Assignment(a.robot, a.type, () if a.robot in silent else a.tasks)
                     for a in self.allocation.assignments)
        lost = tuple(t for a in self.allocation.assignments if a.robot in silent for t in a.tasks)
        return Allocation(self.allocation.order, kept, self.allocation.unallocated + lost, self.allocation.rounds)

    def _wait(self, now: float, until: float, window: float) -> None:
        self._until = until
        self._retries = Retries(now, window / self.config.tries, self.config.tries)

    def _resend(self, packet: TaskInstruction | TaskAppointment, robots: Sequence[str]) -> None:
        if self._retries.due(self.mailbox.now()):
            again = dataclasses.replace(packet, attempt=self._retries.attempt)
            for robot in robots:
                self.mailbox.send(robot, again)

    def wake_at(self) -> float:
        return math.inf if self._retries is None else min(self._until, self._retries.wake_at())


class Bidder:
    """A bidder's steps; it starts listening for a TaskInstruction as soon as it is made."""

    def __init__(self, mailbox: Mailbox, state: RobotState | Callable[[], RobotState],
                 listen_until: float = math.inf):
        self.mailbox = mailbox
        self._state = state if callable(state) else (lambda: state)
        self.instruction: TaskInstruction | None = None
        self.appointment: TaskAppointment | None = None
        self.tasks: tuple[TaskSpec, ...] | None = None
        self.listen(listen_until)

    def listen(self, until: float = math.inf) -> None:
        """(Re)start waiting for a new auction, e.g. a re-auction after a robot died."""
        self.listen_until = until
        self.instruction = self.appointment = self.tasks = None
        self.mailbox.expect(TI, None, None, until)

    def receive_notification(self) -> Status:
        """RUNNING until a TaskInstruction arrives (SUCCESS) or listening times out (FAILURE)."""
        packet = self.mailbox.take(TI)
        if packet is None and self.mailbox.now() < self.listen_until:
            return Status.RUNNING
        self.mailbox.close(TI)
        packet = packet or self.mailbox.take(TI)
        if packet is None:
            return Status.FAILURE
        self.instruction = packet
        self.mailbox.expect(TA, packet.auction, (packet.sender,), packet.appoint_by)
        return Status.SUCCESS

    def send_information(self) -> Status:
        """Report this robot's state ``S_i`` to the auctioneer."""
        info = self.instruction
        self.mailbox.reply(info, CapabilityInstruction(info.auction, self.mailbox.robot, self._state()))
        return Status.SUCCESS

    def wait_allocation(self) -> Status:
        """RUNNING until the appointment arrives (SUCCESS, ``tasks`` set, acknowledged) or its deadline passes
        (FAILURE)."""
        packet = self.mailbox.take(TA)
        if packet is None and self.mailbox.now() < self.instruction.appoint_by:
            return Status.RUNNING
        self.mailbox.close(TA)
        packet = packet or self.mailbox.take(TA)
        if packet is None:
            log.info("%s: no appointment in auction %s", self.mailbox.robot, self.instruction.auction)
            return Status.FAILURE
        self.appointment = packet
        self.tasks = self._resolve(packet.tasks_of(self.mailbox.robot))
        self.appointed(packet)
        self.mailbox.reply(packet, AppointmentAck(packet.auction, self.mailbox.robot))
        return Status.SUCCESS

    def appointed(self, packet: TaskAppointment) -> None:
        """Called once the appointment arrived (``tasks`` set) and before it is acknowledged, so that
        whatever this robot tells others afterwards already counts the tasks as its own."""

    def _resolve(self, ids: Sequence[str]) -> tuple[TaskSpec, ...]:
        found = [(i, self.instruction.task(i)) for i in ids]
        unknown = [i for i, t in found if t is None]
        if unknown:
            log.warning("%s: appointment names unknown tasks %s", self.mailbox.robot, ", ".join(unknown))
        return tuple(t for _, t in found if t is not None)

    def wake_at(self) -> float:
        if self.instruction is None:
            return self.listen_until
        return self.instruction.appoint_by if self.appointment is None else math.inf
