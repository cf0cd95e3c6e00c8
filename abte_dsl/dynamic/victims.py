"""Hidden victims: tasks in the world that no robot knows of until one senses them.

``<victims count="8" seed="3" radius="12" scan="1" scan_energy="100"/>`` hides ``count`` victims, drawn
with ``random.Random(seed)`` on distinct free points that hold no task and are not the start, their types
taken in turn from the scenario's timed task types (those with a time limit: a victim must be reached
in time). A robot reveals every hidden victim within Manhattan distance ``radius`` of where it stands
when it executes a Search task there, or when it runs ``Scan`` (``scan`` seconds, ``scan_energy``
energy). A revealed victim is a task like the others: the command layer auctions it among the live
robots, and robots that claim the nearest idle task may take it. A victim never revealed counts as a
task left undone. The fitness term ``found`` is the number of victims the robot revealed in its run.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from importlib import resources

from ..command import cost
from ..plugins import Action, Element, Term
from ..runtime import Status
from ..world.events import Kind
from ..world.scenario import Task


@dataclass(frozen=True)
class Victims:
    count: int
    seed: int
    radius: int
    scan: float  # seconds a Scan takes
    scan_energy: float


def read_victims(elem, reader) -> Victims:
    return Victims(reader.number(elem, "count", kind=int, rule="positive"), reader.number(elem, "seed", 0, kind=int),
                   reader.number(elem, "radius", kind=int, rule="nonneg"), reader.number(elem, "scan", 1.0, rule="nonneg"),
                   reader.number(elem, "scan_energy", 100.0, rule="nonneg"))


def hidden(records, scenario) -> tuple[Task, ...]:
    """The victims of every ``<victims>``, ``V1``, ``V2``, … in the order drawn."""
    taken = {(t.x, t.y) for t in scenario.tasks} | {scenario.world.start}
    types = [t for t in scenario.task_types if t.time_limit is not None] or list(scenario.task_types)
    victims: list[Task] = []
    for record in records:
        rng = random.Random(record.seed)
        free = [p for p in scenario.world.free_cells() if p not in taken]
        for x, y in rng.sample(free, min(record.count, len(free))):
            victims.append(Task(f"V{len(victims) + 1}", types[len(victims) % len(types)], x, y))
            taken.add((x, y))
    return tuple(victims)


class Sensing:
    """The world's victims: where they are, which are revealed, who revealed how many."""

    def __init__(self, records, world):
        self.radius = max(r.radius for r in records)
        self.scan, self.scan_energy = records[0].scan, records[0].scan_energy
        self.world = world
        self.victims = [(t, world.task_x[t], world.task_y[t]) for t in world.hidden_by.get("victims", ())]
        self.reset()

    def reset(self) -> None:
        self.found = [0] * len(self.world.agents)
        self.hiding = list(self.victims)  # those not revealed yet

    def mark(self):
        return tuple(self.found)

    def executed(self, robot, t: int) -> None:
        """A Search task executed: the victims within the radius are revealed."""
        if self.world.task_type[t] == "Search":
            self.sense(robot)

    def sense(self, robot) -> int:
        """Reveal the hidden victims within the radius of where ``robot`` stands; how many."""
        x, y, radius = robot.x, robot.y, self.radius
        near = [v for v in self.hiding if abs(v[1] - x) + abs(v[2] - y) <= radius]
        for victim in near:
            self.hiding.remove(victim)
            self.world.reveal(victim[0])
            robot.record(Kind.FOUND, victim[0])
        self.found[robot.index] += len(near)
        return len(near)


def scan(robot, world) -> Status:
    """Sense around: ``scan`` seconds and ``scan_energy`` energy (refused below the reserve); SUCCESS if it
    revealed a victim."""
    sensing = world.states["victims"]
    if not cost.affordable(robot.energy, sensing.scan_energy, robot.e0):
        return Status.FAILURE
    robot.energy -= sensing.scan_energy
    robot.clock += sensing.scan
    return Status.SUCCESS if sensing.sense(robot) else Status.FAILURE


def found(robot, world) -> float:
    return float(world.states["victims"].found[robot.index])


VICTIMS = Element("victims", read_victims, resources.files(__package__).joinpath("victims.xsd").read_text(),
                  state=Sensing, hidden=hidden, description="Victims hidden until a robot senses them.")
SCAN = Action("Scan", scan, "Senses hidden victims within the radius; SUCCESS if it revealed one.")
FOUND = Term("found", found, "the victims the robot revealed")
