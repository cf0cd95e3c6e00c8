"""The command layer's two roles as resumable steps: what the command tree's auction leaves call.

Auctioneer (the robot that received the tasks)::

    Notify -> ReceiveInformation -> CalculateBid -> AllocateTasks

Bidder (every robot, the auctioneer included)::

    ReceiveNotification -> SendInformation -> WaitAllocation

Every step returns a :class:`Status` named as in BT.CPP. A blocking step (ReceiveNotification,
ReceiveInformation, WaitAllocation) never blocks: it returns RUNNING until its packet is in the mailbox or
its deadline passes, and ``wake_at()`` tells the tick loop when waiting stops being useful, so the loop
sleeps on the mailbox (threaded bus) or jumps the clock (simulated bus) instead of spinning. A behavior-tree
leaf is therefore a one-line wrapper: ``tick = lambda: STATUS[role.receive_information()]``.

The auctioneer sorts the replies into team order before the auction, so the arrival order -- which threads
make random -- never changes the allocation: both buses give the same result.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import Enum

from .auction import Allocation, auction
from .bus import Bus, BusStats, Mailbox
from .protocol import CapabilityInstruction, RobotState, TaskAppointment, TaskInstruction, TaskSpec

log = logging.getLogger(__name__)

TI, CI, TA = TaskInstruction.kind, CapabilityInstruction.kind, TaskAppointment.kind


class Status(str, Enum):
    SUCCESS = "SUCCESS"
    FAILURE = "FAILURE"
    RUNNING = "RUNNING"


@dataclass(frozen=True)
class HandshakeConfig:
    """Auction order and the two waits, in bus seconds: replies after Notify, then the appointment."""

    order: str = "priority"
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

    def steps(self) -> tuple[Callable[[], Status], ...]:
        return self.notify, self.receive_information, self.calculate_bid, self.allocate_tasks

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

    def steps(self) -> tuple[Callable[[], Status], ...]:
        return self.receive_notification, self.send_information, self.wait_allocation

    def wake_at(self) -> float:
        if self.instruction is None:
            return self.listen_until
        return self.instruction.appoint_by if self.appointment is None else math.inf


class Steps:
    """A BT.CPP ``Sequence`` over steps: resumes the RUNNING one, stops at the first FAILURE."""

    def __init__(self, steps: Sequence[Callable[[], Status]]):
        self._steps = tuple(steps)
        self._at = 0
        self.status = Status.RUNNING

    def tick(self) -> Status:
        while self.status is Status.RUNNING and self._at < len(self._steps):
            result = self._steps[self._at]()
            if result is Status.RUNNING:
                return result
            if result is Status.FAILURE:
                self.status = Status.FAILURE
            self._at += 1
        if self.status is Status.RUNNING:
            self.status = Status.SUCCESS
        return self.status


class Participant:
    """One robot on the bus: its bidder and, on the auctioneer, the auction -- ticked side by side."""

    def __init__(self, mailbox: Mailbox, bidder: Bidder, auctioneer: Auctioneer | None = None):
        self.mailbox, self.bidder, self.auctioneer = mailbox, bidder, auctioneer
        roles = [r for r in (auctioneer, bidder) if r is not None]
        self._roles = [(role, Steps(role.steps())) for role in roles]

    def tick(self) -> bool:
        results = [seq.tick() for _, seq in self._roles]  # every role, like a Parallel: no short circuit
        return Status.RUNNING not in results

    def wake_at(self) -> float:
        return min(role.wake_at() for role, seq in self._roles if seq.status is Status.RUNNING)

    @property
    def status(self) -> Status:
        return self._roles[-1][1].status


@dataclass(frozen=True)
class HandshakeResult:
    """What one auction over a bus produced: the auctioneer's allocation, what each robot was told, counters."""

    allocation: Allocation | None
    received: dict[str, tuple[TaskSpec, ...] | None]
    unfinished: tuple[str, ...]
    stats: BusStats


def run_handshake(bus: Bus, states: Sequence[RobotState], tasks: Sequence[TaskSpec], auctioneer: str | None = None,
                  config: HandshakeConfig = HandshakeConfig(), auction_id: str = "A1",
                  timeout: float = 10.0) -> HandshakeResult:
    """Every robot in ``states`` (team order) ticks its roles over ``bus`` until the auction is done.

    ``auctioneer`` (default: the first robot) is the one that received the tasks. Robots already on the bus
    keep their mailbox, so a re-auction reuses the bus of the first auction.
    """
    chief = auctioneer or states[0].id
    boxes = {s.id: bus.mailbox(s.id) if s.id in bus.members else bus.join(s.id) for s in states}
    listen = bus.now() + config.reply_timeout
    bidders = {s.id: Bidder(boxes[s.id], s, listen) for s in states}
    boss = Auctioneer(boxes[chief], auction_id, [s.id for s in states], tasks, config)
    robots = [Participant(boxes[s.id], bidders[s.id], boss if s.id == chief else None) for s in states]
    unfinished = bus.run(robots, timeout)
    return HandshakeResult(boss.allocation, {r: b.tasks for r, b in bidders.items()}, unfinished, bus.stats())
