"""Collapses: obstacles that come down during a run, blocking routes that were free when the plan was made.

``<collapse x_min=".." x_max=".." y_min=".." y_max=".." at="25"/>`` brings an inclusive rectangle down at
time ``at``; ``<collapses count="3" seed="4" start="10" end="50" size="5"/>`` brings ``count`` squares of
side ``size`` down at times drawn uniformly in [``start``, ``end``], each placed where it covers no task,
no hidden victim, no robot's start and no point of another element (a charger), all drawn with ``random.Random`` of the seed and the run's future
(the GE's fitness meets K futures of them, the team run its own). A collapse comes down before the first
tick of a robot whose clock has reached its time (robots are ticked in the order of their clocks, so
every later tick sees it). A robot it comes down on walks out; a task it buries is lost (a generated
collapse never buries one).
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from importlib import resources

from ..plugins import Element


@dataclass(frozen=True)
class Collapse:
    x_min: int
    x_max: int
    y_min: int
    y_max: int
    at: float


@dataclass(frozen=True)
class Collapses:
    count: int
    seed: int
    start: float
    end: float
    size: int


def read_collapse(elem, reader) -> Collapse:
    sides = [reader.number(elem, k, kind=int, rule="nonneg") for k in ("x_min", "x_max", "y_min", "y_max")]
    return Collapse(*sides, reader.number(elem, "at", rule="nonneg"))


def read_collapses(elem, reader) -> Collapses:
    return Collapses(reader.number(elem, "count", kind=int, rule="nonneg"), reader.number(elem, "seed", 0, kind=int),
                     reader.number(elem, "start", rule="nonneg"), reader.number(elem, "end", rule="nonneg"),
                     reader.number(elem, "size", kind=int, rule="positive"))


class Schedule:
    """Collapses in the order of their times, brought down as the robots' clocks reach them."""

    def __init__(self, records, world):
        self.records, self.world = records, world
        self.reset()

    def planned(self) -> list[Collapse]:
        return list(self.records)

    def reset(self) -> None:
        self.due = sorted(self.planned(), key=lambda c: c.at)
        self.done = 0

    def mark(self):
        return self.done

    def tick(self, robot) -> None:
        while self.done < len(self.due) and self.due[self.done].at <= robot.clock:
            c = self.due[self.done]
            self.world.terrain.block(c.x_min, c.x_max, c.y_min, c.y_max)
            self.done += 1


class Drawn(Schedule):
    """:class:`Schedule` of collapses drawn for the run's future (each future's drawn once)."""

    def planned(self) -> list[Collapse]:
        plans = self.__dict__.setdefault("plans", {})
        if self.world.future not in plans:
            plans[self.world.future] = self.draw()
        return plans[self.world.future]

    def draw(self) -> list[Collapse]:
        world = self.world
        spared = ({(x, y) for x, y in zip(world.task_x, world.task_y)} | {(a.robot.x, a.robot.y) for a in world.agents}
                  | {(r.x, r.y) for rs in world.elements.values() for r in rs if hasattr(r, "x") and hasattr(r, "y")})
        drawn = []
        for record in self.records:
            rng = random.Random(f"{record.seed}:{world.future}")
            for _ in range(record.count):
                square = place(rng, record.size, world.map, spared)
                if square is not None:
                    drawn.append(Collapse(*square, rng.uniform(record.start, record.end)))
        return drawn


def place(rng: random.Random, size: int, world_map, spared: set) -> tuple[int, int, int, int] | None:
    """A square of side ``size`` inside the map that covers none of ``spared`` (100 tries)."""
    for _ in range(100):
        x, y = rng.randint(0, max(0, world_map.width - size + 1)), rng.randint(0, max(0, world_map.height - size + 1))
        square = (x, x + size - 1, y, y + size - 1)
        if not any(square[0] <= px <= square[1] and square[2] <= py <= square[3] for px, py in spared):
            return square
    return None


def _schema(name: str) -> str:
    return resources.files(__package__).joinpath(name).read_text()


COLLAPSE = Element("collapse", read_collapse, _schema("collapse.xsd"), state=Schedule,
                   description="An obstacle that comes down at a given time.")
COLLAPSES = Element("collapses", read_collapses, _schema("collapses.xsd"), state=Drawn,
                    description="Obstacles a seeded process brings down during a run.")
