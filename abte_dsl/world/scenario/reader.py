"""Reading a scenario file: the schema pass (:mod:`.xsd`), then each semantic check at the place the value
was written, and the generation of a team or task list the file asks for instead of listing one.
"""

from __future__ import annotations

import random
from dataclasses import replace
from pathlib import Path

from ...bt.xmlsafe import Source, read_xml
from ...errors import AbteError, did_you_mean
from ...ge.evolution import EvolutionConfig
from .records import (
    AuctionConfig,
    FitnessConfig,
    Obstacle,
    Robot,
    RobotType,
    Scenario,
    SimulationConfig,
    Task,
    TaskType,
    WorldMap,
)
from .xsd import schema, schema_error

# Scenario attribute names (SPEC's) that differ from the GE engine's field names.
EVOLUTION_NAMES = {"max_depth": "max_tree_depth", "wraps": "max_wraps", "initialisation": "init"}


def read_scenario(path: str | Path, *, tasks: int | None = None, groups: int | None = None,
                  energy: float | None = None) -> Scenario:
    """Read and check a scenario; ``tasks`` keeps the first N of an explicit list (or generates N),
    ``groups`` replaces the team by that many generated groups, ``energy`` sets every robot's E0."""
    return _Reader(read_xml(path)).scenario(tasks, groups, energy)[0]


def check_file(path: str | Path, palette=None) -> list[str]:
    """``abte check`` for a scenario: its warnings; raises :class:`AbteError` at the first error.
    With a palette, a task type whose ``Is<Type>``/``Execute<Type>`` leaves it lacks is a warning:
    trees checked against that palette could never execute such tasks."""
    scenario, warnings = _Reader(read_xml(path)).scenario(None, None, None)
    if palette is not None:
        for t in scenario.task_types:
            missing = [n for n in (f"Is{t.name}", f"Execute{t.name}") if n not in palette]
            if missing:
                warnings.append(f"{path}: warning: task type '{t.name}' has no "
                                + " or ".join(f"<{n}>" for n in missing) + " in the node palette")
    return warnings


class _Reader:
    """One scenario file: the schema pass, then each semantic check where the value was written."""

    def __init__(self, source: Source):
        self.src = source
        self.folder = Path(source.path).resolve().parent
        self.warnings: list[str] = []

    def scenario(self, n_tasks, n_groups, energy) -> tuple[Scenario, list[str]]:
        root = self.src.root
        if root.tag != "scenario":
            raise AbteError(f"<{root.tag}> is not a scenario", self.src.pos(root), "the top element is <scenario>")
        if not schema().validate(root.getroottree()):
            raise schema_error(self.src, schema().error_log[0])
        world = self.world(root.find("world"))
        task_types = self.task_types(root.findall("task_type"))
        robot_types = self.robot_types(root.findall("robot_type"), task_types, energy)
        robots, groups = self.team(root, robot_types, world, n_groups)
        tasks, seed = self.tasks(root, task_types, world, n_tasks)
        scenario = Scenario(
            name=root.get("name"), path=self.src.path, world=world, task_types=tuple(task_types.values()),
            robot_types=tuple(robot_types.values()), robots=robots, tasks=tasks,
            auction=self.auction(root.find("auction")), grammar=self.grammar(root.find("evolution")),
            evolution=self.evolution(root.find("evolution")),
            fitness=self.fitness(root.find("fitness")), simulation=self.simulation(root.find("simulation")),
            groups=groups, task_seed=seed)
        self.warn_unserved(scenario)
        return scenario, self.warnings

    # -- numbers -------------------------------------------------------------------------------

    def number(self, elem, attr: str, default=None, kind=float, rule: str | None = None, what: str = ""):
        """``elem``'s ``attr`` as ``kind``; ``rule`` is ``positive``, ``nonneg`` or ``fraction``."""
        raw = elem.get(attr) if elem is not None else None
        if raw is None:
            return default
        value = kind(raw) if kind is int else float(raw)
        ok = {"positive": value > 0, "nonneg": value >= 0, "fraction": 0 <= value <= 1, None: True}[rule]
        if not ok:
            need = {"positive": "positive", "nonneg": ">= 0", "fraction": "between 0 and 1"}[rule]
            raise AbteError(f"{what}{attr} must be {need}, got {raw}", self.src.pos(elem, attr))
        return value

    def point(self, elem, world: WorldMap, what: str) -> tuple[int, int]:
        x, y = int(elem.get("x")), int(elem.get("y"))
        if not world.inside(x, y):
            raise AbteError(f"{what} at ({x}, {y}) lies outside the {world.width} x {world.height} map",
                            self.src.pos(elem), f"coordinates run 0..{world.width} and 0..{world.height}")
        blocker = world.obstacle_at(x, y)
        if blocker is not None:
            raise AbteError(f"{what} at ({x}, {y}) lies inside the obstacle {blocker}", self.src.pos(elem))
        return x, y

    def unique(self, elems, attr: str, what: str) -> None:
        seen: dict[str, int] = {}
        for elem in elems:
            key = elem.get(attr)
            if key in seen:
                raise AbteError(f"{what} '{key}' is defined twice", self.src.pos(elem, attr),
                                f"first defined on line {seen[key]}")
            seen[key] = self.src.pos(elem).line

    # -- sections ------------------------------------------------------------------------------

    def world(self, elem) -> WorldMap:
        width = self.number(elem, "width", kind=int, rule="positive", what="world ")
        height = self.number(elem, "height", kind=int, rule="positive", what="world ")
        factor = self.number(elem, "energy_factor", rule="nonneg", what="world ")
        obstacles = tuple(self.obstacle(o) for o in elem.findall("obstacle"))
        world = WorldMap(width, height, factor, (width // 2, height // 2), obstacles)
        start = elem.find("start")
        if start is not None:
            world = replace(world, start=self.point(start, world, "the start"))
        elif world.obstacle_at(*world.start):
            raise AbteError(f"the default start {world.start} lies inside an obstacle", self.src.pos(elem),
                            "add <start x=… y=…/> on a free point")
        return world

    def obstacle(self, elem) -> Obstacle:
        o = Obstacle(*(int(elem.get(k)) for k in ("x_min", "x_max", "y_min", "y_max")))
        for low, high in (("x_min", "x_max"), ("y_min", "y_max")):
            if getattr(o, low) > getattr(o, high):
                raise AbteError(f"obstacle {low} {getattr(o, low)} exceeds {high} {getattr(o, high)}",
                                self.src.pos(elem, low))
        return o

    def task_types(self, elems) -> dict[str, TaskType]:
        self.unique(elems, "name", "task type")
        types = {}
        for e in elems:
            what = f"task type '{e.get('name')}': "
            types[e.get("name")] = TaskType(
                e.get("name"), int(e.get("priority")),
                self.number(e, "time_limit", rule="positive", what=what),
                self.number(e, "energy_rate", rule="nonneg", what=what),
                self.number(e, "workload", rule="positive", what=what))
        return types

    def robot_types(self, elems, task_types: dict[str, TaskType], energy: float | None) -> dict[str, RobotType]:
        self.unique(elems, "name", "robot type")
        if energy is not None and energy <= 0:
            raise AbteError(f"--energy must be positive, got {energy:g}", self.src.pos(elems[0], "energy"))
        types = {}
        for e in elems:
            what = f"robot type '{e.get('name')}': "
            caps = self.capabilities(e, task_types, what)
            if not any(value > 0 for _, value in caps):
                raise AbteError(f"robot type '{e.get('name')}' can do no task", self.src.pos(e),
                                "give it a positive <capability> for at least one task type")
            e0 = self.number(e, "energy", rule="positive", what=what)
            types[e.get("name")] = RobotType(e.get("name"), self.number(e, "speed", rule="positive", what=what),
                                             e0 if energy is None else float(energy), caps)
        return types

    def capabilities(self, elem, task_types, what: str) -> tuple[tuple[str, float], ...]:
        caps = elem.findall("capability")
        self.unique(caps, "task", f"{what}capability for")
        for c in caps:
            self.known(c, "task", task_types, "task type")
        values = []
        for c in caps:
            value = float(c.get("value"))
            if value < 0:
                raise AbteError(f"{what}capability for {c.get('task')} must be >= 0, got {c.get('value')}",
                                self.src.pos(c, "value"), "0 means the robot cannot do that task type")
            values.append((c.get("task"), value))
        return tuple(values)

    def known(self, elem, attr: str, names, what: str) -> None:
        name = elem.get(attr)
        if name not in names:
            raise AbteError(f"unknown {what} '{name}'", self.src.pos(elem, attr),
                            did_you_mean(name, names, lambda s: f"'{s}'") or f"{what}s here: " + ", ".join(names))

    def team(self, root, robot_types: dict[str, RobotType], world: WorldMap,
             n_groups: int | None) -> tuple[tuple[Robot, ...], int | None]:
        team = root.find("team")
        elems = root.findall("robot") if team is None else team.findall("robot")
        groups = self.number(team, "groups", kind=int, rule="positive", what="team ")
        if groups is not None and elems:
            raise AbteError("<team groups=…> cannot also list robots", self.src.pos(elems[0]),
                            "either generate groups or list <robot> elements")
        if n_groups is not None:
            if n_groups < 1:
                raise AbteError(f"--groups must be at least 1, got {n_groups}",
                                self.src.pos(team if team is not None else root))
            groups = n_groups
        if groups is not None:
            return generate_team(robot_types.values(), groups, world.start), groups
        if not elems:
            raise AbteError("the team has no robots", self.src.pos(team), 'add groups="3" or <robot> elements')
        self.unique(elems, "id", "robot id")
        robots = []
        for e in elems:
            self.known(e, "type", robot_types, "robot type")
            where = self.point(e, world, f"robot '{e.get('id')}'") if e.get("x") is not None else world.start
            robots.append(Robot(e.get("id"), robot_types[e.get("type")], *where))
        return tuple(robots), None

    def tasks(self, root, task_types: dict[str, TaskType], world: WorldMap,
              n_tasks: int | None) -> tuple[tuple[Task, ...], int | None]:
        holder = root.find("tasks")
        elems = root.findall("task") if holder is None else holder.findall("task")
        count = self.number(holder, "generate", kind=int, rule="nonneg", what="tasks ")
        if count is not None and elems:
            raise AbteError("<tasks generate=…> cannot also list tasks", self.src.pos(elems[0]),
                            "either generate tasks or list <task> elements")
        if n_tasks is not None and n_tasks < 0:
            raise AbteError(f"--tasks must be >= 0, got {n_tasks}",
                            self.src.pos(holder if holder is not None else root))
        if count is not None:
            seed = self.number(holder, "seed", 0, kind=int)
            count = count if n_tasks is None else n_tasks
            free = world.free_cells()
            if count > len(free):
                raise AbteError(f"cannot place {count} tasks on the {len(free)} free points of the map",
                                self.src.pos(holder, "generate"), "ask for fewer tasks or a larger map")
            return generate_tasks(task_types.values(), count, free, random.Random(seed)), seed
        if not elems:
            raise AbteError("the scenario has no tasks", self.src.pos(holder), 'add generate="…" or <task> elements')
        if n_tasks is not None and n_tasks > len(elems):
            raise AbteError(f"--tasks {n_tasks} asks for more than the {len(elems)} tasks listed",
                            self.src.pos(holder if holder is not None else elems[0]))
        self.unique(elems, "id", "task id")
        chosen = elems if n_tasks is None else elems[:n_tasks]
        tasks = []
        for e in chosen:
            self.known(e, "type", task_types, "task type")
            tasks.append(Task(e.get("id"), task_types[e.get("type")], *self.point(e, world, f"task '{e.get('id')}'")))
        return tuple(tasks), None

    def auction(self, elem) -> AuctionConfig:
        d = AuctionConfig()
        return AuctionConfig(elem.get("order", d.order) if elem is not None else d.order,
                             self.number(elem, "reply_timeout", d.reply_timeout, rule="positive", what="auction "))

    def grammar(self, elem) -> Path:
        grammar = (self.folder / elem.get("grammar")).resolve()
        if not grammar.is_file():
            raise AbteError(f"grammar file '{elem.get('grammar')}' does not exist", self.src.pos(elem, "grammar"),
                            "a relative path is resolved against the scenario file's folder")
        return grammar

    def evolution(self, elem) -> EvolutionConfig:
        """The GE engine's own config; XML names follow SPEC (``max_depth`` is the tree depth bound)."""
        d = EvolutionConfig()
        ints = {"population": "positive", "generations": "nonneg", "max_depth": "positive",
                "max_derivation_depth": "positive", "tournament_size": "positive", "elite": "nonneg",
                "codon_size": "positive", "genome_length": "positive", "wraps": "nonneg", "seed": None,
                "max_init_depth": "positive"}
        values = {EVOLUTION_NAMES.get(k, k): self.number(elem, k, getattr(d, EVOLUTION_NAMES.get(k, k)), kind=int,
                                                         rule=r, what="evolution ") for k, r in ints.items()}
        for k in ("crossover_probability", "mutation_probability"):
            values[k] = self.number(elem, k, getattr(d, k), rule="fraction", what="evolution ")
        for k in ("initialisation", "crossover", "mutation", "replacement"):
            name = EVOLUTION_NAMES.get(k, k)
            values[name] = elem.get(k, getattr(d, name))
        try:
            return EvolutionConfig(**values)
        except AbteError as err:
            raise AbteError(err.message, self.src.pos(elem), err.hint) from None

    def fitness(self, elem) -> FitnessConfig:
        d = FitnessConfig()
        if elem is None:
            return d
        weights = {k: self.number(elem, k, getattr(d, k), rule="nonneg", what="fitness ")
                   for k in ("alpha", "beta", "gamma", "unfinished_penalty")}
        return FitnessConfig(**weights, formula=elem.get("formula", d.formula))

    def simulation(self, elem) -> SimulationConfig:
        d = SimulationConfig()
        if elem is None:
            return d
        return SimulationConfig(
            self.number(elem, "max_ticks", d.max_ticks, kind=int, rule="positive", what="simulation "),
            self.number(elem, "max_root_failures", d.max_root_failures, kind=int, rule="positive", what="simulation "),
            self.number(elem, "stop_energy", d.stop_energy, rule="fraction", what="simulation "))

    def warn_unserved(self, scenario: Scenario) -> None:
        """A task type no robot type can do is legal (its tasks stay undone) but almost always a slip."""
        for t in scenario.task_types:
            if all(rt.capability(t.name) <= 0 for rt in scenario.robot_types):
                self.warnings.append(f"{self.src.path}: warning: no robot type can do task type '{t.name}'")


# ---------------------------------------------------------------------------------------------- generating

def generate_team(robot_types, groups: int, start: tuple[int, int]) -> tuple[Robot, ...]:
    """``groups`` groups of one robot per type, ids ``<type>-<group>``, ordered group by group."""
    return tuple(Robot(f"{rt.name}-{g}", rt, *start) for g in range(1, groups + 1) for rt in robot_types)


def generate_tasks(task_types, count: int, free: list[tuple[int, int]], rng: random.Random) -> tuple[Task, ...]:
    """``count`` tasks ``T1..Tn`` on distinct free points; every block of k tasks (k task types) holds
    one task of each type in a shuffled order, so every prefix of a multiple of k has equal shares,
    as in the authors' task list."""
    types = list(task_types)
    points = rng.sample(free, count)
    kinds: list[TaskType] = []
    while len(kinds) < count:
        block = types[:]
        rng.shuffle(block)
        kinds += block
    return tuple(Task(f"T{i + 1}", kinds[i], x, y) for i, (x, y) in enumerate(points))
