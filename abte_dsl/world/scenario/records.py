"""The frozen records a scenario file is read into: the world map, the robot and task types, the team,
the tasks and the auction, fitness and simulation settings.

They know nothing of XML, so every later stage (auction, evolution, simulation) depends on these alone.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from pathlib import Path

from ...errors import Position, ScenarioError, did_you_mean
from ...ge.evolution import EvolutionConfig
from ...plugins import Plugins


@dataclass(frozen=True)
class TaskType:
    name: str
    priority: int
    time_limit: float | None  # absolute, on the executing robot's clock; None: no limit
    energy_rate: float  # mu
    workload: float  # sigma


@dataclass(frozen=True)
class RobotType:
    name: str
    speed: float
    energy: float  # E0
    capabilities: tuple[tuple[str, float], ...]  # (task type, C); a type not listed is 0

    def capability(self, task_type: str) -> float:
        return dict(self.capabilities).get(task_type, 0.0)


@dataclass(frozen=True)
class Robot:
    id: str
    type: RobotType
    x: int
    y: int


@dataclass(frozen=True)
class Task:
    id: str
    type: TaskType
    x: int
    y: int


@dataclass(frozen=True)
class Obstacle:
    """An inclusive rectangle of blocked grid points."""

    x_min: int
    x_max: int
    y_min: int
    y_max: int

    def contains(self, x: int, y: int) -> bool:
        return self.x_min <= x <= self.x_max and self.y_min <= y <= self.y_max

    def __str__(self) -> str:
        return f"x {self.x_min}..{self.x_max}, y {self.y_min}..{self.y_max}"


@dataclass(frozen=True)
class WorldMap:
    """Integer points ``0..width`` by ``0..height``; obstacles block the points they cover."""

    width: int
    height: int
    energy_factor: float
    start: tuple[int, int]
    obstacles: tuple[Obstacle, ...] = ()

    def inside(self, x: int, y: int) -> bool:
        return 0 <= x <= self.width and 0 <= y <= self.height

    def obstacle_at(self, x: int, y: int) -> Obstacle | None:
        return next((o for o in self.obstacles if o.contains(x, y)), None)

    def free(self, x: int, y: int) -> bool:
        return self.inside(x, y) and self.obstacle_at(x, y) is None

    def free_cells(self) -> list[tuple[int, int]]:
        return [(x, y) for y in range(self.height + 1) for x in range(self.width + 1) if self.free(x, y)]

    def reachable(self, starts):
        """Whether a point is free and 4-connected to one of ``starts``, as a function of ``(x, y)``: one
        breadth-first search of the grid, which the reader bounds (:mod:`.limits`)."""
        cols = self.width + 1
        free = bytearray(b"\1") * (cols * (self.height + 1))
        for o in self.obstacles:
            for y in range(max(o.y_min, 0), min(o.y_max, self.height) + 1):
                lo, hi = max(o.x_min, 0), min(o.x_max, self.width)
                if lo <= hi:
                    free[y * cols + lo:y * cols + hi + 1] = bytes(hi - lo + 1)
        seen = bytearray(len(free))
        todo = deque(y * cols + x for x, y in starts if self.free(x, y))
        for i in todo:
            seen[i] = 1
        while todo:
            i = todo.popleft()
            x = i % cols
            for j in (i - cols, i + cols, i - 1 if x > 0 else -1, i + 1 if x < cols - 1 else -1):
                if 0 <= j < len(free) and free[j] and not seen[j]:
                    seen[j] = 1
                    todo.append(j)
        return lambda x, y: self.inside(x, y) and bool(seen[y * cols + x])


@dataclass(frozen=True)
class AuctionConfig:
    """``order`` is an auction order's name (:class:`~abte_dsl.command.auction.Order`, which the auction
    checks it against), as a scenario file gives it: the records name it without importing the auction."""

    order: str = "priority"
    reply_timeout: float = 1.0


@dataclass(frozen=True)
class FitnessConfig:
    """Eq. 14 weights; ``formula="reference"`` selects the authors' code's formula instead."""

    alpha: float = 0.02
    beta: float = 0.05
    gamma: float = 1.0
    unfinished_penalty: float = 10000.0
    formula: str = "eq14"
    terms: tuple[tuple[str, float], ...] = ()  # (a plugin's fitness term, its weight), as <term> lists them


@dataclass(frozen=True)
class SimulationConfig:
    """When a robot stops: all its work done, energy at or below ``stop_energy`` of E0, after
    ``max_root_failures`` root failures or ``max_ticks`` root ticks (the authors' code's 50 and 200)."""

    max_ticks: int = 200
    max_root_failures: int = 50
    stop_energy: float = 0.10


@dataclass(frozen=True)
class GeeseConfig:
    """GEESE's settings (``<geese>``; :mod:`abte_dsl.geese`): the authors' GE settings and the trigger's
    thresholds, in root ticks."""

    population: int = 25
    codon_size: int = 2000
    max_genome_length: int = 50
    max_init_depth: int = 7
    max_derivation_depth: int = 10
    crossover_probability: float = 0.9
    mutation_probability: float = 0.1
    truncation: float = 0.5
    injection: int = 10
    step_after: int = 20
    inject_after: int = 10
    meeting_radius: int = 10
    cell: int = 10
    beta: float = 0.9
    diversity_weight: float = 25.0
    seed: int = 1

    def __post_init__(self) -> None:
        if self.population < 2 or not 0 < self.truncation <= 1 or self.max_genome_length < 1:
            raise ScenarioError("geese needs a population of at least 2, a truncation in (0, 1] and genomes of a codon")
        if self.meeting_radius < 0 or self.cell < 1 or not 0 <= self.beta <= 1:
            raise ScenarioError("geese needs a meeting radius of 0 or more, a cell of 1 or more and a beta in [0, 1]")


@dataclass(frozen=True)
class Scenario:
    name: str
    path: str
    world: WorldMap
    task_types: tuple[TaskType, ...]
    robot_types: tuple[RobotType, ...]
    robots: tuple[Robot, ...]
    tasks: tuple[Task, ...]
    auction: AuctionConfig
    grammar: Path
    evolution: EvolutionConfig
    fitness: FitnessConfig = FitnessConfig()
    simulation: SimulationConfig = SimulationConfig()
    geese: GeeseConfig = GeeseConfig()
    groups: int | None = None  # the number of generated groups; None for an explicit team
    task_seed: int | None = None  # the generator's seed; None for an explicit task list
    plugins: Plugins = Plugins()  # the plugins it was read with, those it names among them
    elements: tuple[tuple[str, tuple], ...] = ()  # (a plugin element's tag, its records in file order)

    def robot(self, robot_id: str) -> Robot:
        """The robot ``robot_id``; a robot type's name is refused with the robots of that type."""
        if robot_id not in {r.id for r in self.robots} and robot_id in {t.name for t in self.robot_types}:
            ids = [r.id for r in self.robots if r.type.name == robot_id]
            listed = f"its robots: {', '.join(ids)}" if ids else "the team has no robot of it"
            raise ScenarioError(f"'{robot_id}' is a robot type, not a robot", Position(self.path),
                                f"{listed}; name a robot")
        return _lookup(self.robots, robot_id, "robot", self.path)

    def task(self, task_id: str) -> Task:
        return _lookup(self.tasks, task_id, "task", self.path)

    def records(self, tag: str) -> tuple:
        """The records of a plugin's ``<tag>`` elements, in file order (none if it has none)."""
        return dict(self.elements).get(tag, ())


def _lookup(items, key: str, what: str, path: str):
    for item in items:
        if item.id == key:
            return item
    raise ScenarioError(f"no {what} '{key}' in the scenario", Position(path),
                        did_you_mean(key, [i.id for i in items], lambda s: f"'{s}'"))

