"""The command layer: every robot ticks the same command tree, whose leaves are the handshake steps.

``trees/command.xml`` holds the auctioneer part (CallService -> Notify -> ReceiveInformation ->
CalculateBid -> AllocateTasks -> ConfirmAllocation) and the bidder part (ReceiveNotification -> SendInformation ->
WaitAllocation -> EvolveBehaviors -> the ExecutionBehaviors slot) under one Parallel. Binding those leaves
to a robot's :class:`~abte_dsl.command.handshake.Auctioneer` and :class:`~abte_dsl.command.handshake.Bidder` and ticking the
tree with our runtime is the whole auction: nothing computes the allocation around the trees.

EvolveBehaviors hands the robot's tasks to an ``evolver`` (``evolver(robot_id, tasks) -> Future``) and
returns RUNNING; when ticked again it waits for that future. Every robot receives its appointment in the
same bus instant, so all evolutions are submitted before the first one is awaited and run in parallel.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from concurrent.futures import Future
from dataclasses import dataclass

from .. import runtime
from ..bt.nodes import BUILTINS, Palette
from ..bt.xml import Document
from ..runtime import StatefulLeaf, Status
from .auction import Allocation
from .bus import Bus, BusStats, Mailbox
from .handshake import Auctioneer, Bidder, HandshakeConfig
from .protocol import RobotState, TaskSpec

Evolver = Callable[[str, tuple[TaskSpec, ...]], Future]


class CommandRobot:
    """One robot's command tree on a bus (a bus ``Ticker``): its bidder and, if it received the tasks,
    the auctioneer."""

    def __init__(self, command: Document, palette: Palette, mailbox: Mailbox, bidder: Bidder,
                 auctioneer: Auctioneer | None = None, evolver: Evolver | None = None):
        self.mailbox, self.bidder, self.auctioneer, self.evolver = mailbox, bidder, auctioneer, evolver
        self.evolved = None
        self._job: Future | None = None
        self.tree = runtime.load(command, self.leaves(), palette)
        self.status = Status.IDLE

    def leaves(self) -> dict[str, runtime.Leaf]:
        chief, bidder = self.auctioneer, self.bidder
        absent = lambda: Status.FAILURE  # auctioneer steps on a robot that is not the auctioneer
        return {
            "CallService": lambda: Status.SUCCESS if chief else Status.FAILURE,
            "Notify": chief.notify if chief else absent,
            "ReceiveInformation": chief.receive_information if chief else absent,
            "CalculateBid": chief.calculate_bid if chief else absent,
            "AllocateTasks": chief.allocate_tasks if chief else absent,
            "ConfirmAllocation": chief.confirm_allocation if chief else absent,
            "ReceiveNotification": bidder.receive_notification,
            "SendInformation": bidder.send_information,
            "WaitAllocation": bidder.wait_allocation,
            "EvolveBehaviors": StatefulLeaf(self._start_evolving, self._finish_evolving),
        }

    def _start_evolving(self) -> Status:
        if self.evolver is None or not self.bidder.tasks:
            return Status.SUCCESS
        self._job = self.evolver(self.mailbox.robot, self.bidder.tasks)
        return Status.RUNNING

    def _finish_evolving(self) -> Status:
        self.evolved = self._job.result()
        return Status.SUCCESS

    def tick(self) -> bool:
        """One tick of the command tree; True once it has completed."""
        self.status = self.tree.tick_once()
        return self.status is not Status.RUNNING

    def wake_at(self) -> float:
        roles = [r for r in (self.auctioneer, self.bidder) if r is not None]
        return min((r.wake_at() for r in roles), default=math.inf)

    @property
    def tasks(self) -> tuple[TaskSpec, ...] | None:
        return self.bidder.tasks


@dataclass(frozen=True)
class HandshakeResult:
    """What one auction over a bus produced: the auctioneer's confirmed allocation (tasks of a bidder that
    never acknowledged its appointment are unallocated), what each robot was told, counters, and who the
    auctioneer never heard from: ``silent`` never replied, ``unacknowledged`` bid but never acknowledged."""

    allocation: Allocation | None
    received: dict[str, tuple[TaskSpec, ...] | None]
    unfinished: tuple[str, ...]
    stats: BusStats
    robots: tuple[CommandRobot, ...] = ()
    silent: tuple[str, ...] = ()
    unacknowledged: tuple[str, ...] = ()

    @property
    def evolved(self) -> dict:
        return {r.mailbox.robot: r.evolved for r in self.robots if r.evolved is not None}


def run_handshake(bus: Bus, states: Sequence[RobotState], tasks: Sequence[TaskSpec], auctioneer: str | None = None,
                  config: HandshakeConfig = HandshakeConfig(), auction_id: str = "A1", timeout: float = 10.0, *,
                  command: Document, palette: Palette = BUILTINS, evolver: Evolver | None = None) -> HandshakeResult:
    """Every robot in ``states`` (team order) ticks ``command`` over ``bus`` until the auction is done.

    ``auctioneer`` (default: the first robot) is the one that received the tasks. Robots already on the bus
    keep their mailbox, so a re-auction reuses the bus of the first auction.
    """
    chief = auctioneer or states[0].id
    boxes = {s.id: bus.mailbox(s.id) if s.id in bus.members else bus.join(s.id) for s in states}
    listen = bus.now() + config.reply_timeout
    boss = Auctioneer(boxes[chief], auction_id, [s.id for s in states], tasks, config)
    robots = tuple(CommandRobot(command, palette, boxes[s.id], Bidder(boxes[s.id], s, listen),
                                boss if s.id == chief else None, evolver) for s in states)
    unfinished = bus.run(robots, timeout)
    silent = tuple(r for r in boss.team if r not in boss.states)
    return HandshakeResult(boss.confirmed(), {r.mailbox.robot: r.tasks for r in robots}, unfinished, bus.stats(),
                           robots, silent, boss.unacknowledged)


def team_states(scenario) -> list[RobotState]:
    """Each robot's report ``S_i`` at the start, in team order."""
    return [RobotState(r.id, r.type.name, r.type.speed, r.type.capabilities, r.x, r.y, r.type.energy, r.type.energy,
                       scenario.world.energy_factor) for r in scenario.robots]


def task_specs(scenario, tasks=None) -> list[TaskSpec]:
    """The scenario's tasks (or ``tasks``) as the TaskInstruction carries them."""
    return [TaskSpec(t.id, t.type.name, t.x, t.y, t.type.priority, t.type.time_limit, t.type.energy_rate,
                     t.type.workload) for t in (scenario.tasks if tasks is None else tasks)]


def auction_scenario(scenario, command: Document, palette: Palette, order: str | None = None,
                     evolver: Evolver | None = None, faults=None) -> HandshakeResult:
    """The command layer on a scenario: the first robot receives the tasks, every robot ticks ``command``
    on a simulated-time bus; with an ``evolver`` each robot's EvolveBehaviors runs it."""
    from .bus import Faults, SimulatedBus

    config = HandshakeConfig(order=order or scenario.auction.order, reply_timeout=scenario.auction.reply_timeout,
                             appoint_timeout=scenario.auction.reply_timeout)
    return run_handshake(SimulatedBus(faults or Faults()), team_states(scenario), task_specs(scenario), config=config,
                         timeout=math.inf, command=command, palette=palette, evolver=evolver)


class Reauction:
    """The command layer again, mid-execution: a failed robot's unfinished tasks, or tasks revealed on
    the way (a plugin's hidden victims), are auctioned among the live robots by ticking their command
    trees (auction ids ``A2``, ``A3``, ...), each bidding from where its own remaining tasks leave it.
    Every winner of a failed robot's tasks evolves a new execution tree for its remaining and new tasks;
    the winner of a revealed task keeps its tree, which takes the task as it takes the others. A
    :data:`~abte_dsl.world.loop.Reassign` and a :data:`~abte_dsl.world.loop.Discover` for
    :func:`~abte_dsl.world.simulate.simulate`."""

    def __init__(self, scenario, command: Document, palette: Palette, evolve: Callable, order: str | None = None):
        self.scenario, self.command, self.palette, self.evolve = scenario, command, palette, evolve
        self.order = order or scenario.auction.order
        self.specs: dict[str, TaskSpec] = {}
        self.results: list[tuple[str, HandshakeResult]] = []

    def __call__(self, world, failed: str, left: tuple[str, ...], live: tuple[str, ...]) -> dict:
        pending = {rid: self.remaining(world.agent(rid)) for rid in live}
        won = self.auction(world, failed, left, live, pending)
        return {rid: (ids, self.evolve(rid, tuple(t.id for t in pending[rid]) + ids)) for rid, ids in won.items()}

    def discover(self, world, found: tuple[str, ...], live: tuple[str, ...]) -> dict:
        """The revealed tasks ``found`` auctioned among ``live``: per winner, the task ids it won."""
        return self.auction(world, "", found, live, {rid: self.remaining(world.agent(rid)) for rid in live})

    def auction(self, world, failed: str, tasks: tuple[str, ...], live: tuple[str, ...], pending: dict) -> dict:
        from .auction import advance
        from .bus import SimulatedBus

        states = [advance(current_state(world.agent(rid), self.scenario), pending[rid]) for rid in live]
        config = HandshakeConfig(self.order, self.scenario.auction.reply_timeout, self.scenario.auction.reply_timeout)
        result = run_handshake(SimulatedBus(), states, [self.spec(world, t) for t in tasks], live[0], config,
                               f"A{len(self.results) + 2}", math.inf, command=self.command, palette=self.palette)
        self.results.append((failed, result))
        return {rid: tuple(t.id for t in tasks) for rid, tasks in result.received.items() if tasks}

    def spec(self, world, task_id: str) -> TaskSpec:
        """A task of the world (the scenario's, or one revealed) as the TaskInstruction carries it."""
        if not self.specs:
            self.specs = {t.id: t for t in task_specs(self.scenario, world.tasks)}
        return self.specs[task_id]

    def remaining(self, agent) -> tuple[TaskSpec, ...]:
        return tuple(self.spec(agent.world, agent.world.tasks[t].id) for t in agent.remaining())


def current_state(agent, scenario) -> RobotState:
    """A robot's report ``S_i`` from where it stands now in the world."""
    rt = agent.robot.type
    return RobotState(agent.robot.id, rt.name, rt.speed, rt.capabilities, agent.x, agent.y, agent.energy, rt.energy,
                      scenario.world.energy_factor)
