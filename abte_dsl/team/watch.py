"""One robot's watch over its team: its heartbeat, its peers', who is dead, and its lease on its tasks.

A failure detector on a real network is fooled two ways: it takes a live robot for dead (a pause, a
flood, a slow machine), or a dead robot for alive (forged heartbeats). Forgery is the bus's business:
heartbeats are authenticated and sequenced (:mod:`abte_dsl.command.wire`). A false death is allowed to
happen here, but never to cost a task twice, by a *lease*:

    every deadline/4:  beat {phase, held, done, late, acks, dead}; then look:
        a peer is dead when, for ``deadline`` seconds of this robot's own waking time, nothing came
        from it (phase other than finished), or when a live peer's heartbeat lists it as dead
        (a death found by one is a death for all: the lists spread it)
        a peer listing this robot as dead has buried it: the robot gives up what it holds undone
    acks[p] = the send time of the latest heartbeat received from p
    lease:   this robot may act (announce a task done, send an appointment) only while, for every
             live peer p, p's latest heartbeat acknowledges a heartbeat this robot sent less than
             ``0.75 * deadline`` ago

Why it holds: a peer p buries this robot only after ``deadline`` seconds without hearing it, so the
last of its heartbeats p acknowledged was sent more than ``deadline`` ago, and the lease that ack gave
ran out ``deadline / 4`` before. A robot paused (SIGSTOP), starved or cut off stops acting before
anyone can take its tasks over; when it comes back it finds itself in the lists of the dead, keeps
what it had announced and gives the rest up, which its peers have re-auctioned. No task is done by
both. A robot that was itself paused does not bury anyone on waking: it counts silence only from the
moment it noticed its own stall (a gap in its own beating), since what its peers said meanwhile is
still in its socket. What the rule cannot cover: a robot stopped between the lease check and the
send that follows it (a few microseconds), and a network partition, where each side buries the other
and both act (a quorum would stop that, and a lone survivor with it).

Who holds what comes from the heartbeats too: a task is an *orphan* when no live robot holds it and
nobody announced it done; the first live robot in team order re-auctions orphans once it is in
standby (:mod:`.robot`), so an auctioneer that dies before, during or after an auction is replaced
by the next robot and every task ends up held by exactly one robot, or unaffordable for all.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Collection, Sequence

from ..command.netbus import NetBus

log = logging.getLogger(__name__)

JOINING, AUCTION, EVOLVING, MISSION, STANDBY, FINISHED = "joining", "auction", "evolving", "mission", "standby", \
    "finished"
DONE = (STANDBY, FINISHED)  # phases of a robot with nothing left to do: the team ends when all are in one
LEASE = 0.75  # of the deadline: the slack under it is what a message may take to arrive


class Watch:
    """Heartbeats out and in, the dead, and the lease (module docstring), for robot ``bus.robot`` of ``team``."""

    def __init__(self, bus: NetBus, team: Sequence[str], deadline: float):
        self.bus, self.robot, self.team, self.deadline = bus, bus.robot, tuple(team), deadline
        self.interval = deadline / 4
        self.phase = JOINING
        self.held: list[str] = []
        self.done: list[str] = []
        self.late: list[str] = []
        self.auction = 1
        self.deaths: dict[str, dict] = {}  # dead robot -> what it finished, what it left undone
        self.buried = False  # a peer found this robot dead
        self._lock = threading.RLock()
        self._awake = self._looked = bus.now()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name=f"watch-{self.robot}")
        self._thread.start()

    # ---- the loop
    def _run(self) -> None:
        while not self._stop.is_set():
            self.beat()
            self.look()
            self._stop.wait(self.interval)

    def beat(self) -> None:
        """Send this robot's heartbeat now (a change of phase or a finished task does not wait)."""
        with self._lock:
            heard = self.bus.heard()
            acks = {r: beat["at"] for r, (_, beat) in heard.items() if r not in self.deaths}
            self.bus.beat({"at": self.bus.now(), "phase": self.phase, "held": self.held, "done": self.done,
                           "late": self.late, "acks": acks, "dead": sorted(self.deaths), "auction": self.auction})

    def look(self) -> None:
        """Bury the peers found dead, by silence or by another's word; notice being buried."""
        now = self.bus.now()
        with self._lock:
            if now - self._looked > 2 * self.interval:  # this robot stalled: silence counts from now
                self._awake = now
            self._looked = now
            heard = self.bus.heard()
            self.news()
            for robot, (at, beat) in heard.items():
                if robot not in self.deaths and now - max(at, self._awake) > self.deadline \
                        and beat["phase"] != FINISHED:
                    self.bury(robot, "silent")
            for robot, (_, beat) in heard.items():
                if robot not in self.deaths:
                    for dead in beat["dead"]:
                        if dead != self.robot and dead in self.team and dead not in self.deaths:
                            self.bury(dead, f"found dead by {robot}")

    def news(self) -> bool:
        """Whether a peer found this robot dead (its latest heartbeat says so); remembered once seen."""
        if not self.buried:
            by = next((r for r, (_, beat) in self.bus.heard().items()
                       if r not in self.deaths and self.robot in beat["dead"]), None)
            if by is not None:
                self.buried = True
                log.warning("%s: %s found this robot dead: its unfinished tasks are taken over", self.robot, by)
        return self.buried

    def bury(self, robot: str, why: str) -> None:
        """``robot`` is dead: off the bus; what it announced stays done, what it held undone is orphaned."""
        beat = self.bus.heard().get(robot, (0.0, None))[1]
        finished = ({t: "accomplished" for t in beat["done"]} | {t: "timed_out" for t in beat["late"]}) if beat else {}
        left = [t for t in (beat["held"] if beat else []) if t not in finished]
        with self._lock:
            self.deaths[robot] = {"finished": finished, "left": left}
            self.bus.leave(robot)
        log.warning("%s: %s is dead (%s); it finished %s; left %s", self.robot, robot, why,
                    " ".join(finished) or "nothing", " ".join(left) or "nothing")

    def stop(self, farewells: int = 3) -> None:
        """Stop beating, after a few last beats with the final phase."""
        self._stop.set()
        self._thread.join(self.deadline)
        for _ in range(farewells):
            self.beat()

    # ---- what this robot says
    def set_phase(self, phase: str) -> None:
        self.phase = phase
        self.beat()

    def hold(self, tasks: Collection[str]) -> None:
        with self._lock:
            self.held.extend(t for t in tasks if t not in self.held)
        self.beat()

    def announce(self, task: str, state: str) -> bool:
        """Add a finished task and beat at once, so the team hears it before anything else can happen."""
        announced = self.done if state == "accomplished" else self.late
        if task in announced:
            return False
        with self._lock:
            announced.append(task)
        self.beat()
        return True

    def give_up(self) -> list[str]:
        """Hold only what was announced done; the tasks given up (the peers re-auction them)."""
        with self._lock:
            finished = set(self.done) | set(self.late)
            lost = [t for t in self.held if t not in finished]
            self.held[:] = [t for t in self.held if t in finished]
        return lost

    # ---- what the team says
    def live(self) -> dict[str, dict]:
        """The latest heartbeat of every peer heard, neither dead nor finished."""
        return {r: beat for r, (_, beat) in self.bus.heard().items()
                if r not in self.deaths and beat["phase"] != FINISHED}

    def leased(self) -> bool:
        """Whether every live peer acknowledged a heartbeat of this robot's sent within the lease."""
        if self.news():  # read here, not only in the loop: a burial may have arrived a moment ago
            return False
        now = self.bus.now()
        return all(now - beat["acks"].get(self.robot, -1e18) < LEASE * self.deadline for beat in self.live().values())

    def hold_lease(self, until: float) -> bool:
        """Wait for the lease; False when this robot was buried, or at ``until``."""
        while not self.leased():
            if self.buried or self.bus.now() >= until:
                return False
            time.sleep(0.02)
        return True

    def finished(self) -> set[str]:
        """Every task some robot announced done (or executed late), dead ones included."""
        beats = [beat for _, beat in self.bus.heard().values()]
        return ({t for beat in beats for t in (*beat["done"], *beat["late"])} | set(self.done) | set(self.late)
                | {t for died in self.deaths.values() for t in died["finished"]})

    def orphans(self, tasks: Sequence[str], settled: Collection[str]) -> list[str]:
        """Of ``tasks``, those no live robot holds and nobody finished, but for the ``settled`` ones."""
        held = set(self.held) | {t for beat in self.live().values() for t in beat["held"]}
        gone = held | self.finished() | set(settled)
        return [t for t in tasks if t not in gone]

    def chief(self) -> str:
        """Who re-auctions orphans: the first live robot in team order (this one, if no peer comes before)."""
        live = self.live()
        return next(r for r in self.team if r == self.robot or (r in live and live[r]["phase"] != JOINING))

    def highest_auction(self) -> int:
        return max([self.auction, *(beat["auction"] for _, beat in self.bus.heard().values())])
