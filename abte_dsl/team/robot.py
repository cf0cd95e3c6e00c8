"""One robot of a team as a process: join, auction, evolve, mission, standby, part.

    join:     bind the robot's endpoint, start listening for the task list, start its watch (heartbeats,
              failure detector, lease: :mod:`.watch`)
    auction:  tick the command tree on the network bus until it completes; the robot that received the
              task list (the team's first, unless told otherwise) is the auctioneer, and first waits for
              every peer's heartbeat until the join deadline (who stays silent is absent from the auction);
              a bidder whose auctioneer is found dead stops waiting for it
    evolve:   EvolveBehaviors runs the GE for the robot's tasks in a thread, so the tree keeps answering
              the bus while it evolves; the seed is the run's and the robot id, as in ``abte run``
    mission:  the spliced tree runs in the robot's own copy of the world (with only its own tasks, as the
              allocation gives them: robots with disjoint tasks do not meet in the world), then the
              mission is carried out in wall-clock time, ``pace`` seconds per simulated second, each
              finished task announced in the heartbeats, and only under the robot's lease; a robot found
              dead (a pause, a cut link) keeps what it announced and gives the rest up
    standby:  until every live peer is done and no task is orphaned (held by no live robot, finished by
              nobody): the first live robot in team order re-auctions the orphans among the robots in
              standby through their command trees, the others take part when an instruction comes; a
              winner evolves a tree for all its tasks and carries its mission on. An auctioneer that dies
              before, during or after an auction leaves orphans, and so is replaced by the next robot
    part:     ``<id>.xml`` (final tree), ``<id>.json`` (what it did), ``<id>.log``, each written whole
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from .. import atomic
from ..bt import xml as btxml
from ..bt.splice import splice
from ..command.auction import Allocation
from ..command.faults import Faults
from ..command.handshake import Bidder, HandshakeConfig
from ..command.layer import task_specs, team_states
from ..command.netbus import NetBus
from ..command.protocol import RobotState, TaskInstruction, TaskSpec
from ..errors import AbteError
from ..ge.grammar import Grammar, read_grammar
from ..pipeline import Evolved, Project, evolve_robot, execution
from ..world.events import EXECUTED, Event, Kind, TraceRecord, kind_named
from ..world.options import SimulationOptions
from ..world.scenario import Scenario
from ..world.simulate import SimulationResult, simulate
from .roles import EVOLVING_POLL, NetAuctioneer, NetBidder, NetRobot, crash
from .watch import AUCTION, DONE, EVOLVING, FINISHED, JOINING, MISSION, STANDBY, Watch

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RobotSettings:
    """How one robot takes part: waits (seconds), faults on its sends, the mission's pace, the world run."""

    join_timeout: float = 20.0  # the auctioneer waits this long for every peer's first heartbeat
    deadline: float = 2.0  # a peer not heard for this long is dead
    timeout: float = 600.0  # the whole robot, evolution included
    auctioneer: str | None = None  # the robot that receives the task list (default: the team's first)
    faults: Faults = Faults()
    corrupt: float = 0.0
    pace: float = 0.0  # wall seconds per simulated second of the mission
    remote: bool = False  # let endpoints bind beyond loopback
    simulation: SimulationOptions = SimulationOptions()
    crash_at: str | None = None  # fault injection: die (SIGKILL) at this point (roles.CRASH_POINTS)


@dataclass
class Robot:
    """One robot's run, step by step (the module docstring); :meth:`run` does them all."""

    scenario: Scenario
    project: Project
    id: str
    bus: NetBus
    settings: RobotSettings = RobotSettings()
    tasks: tuple[str, ...] = ()  # the tasks this robot holds, in the order it won them, less those given up
    evolved: Evolved | None = None
    allocation: Allocation | None = None  # the auctioneer's confirmed allocation of A1
    absent: tuple[str, ...] = ()
    appointed: dict = field(default_factory=dict)  # the appointment of A1 as this robot received it
    taken: dict[str, list[str]] = field(default_factory=dict)  # re-auction id -> the tasks this robot won
    abandoned: list[str] = field(default_factory=list)  # held, not done, given up when found dead
    unsold: set[str] = field(default_factory=set)  # tasks an auction found nobody could afford
    sold: dict[str, dict] = field(default_factory=dict)  # re-auction this robot ran -> its plan
    world: SimulationResult | None = None
    grammar: Grammar | None = None  # the scenario's, read here unless given (a team reads it once for all)

    def __post_init__(self) -> None:
        self.team = [r.id for r in self.scenario.robots]
        self.specs = {t.id: t for t in task_specs(self.scenario)}
        self.grammar = self.grammar or read_grammar(self.scenario.grammar)
        self.chief = self.settings.auctioneer or self.team[0]
        self.started = self.bus.now()
        self.watch: Watch | None = None
        self._promised: dict[str, tuple[str, float]] = {}  # task sold here -> (winner, until when)

    @property
    def deadline(self) -> float:
        return self.started + self.settings.timeout

    @property
    def box(self):
        return self.bus.mailbox(self.id)

    # ---- the steps
    def run(self) -> None:
        self.watch = Watch(self.bus, self.team, self.settings.deadline)
        try:
            self.first_auction()
            if self.mission():
                self.standby()
        finally:
            self.watch.phase = FINISHED
            self.watch.stop()

    def first_auction(self) -> None:
        """A1: as auctioneer and bidder, or as bidder alone; then this robot's tasks and evolved tree."""
        listen = self.started + self.settings.join_timeout + self.scenario.auction.reply_timeout
        bidder = self.bidder(listen, self.chief)
        boss = self.wait_for_team() if self.id == self.chief else None
        self.watch.set_phase(AUCTION)
        with ThreadPoolExecutor(1) as pool:
            robot = self.tick(NetRobot(self.project.command, self.project.palette, self.box, bidder, boss,
                                       lambda rid, tasks: self._evolve(pool, tasks)))
        self.allocation = boss.confirmed() if boss else None
        self.evolved = robot.evolved

    def bidder(self, until: float, chief: str | None) -> NetBidder:
        """A bidder listening until ``until``; it gives up when ``chief`` (the expected auctioneer) is dead."""
        return NetBidder(self.box, self.state_now, until, self.watch, chief, self.appointed_to)

    def appointed_to(self, bidder: Bidder, packet) -> None:
        """An appointment arrived: hold its tasks (before the acknowledgement goes), remember the unsold."""
        won = [t.id for t in bidder.tasks or ()]
        self.watch.auction = max(self.watch.auction, auction_number(packet.auction))
        self.unsold |= set(packet.unallocated)
        if packet.auction == "A1" and not self.appointed:
            self.appointed = {"assignments": dict(packet.assignments), "unallocated": list(packet.unallocated)}
        elif won:
            self.taken[packet.auction] = won
        self.tasks += tuple(t for t in won if t not in self.tasks)
        self.watch.hold(won)

    def state_at_start(self) -> RobotState:
        return next(s for s in team_states(self.scenario) if s.id == self.id)

    def wait_for_team(self) -> NetAuctioneer:
        """The auctioneer's join: every peer heard, or the join deadline; who is silent is absent."""
        until = self.started + self.settings.join_timeout
        while self.bus.now() < until and len(self.bus.heard()) < len(self.team) - 1:
            time.sleep(EVOLVING_POLL)
        heard = self.bus.heard()
        self.absent = tuple(r for r in self.team if r != self.id and r not in heard)
        if self.absent:
            log.warning("%s: absent from the auction (no heartbeat by the join deadline): %s", self.id,
                        " ".join(self.absent))
        crash("joined", self.settings.crash_at)
        bidders = [r for r in self.team if r not in self.absent]
        return self.auctioneer("A1", bidders, list(self.specs), self.config())

    def auctioneer(self, auction: str, bidders, tasks, config: HandshakeConfig) -> NetAuctioneer:
        return NetAuctioneer(self.box, auction, bidders, [self.specs[t] for t in tasks], config, self.watch,
                             self.deadline, self.settings.crash_at)

    def config(self, slack: float = 0.0) -> HandshakeConfig:
        """The scenario's handshake; ``slack`` more to reply in a re-auction."""
        wait = self.scenario.auction.reply_timeout
        return HandshakeConfig(self.scenario.auction.order, wait + slack, wait)

    def tick(self, robot: NetRobot) -> NetRobot:
        """Tick ``robot``'s command tree until it completes, or fail at the robot's deadline."""
        if self.bus.run([robot], max(0.0, self.deadline - self.bus.now())):
            raise AbteError(f"robot {self.id}: the command tree did not complete within {self.settings.timeout} s",
                            hint="raise --timeout, or check that the auctioneer is running")
        return robot

    def _evolve(self, pool: ThreadPoolExecutor, tasks: tuple[TaskSpec, ...]) -> Future:
        self.watch.set_phase(EVOLVING)
        log.info("%s: evolving for %s", self.id, " ".join(t.id for t in tasks))
        return pool.submit(evolve_robot, self.scenario, self.grammar, self.id, tuple(t.id for t in tasks))

    def final_tree(self):
        doc = self.project.command
        return splice(doc, self.evolved.subtree(self.project.palette), self.project.palette) if self.evolved else doc

    def mission(self, since: float = 0.0) -> bool:
        """Run the tree in this robot's world copy, then carry the mission out at ``pace`` from ``since``,
        announcing each task under the lease; False when the robot was found dead and gave the rest up.
        A robot with nothing to do stays in the phase it was in: a chief must not take it for busy."""
        if self.tasks:
            self.watch.set_phase(MISSION)
        self.world = self.simulate(self.simulation_options())
        begun = self.bus.now()
        log.info("%s: mission starts: %s", self.id, " ".join(self.tasks) or "nothing to do")
        for at, task, state in finished_tasks(self.world, self.id):
            if at >= since:
                time.sleep(max(0.0, begun + (at - since) * self.settings.pace - self.bus.now()))
            if not self.watch.hold_lease(self.deadline):
                self.give_up()
                return False
            if self.watch.announce(task, state):
                log.info("%s: %s %s at %.6g", self.id, state, task, at)
                crash("mission", self.settings.crash_at)
        log.info("%s: mission done, finished %s", self.id, " ".join(self.watch.done) or "nothing")
        return True

    def simulate(self, options: SimulationOptions) -> SimulationResult:
        trees = {self.id: execution(self.final_tree())} if self.evolved else {}
        return simulate(self.scenario, trees, {self.id: self.tasks}, palette=self.project.palette, options=options)

    def give_up(self) -> None:
        """Found dead: keep the tasks announced, give the rest up to the peers that re-auction them, and
        stop where the last announced task left this robot (its world copy run again to that time)."""
        done = {t for t in (*self.watch.done, *self.watch.late)}
        last = max((at for at, task, _ in finished_tasks(self.world, self.id) if task in done), default=0.0)
        lost = self.watch.give_up()
        options = dataclasses.replace(self.settings.simulation, groot_port=None, tick_delay=0.0,
                                      failures=((self.id, last),))
        self.world = self.simulate(options)
        self.abandoned += lost
        self.tasks = tuple(t for t in self.tasks if t not in lost)
        log.warning("%s: found dead by its peers: stops at %.6g, gives up %s", self.id, last, " ".join(lost) or "nothing")

    def simulation_options(self) -> SimulationOptions:
        """The run's options, with Groot2's port made this robot's own: ``--groot PORT`` is this robot's port."""
        options = self.settings.simulation
        if options.groot_port is None:
            return options
        return dataclasses.replace(options, groot_port=options.groot_port - 2 * self.team.index(self.id))

    def standby(self) -> None:
        """Until every live peer is done and no task is orphaned: the chief re-auctions orphans, the others
        take part when an instruction comes (module docstring)."""
        self.watch.set_phase(STANDBY)
        bidder = self.bidder(math.inf, None)
        while self.bus.now() < self.deadline and not self.watch.buried:
            if self.box.waiting(TaskInstruction.kind):
                self.take_part(bidder)
                bidder = self.bidder(math.inf, None)
            elif orphans := self.orphans():
                if self.may_sell():
                    self.reauction(orphans, bidder)
                    bidder = self.bidder(math.inf, None)
            elif all(beat["phase"] in DONE for beat in self.watch.live().values()):
                return
            time.sleep(EVOLVING_POLL)
        if not self.watch.buried:
            log.warning("%s: the team did not finish within %s s", self.id, self.settings.timeout)

    def orphans(self) -> list[str]:
        """The tasks to re-auction; none for a robot that has heard no one (started after the mission, it
        cannot tell what the others did)."""
        if not self.bus.heard():
            return []
        now = self.bus.now()
        promised = {t for t, (winner, until) in self._promised.items() if now < until and winner not in self.watch.deaths}
        return self.watch.orphans(list(self.specs), self.unsold | promised)

    def may_sell(self) -> bool:
        """Whether this robot re-auctions now: the chief, under its lease, no auction going on."""
        live = self.watch.live().values()
        return self.watch.chief() == self.id and not any(b["phase"] == AUCTION for b in live) and self.watch.leased()

    def reauction(self, orphans: list[str], bidder: NetBidder) -> None:
        """The command tree as auctioneer and bidder: the orphans for sale to the robots in standby."""
        number = self.watch.highest_auction() + 1
        live = self.watch.live()
        bidders = [r for r in self.team if r == self.id or live.get(r, {}).get("phase") in (STANDBY, JOINING)]
        log.warning("%s: re-auctioning %s among %s (A%d)", self.id, " ".join(orphans), " ".join(bidders), number)
        self.watch.auction = number
        self.take_part(bidder, self.auctioneer(f"A{number}", bidders, orphans, self.config()))

    def promise(self, boss: NetAuctioneer) -> None:
        """What this robot just sold counts as held by the winners until their heartbeats say so."""
        plan = {robot: list(ids) for robot, ids in boss.allocation.plan().items()} if boss.allocation else {}
        self.sold[boss.auction_id] = plan
        until = self.bus.now() + 2 * self.settings.deadline
        self._promised |= {t: (robot, until) for robot, ids in plan.items() for t in ids}

    def take_part(self, bidder: NetBidder, boss: NetAuctioneer | None = None) -> None:
        """One auction through the command tree; with tasks won, a new tree for all of them, and on."""
        self.watch.set_phase(AUCTION)
        self.tick(NetRobot(self.project.command, self.project.palette, self.box, bidder, boss, None))
        if boss is not None:
            self.promise(boss)
        if bidder.tasks:
            before = self.world.metrics.makespan if self.world else 0.0
            self.watch.set_phase(EVOLVING)
            self.evolved = evolve_robot(self.scenario, self.grammar, self.id, self.tasks)
            if not self.mission(since=before):
                return
        self.watch.set_phase(STANDBY)

    def state_now(self) -> RobotState:
        """This robot's report ``S_i`` where its mission so far leaves it."""
        start = self.state_at_start()
        if self.world is None:
            return start
        me = next(o for o in self.world.robots if o.id == self.id)
        return dataclasses.replace(start, x=me.x, y=me.y, energy=me.energy)

    # ---- the part
    def write(self, folder: Path) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        atomic.write_text(folder / f"{self.id}.xml", btxml.to_xml(self.final_tree(), self.project.palette))
        atomic.write_text(folder / f"{self.id}.json", json.dumps(self.record(), separators=(",", ":")) + "\n")

    def record(self) -> dict:
        world = self.world
        outcome = next((o for o in world.robots if o.id == self.id), None) if world else None
        states = dict(world.tasks) if world else {}
        stats = self.bus.stats()
        return {"robot": self.id, "tasks": list(self.tasks), "absent": list(self.absent),
                "allocation": self.allocation.to_json() if self.allocation else None, "appointed": self.appointed,
                "evolved": evolved_json(self.evolved),
                "outcome": flat(outcome) if outcome else None,
                "task_states": {t: states[t] for t in self.tasks if t in states},
                "trace": [record_json(r) for r in world.trace if r.robot == self.id] if world else [],
                "deaths": self.watch.deaths if self.watch else {}, "taken": self.taken, "sold": self.sold,
                "buried": bool(self.watch and self.watch.buried), "abandoned": self.abandoned,
                "bus": dataclasses.asdict(stats) | {"refused_connections": self.bus.refused_connections}}


def auction_number(auction: str) -> int:
    """``A3`` -> 3 (0 for an id of another form)."""
    return int(auction[1:]) if auction[:1] == "A" and auction[1:].isdigit() else 0


def finished_tasks(world: SimulationResult, robot: str) -> list[tuple[float, str, str]]:
    """(time, task, state) of each task ``robot`` executed (accomplished, or timed_out: late), from the trace."""
    return [(e.time, e.task, "accomplished" if e.kind is Kind.ACCOMPLISH else "timed_out")
            for record in world.trace if record.robot == robot for e in record.events if e.kind in EXECUTED]


def record_json(record: TraceRecord) -> dict:
    """A trace record as JSON (an event's kind by its value)."""
    events = [flat(e) | {"kind": e.kind.value} for e in record.events]
    return {"time": record.time, "robot": record.robot, "node": record.node, "status": record.status,
            "events": events}


def record_from_json(obj: dict) -> TraceRecord:
    events = tuple(Event(**(e | {"kind": kind_named(e["kind"])})) for e in obj["events"])
    return TraceRecord(obj["time"], obj["robot"], obj["node"], obj["status"], events)


def evolved_json(evolved: Evolved | None) -> dict | None:
    if evolved is None:
        return None
    return {"phenotype": evolved.phenotype, "fitness": evolved.fitness, "history": [flat(g) for g in evolved.history]}


def flat(record) -> dict:
    """A dataclass of plain values as a dict (what :func:`dataclasses.asdict` gives, without its deep copy)."""
    return {f.name: getattr(record, f.name) for f in dataclasses.fields(record)}
