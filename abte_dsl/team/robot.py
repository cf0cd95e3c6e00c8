"""One robot of a team as a process: handshake, evolution, splice, mission, standby, part.

    join:     bind the robot's endpoint, start listening for the task list, start heartbeats
    auction:  tick the command tree on the network bus until it completes; the robot that received the
              task list (the team's first, unless told otherwise) is the auctioneer, and first waits for
              every peer's heartbeat until the join deadline (who stays silent is absent from the auction)
    evolve:   EvolveBehaviors runs the GE for the robot's tasks in a thread, so the tree keeps answering
              the bus while it evolves; the seed is the run's and the robot id, as in ``abte run``
    mission:  the spliced tree runs in the robot's own copy of the world (with only its own tasks, as the
              allocation gives them: robots with disjoint tasks do not meet in the world), then the
              mission is carried out in wall-clock time, ``pace`` seconds per simulated second, each
              finished task announced in the heartbeats
    standby:  until every peer has finished or died; a peer silent for the heartbeat deadline before it
              finished is dead, and its tasks not announced done are re-auctioned among the live robots
              through their command trees (the first live robot is the auctioneer); a winner evolves a tree
              for all its tasks and runs its world copy again with them
    part:     ``<id>.xml`` (final tree), ``<id>.json`` (what it did), ``<id>.log``, each written whole
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from .. import atomic
from ..bt import xml as btxml
from ..bt.splice import SLOT, splice
from ..command.auction import Allocation
from ..command.faults import Faults
from ..command.handshake import Auctioneer, Bidder, HandshakeConfig
from ..command.layer import CommandRobot, task_specs, team_states
from ..command.netbus import NetBus
from ..command.protocol import RobotState, TaskSpec
from ..errors import AbteError
from ..ge.grammar import read_grammar
from ..pipeline import Evolved, Project, evolve_robot
from ..runtime import Status
from ..world.events import EXECUTED, Event, Kind, TraceRecord, kind_named
from ..world.options import SimulationOptions
from ..world.scenario import Scenario
from ..world.simulate import SimulationResult, simulate

log = logging.getLogger(__name__)

EVOLVING_POLL = 0.05  # seconds between looks at an evolution running in its thread
FINISHED, STANDBY = "finished", "standby"
DONE = (STANDBY, FINISHED)  # phases of a robot with nothing left to do: the team ends when all are in one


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


class NetRobot(CommandRobot):
    """The command tree on a network bus: EvolveBehaviors stays RUNNING while its evolution's thread works,
    so the auctioneer's branch keeps retransmitting and confirming in real time."""

    def _finish_evolving(self) -> Status:
        return super()._finish_evolving() if self._job.done() else Status.RUNNING

    def wake_at(self) -> float:
        evolving = self._job is not None and self.evolved is None  # done or not: collected at the next tick
        return min(super().wake_at(), self.mailbox.now() + EVOLVING_POLL if evolving else math.inf)


class Pulse:
    """The robot's heartbeat: every ``deadline / 4`` seconds its phase, the tasks it holds and those it finished."""

    def __init__(self, bus: NetBus, deadline: float):
        self.bus, self.deadline, self.phase, self.held, self.done, self.late = bus, deadline, "joining", [], [], []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name=f"pulse-{bus.robot}")
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.beat()
            self._stop.wait(self.deadline / 4)

    def beat(self) -> None:
        with self._lock:
            self.bus.beat({"at": self.bus.now(), "phase": self.phase, "held": self.held, "done": self.done,
                           "late": self.late, "acks": {}, "dead": [], "auction": 1})

    def announce(self, task: str, state: str) -> bool:
        """Add a finished task and beat at once, so the team hears it before anything else can happen."""
        announced = self.done if state == "accomplished" else self.late
        if task in announced:
            return False
        announced.append(task)
        self.beat()
        return True

    def stop(self, farewells: int = 3) -> None:
        """Stop beating, after a few last beats (one may be lost) with the final phase."""
        self._stop.set()
        self._thread.join(self.deadline)
        for _ in range(farewells):
            self.beat()


@dataclass
class Robot:
    """One robot's run, step by step (the module docstring); :meth:`run` does them all."""

    scenario: Scenario
    project: Project
    id: str
    bus: NetBus
    settings: RobotSettings = RobotSettings()
    tasks: tuple[str, ...] = ()
    evolved: Evolved | None = None
    allocation: Allocation | None = None  # the auctioneer's confirmed allocation of A1
    absent: tuple[str, ...] = ()
    held: dict[str, list[str]] = field(default_factory=dict)  # every robot's appointed tasks, as heard
    appointed: dict = field(default_factory=dict)  # the appointment of A1 as this robot received it
    deaths: dict[str, dict] = field(default_factory=dict)  # dead robot -> what it finished, what was re-auctioned
    taken: dict[str, list[str]] = field(default_factory=dict)  # auction id -> the tasks this robot won
    world: SimulationResult | None = None

    def __post_init__(self) -> None:
        self.team = [r.id for r in self.scenario.robots]
        self.specs = {t.id: t for t in task_specs(self.scenario)}
        self.grammar = read_grammar(self.scenario.grammar)
        self.chief = self.settings.auctioneer or self.team[0]
        self.started = self.bus.now()
        self.pulse: Pulse | None = None

    @property
    def deadline(self) -> float:
        return self.started + self.settings.timeout

    # ---- the steps
    def run(self) -> None:
        box = self.bus.mailbox(self.id)
        listen = self.started + self.settings.join_timeout + self.scenario.auction.reply_timeout
        bidder = Bidder(box, self.state_at_start(), listen)
        self.pulse = Pulse(self.bus, self.settings.deadline)
        try:
            boss = self.wait_for_team() if self.id == self.chief else None
            self.pulse.phase = "auction"
            with ThreadPoolExecutor(1) as pool:
                robot = self.tick(NetRobot(self.project.command, self.project.palette, box, bidder, boss,
                                           lambda rid, tasks: self._evolve(pool, tasks)))
            self.learn(bidder)
            self.allocation = boss.confirmed() if boss else None
            self.tasks, self.evolved = tuple(t.id for t in bidder.tasks or ()), robot.evolved
            self.pulse.held = list(self.tasks)
            self.mission()
            self.standby()
        finally:
            self.pulse.phase = FINISHED
            self.pulse.stop()

    def state_at_start(self) -> RobotState:
        return next(s for s in team_states(self.scenario) if s.id == self.id)

    def wait_for_team(self) -> Auctioneer:
        """The auctioneer's join: every peer heard, or the join deadline; who is silent is absent."""
        until = self.started + self.settings.join_timeout
        while self.bus.now() < until and len(self.bus.heard()) < len(self.team) - 1:
            time.sleep(EVOLVING_POLL)
        heard = self.bus.heard()
        self.absent = tuple(r for r in self.team if r != self.id and r not in heard)
        if self.absent:
            log.warning("%s: absent from the auction (no heartbeat by the join deadline): %s", self.id,
                        " ".join(self.absent))
        bidders = [r for r in self.team if r not in self.absent]
        return Auctioneer(self.bus.mailbox(self.id), "A1", bidders, list(self.specs.values()), self.config())

    def config(self, slack: float = 0.0) -> HandshakeConfig:
        """The scenario's handshake; ``slack`` more to reply in a re-auction, since each robot finds the
        death on its own, up to a heartbeat interval apart."""
        wait = self.scenario.auction.reply_timeout
        return HandshakeConfig(self.scenario.auction.order, wait + slack, wait)

    def tick(self, robot: NetRobot) -> NetRobot:
        """Tick ``robot``'s command tree until it completes, or fail at the robot's deadline."""
        if self.bus.run([robot], max(0.0, self.deadline - self.bus.now())):
            raise AbteError(f"robot {self.id}: the command tree did not complete within {self.settings.timeout} s",
                            hint="raise --timeout, or check that the auctioneer is running")
        return robot

    def _evolve(self, pool: ThreadPoolExecutor, tasks: tuple[TaskSpec, ...]) -> Future:
        self.pulse.phase = "evolving"
        log.info("%s: evolving for %s", self.id, " ".join(t.id for t in tasks))
        return pool.submit(evolve_robot, self.scenario, self.grammar, self.id, tuple(t.id for t in tasks))

    def learn(self, bidder: Bidder) -> None:
        """Who holds what, from the appointment this robot received (every robot hears all of it)."""
        if bidder.appointment is None:
            return
        if not self.appointed:
            self.appointed = {"assignments": dict(bidder.appointment.assignments),
                              "unallocated": list(bidder.appointment.unallocated)}
        for robot, ids in bidder.appointment.assignments:
            self.held.setdefault(robot, []).extend(ids)
        for robot in self.deaths:
            self.held.pop(robot, None)

    def final_tree(self):
        doc = self.project.command
        return splice(doc, self.evolved.subtree(self.project.palette), self.project.palette) if self.evolved else doc

    def mission(self, since: float = 0.0) -> None:
        """Run the tree in this robot's world copy, then carry the mission out at ``pace`` from ``since``."""
        self.pulse.phase = "mission"
        trees = {self.id: self.final_tree().tree(SLOT)} if self.evolved else {}
        self.world = simulate(self.scenario, trees, {self.id: self.tasks}, palette=self.project.palette,
                              options=self.simulation_options())
        begun = self.bus.now()
        log.info("%s: mission starts: %s", self.id, " ".join(self.tasks) or "nothing to do")
        for at, task, state in finished_tasks(self.world, self.id):
            if at >= since:
                time.sleep(max(0.0, begun + (at - since) * self.settings.pace - self.bus.now()))
            if self.pulse.announce(task, state):
                log.info("%s: %s %s at %.6g", self.id, state, task, at)
        log.info("%s: mission done, finished %s", self.id, " ".join(self.pulse.done) or "nothing")

    def simulation_options(self) -> SimulationOptions:
        """The run's options, with Groot2's port made this robot's own: ``--groot PORT`` is this robot's port."""
        options = self.settings.simulation
        if options.groot_port is None:
            return options
        return dataclasses.replace(options, groot_port=options.groot_port - 2 * self.team.index(self.id))

    def standby(self) -> None:
        """Until every live peer's mission is done too: re-auction the unfinished tasks of each peer found dead."""
        self.pulse.phase = STANDBY
        while self.bus.now() < self.deadline:
            heard = {r: beat for r, (_, beat) in self.bus.heard().items()}
            dead = [r for r in self.silent() if heard.get(r, {}).get("phase") not in DONE]
            for robot in dead:
                self.bury(robot, heard.get(robot))
            if all(heard.get(r, {}).get("phase") in DONE for r in self.bus.members if r != self.id):
                return
            time.sleep(EVOLVING_POLL)
        log.warning("%s: the team did not finish within %s s", self.id, self.settings.timeout)

    def silent(self) -> list[str]:
        """The live peers (team order) not heard for the heartbeat deadline (counting from this robot's
        start for those never heard)."""
        now, last = self.bus.now(), {r: at for r, (at, _) in self.bus.heard().items()}
        return [r for r in self.bus.members
                if r != self.id and now - max(last.get(r, self.started), self.started) > self.settings.deadline]

    def bury(self, robot: str, beat) -> None:
        """``robot`` is dead: take it off the bus and re-auction its tasks it did not announce done."""
        self.bus.leave(robot)
        finished = {t: "accomplished" for t in beat["done"]} | {t: "timed_out" for t in beat["late"]} if beat else {}
        left = [t for t in self.held.pop(robot, []) if t not in finished]
        self.deaths[robot] = {"finished": finished, "left": left}
        log.warning("%s: %s is silent (dead); finished %s; re-auctioning %s", self.id, robot,
                    " ".join(finished) or "nothing", " ".join(left) or "nothing")
        if left:
            self.reauction(f"A{len(self.deaths) + 1}", left)

    def reauction(self, auction: str, left: list[str]) -> None:
        """The command tree again among the live robots, bidding from where their missions leave them."""
        heard = self.bus.heard()  # who bids: the robots in standby (one still on its mission is busy)
        live = [r for r in self.team if r == self.id or (r in self.bus.members and heard[r][1]["phase"] == STANDBY)]
        box, chief = self.bus.mailbox(self.id), live[0]
        config = self.config(slack=self.settings.deadline)
        bidder = Bidder(box, self.state_now(), self.bus.now() + config.reply_timeout + config.appoint_timeout)
        boss = (Auctioneer(box, auction, live, [self.specs[t] for t in left], config)
                if chief == self.id else None)
        self.pulse.phase = "auction"
        self.tick(NetRobot(self.project.command, self.project.palette, box, bidder, boss, None))
        self.learn(bidder)
        won = [t.id for t in bidder.tasks or ()]
        if won:
            self.taken[auction] = won
            before = self.world.metrics.makespan if self.world else 0.0
            self.tasks = self.tasks + tuple(won)
            self.pulse.held = list(self.tasks)
            self.evolved = evolve_robot(self.scenario, self.grammar, self.id, self.tasks)
            self.mission(since=before)
        self.pulse.phase = STANDBY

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
        atomic.write_text(folder / f"{self.id}.json", json.dumps(self.record(), indent=1) + "\n")

    def record(self) -> dict:
        world = self.world
        outcome = next((o for o in world.robots if o.id == self.id), None) if world else None
        states = dict(world.tasks) if world else {}
        stats = self.bus.stats()
        return {"robot": self.id, "tasks": list(self.tasks), "absent": list(self.absent),
                "allocation": self.allocation.to_json() if self.allocation else None, "appointed": self.appointed,
                "evolved": evolved_json(self.evolved),
                "outcome": dataclasses.asdict(outcome) if outcome else None,
                "task_states": {t: states[t] for t in self.tasks if t in states},
                "trace": [record_json(r) for r in world.trace if r.robot == self.id] if world else [],
                "deaths": self.deaths, "taken": self.taken, "bus": dataclasses.asdict(stats)}


def finished_tasks(world: SimulationResult, robot: str) -> list[tuple[float, str, str]]:
    """(time, task, state) of each task ``robot`` executed (accomplished, or timed_out: late), from the trace."""
    return [(e.time, e.task, "accomplished" if e.kind is Kind.ACCOMPLISH else "timed_out")
            for record in world.trace if record.robot == robot for e in record.events if e.kind in EXECUTED]


def record_json(record: TraceRecord) -> dict:
    """A trace record as JSON (an event's kind by its value)."""
    events = [dataclasses.asdict(e) | {"kind": e.kind.value} for e in record.events]
    return {"time": record.time, "robot": record.robot, "node": record.node, "status": record.status,
            "events": events}


def record_from_json(obj: dict) -> TraceRecord:
    events = tuple(Event(**(e | {"kind": kind_named(e["kind"])})) for e in obj["events"])
    return TraceRecord(obj["time"], obj["robot"], obj["node"], obj["status"], events)


def evolved_json(evolved: Evolved | None) -> dict | None:
    if evolved is None:
        return None
    return {"phenotype": evolved.phenotype, "fitness": evolved.fitness,
            "history": [dataclasses.asdict(g) for g in evolved.history]}
