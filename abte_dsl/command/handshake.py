"""The command layer's two roles as resumable steps: what the command tree's auction leaves call.

Auctioneer (the robot that received the tasks)::

    Notify -> ReceiveInformation -> CalculateBid -> AllocateTasks

Bidder (every robot, the auctioneer included)::

    ReceiveNotification -> SendInformation -> WaitAllocation

Every step returns a runtime :class:`~abte_dsl.runtime.Status`. A blocking step (ReceiveNotification,
ReceiveInformation, WaitAllocation) never blocks: it returns RUNNING until its packet is in the mailbox or
its deadline passes, and ``wake_at()`` tells the tick loop when waiting stops being useful, so the loop
sleeps on the mailbox (threaded bus) or jumps the clock (simulated bus) instead of spinning. The command
tree's leaves are these methods themselves (see :mod:`abte_dsl.command.layer`).

The auctioneer sorts the replies into team order before the auction, so the arrival order -- which threads
make random -- never changes the allocation: both buses give the same result.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ..runtime import Status
from .auction import Allocation, Order, auction
from .bus import Mailbox
from .protocol import CapabilityInstruction, RobotState, TaskAppointment, TaskInstruction, TaskSpec

log = logging.getLogger(__name__)

TI, CI, TA = TaskInstruction.kind, CapabilityInstruction.kind, TaskAppointment.kind


@dataclass(frozen=True)
class HandshakeConfig:
    """Auction order and the two waits, in bus seconds: replies after Notify, then the appointment."""

    order: str = Order.PRIORITY
    reply_timeout: float = 1.0
    appoint_timeout: float = 1.0


class Auctioneer:
    """The auctioneer's steps for one auction (one object per auction id)."""

    def __init__(self, mailbox: Mailbox, auction_id: str, team: Sequence[str], tasks: Sequence[TaskSpec],
                 config: HandshakeConfig = HandshakeConfig()):
        self.mailbox, self.auction_id, self.config = mailbox, auction_id, config
        self.team, self.tasks = tuple(team), tuple(tasks)
        self.states: dict[str, RobotState] = {}
        self.reply_by = self.appoint_by = math.inf
        self.allocation: Allocation | None = None
        self._receiving = False

    def notify(self) -> Status:
        """Open the door for replies, then broadcast the tasks (in that order, so no fast reply is late)."""
        self.reply_by = self.mailbox.now() + self.config.reply_timeout
        self.appoint_by = self.reply_by + self.config.appoint_timeout
        self.mailbox.expect(CI, self.auction_id, self.team, self.reply_by)
        self._receiving = True
        self.mailbox.broadcast(TaskInstruction(self.auction_id, self.mailbox.robot, self.tasks,
                                               self.reply_by, self.appoint_by))
        return Status.SUCCESS

    def receive_information(self) -> Status:
        """RUNNING until every robot of the team replied or the reply deadline passed; then SUCCESS."""
        self._collect()
        if len(self.states) < len(self.team) and self.mailbox.now() < self.reply_by:
            return Status.RUNNING
        self.mailbox.close(CI)  # close, then drain: a reply admitted just before closing still counts
        self._collect()
        self._receiving = False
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
        self.allocation = auction(states, self.tasks, self.config.order)
        return Status.SUCCESS

    def allocate_tasks(self) -> Status:
        """Broadcast the appointment: task ids per robot, in execution order."""
        plan = self.allocation.plan()
        assignments = tuple((r, plan.get(r, ())) for r in self.team)
        unallocated = tuple(t.id for t in self.allocation.unallocated)
        self.mailbox.broadcast(TaskAppointment(self.auction_id, self.mailbox.robot, assignments, unallocated))
        return Status.SUCCESS

    def wake_at(self) -> float:
        return self.reply_by if self._receiving else math.inf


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
        self.mailbox.send(info.sender, CapabilityInstruction(info.auction, self.mailbox.robot, self._state()))
        return Status.SUCCESS

    def wait_allocation(self) -> Status:
        """RUNNING until the appointment arrives (SUCCESS, ``tasks`` set) or its deadline passes (FAILURE)."""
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
        return Status.SUCCESS

    def _resolve(self, ids: Sequence[str]) -> tuple[TaskSpec, ...]:
        known = {t.id: t for t in self.instruction.tasks}
        unknown = [i for i in ids if i not in known]
        if unknown:
            log.warning("%s: appointment names unknown tasks %s", self.mailbox.robot, ", ".join(unknown))
        return tuple(known[i] for i in ids if i in known)

    def wake_at(self) -> float:
        if self.instruction is None:
            return self.listen_until
        return self.instruction.appoint_by if self.appointment is None else math.inf
