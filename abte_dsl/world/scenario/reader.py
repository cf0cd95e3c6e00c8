"""Reading a scenario file: the schema pass (:mod:`.xsd`), then each semantic check at the place the value
was written, and the generation of a team or task list the file asks for instead of listing one.

Size: over 400 lines, because each section's semantic checks stay beside the attribute they check, so
every message names its own position; the numeric limits live in :mod:`.limits`.
"""

from __future__ import annotations

import math
import random
import re
import unicodedata
from dataclasses import fields, replace
from pathlib import Path

from ...bt.nodes import check_name
from ...bt.xmlsafe import Source, read_xml
from ...atomic import refusal
from ...errors import AbteError, GrammarError, Position, ScenarioError, did_you_mean, excerpt, raise_all, raises
from ...ge.evolution import EvolutionConfig
from ...plugins import Element, Plugin, PluginError, Plugins
from .limits import (
    EVOLUTION_LIMITS,
    LIMITS_HINT,
    MAX_INT,
    MAX_NUMBER,
    MAX_OBSTACLES,
    MAX_POINTS,
    MAX_ROBOTS,
    MAX_SEED,
    MAX_SIDE,
    MAX_TASKS,
    MAX_TYPES,
    check_overrides,
)
from .records import (
    AuctionConfig,
    FitnessConfig,
    GeeseConfig,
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
                  energy: float | None = None, plugins: Plugins | None = None) -> Scenario:
    """Read and check a scenario; ``tasks`` keeps the first N of an explicit list (or generates N),
    ``groups`` replaces the team by that many generated groups, ``energy`` sets every robot's E0.
    ``plugins`` are those the run uses (``abte --plugin``, :meth:`Plugins.installed`); the ones the
    scenario names are added from the installed plugins. Raises :class:`ScenarioError` with every error
    found (a :class:`PluginError` for a plugin that cannot be had)."""
    return read_scenario_warned(path, tasks=tasks, groups=groups, energy=energy, plugins=plugins)[0]


@raises(ScenarioError)
def read_scenario_warned(path: str | Path, *, tasks: int | None = None, groups: int | None = None,
                         energy: float | None = None, plugins: Plugins | None = None) -> tuple[Scenario, list[str]]:
    """:func:`read_scenario`, and the scenario's warnings as ``abte check`` gives them (walled-in tasks, …)."""
    check_overrides(tasks, groups, energy)
    return _Reader(read_xml(path), plugins or Plugins()).scenario(tasks, groups, energy)


@raises(ScenarioError)
def check_file(path: str | Path, palette=None, plugins: Plugins | None = None) -> list[str]:
    """``abte check`` for a scenario: its warnings; raises :class:`ScenarioError` with every error found.
    With a palette, a task type whose ``Is<Type>``/``Execute<Type>`` leaves it lacks is a warning:
    trees checked against that palette could never execute such tasks. The scenario's grammar is checked
    too, against the palette (and the leaves of the scenario's plugins) and the evolution's depth bounds,
    so that what passes here also runs; its warnings follow the scenario's."""
    scenario, warnings = _Reader(read_xml(path), plugins or Plugins()).scenario(None, None, None)
    if palette is not None:
        palette = palette | scenario.plugins.models()
    warnings += check_grammar_of(scenario, palette)
    if palette is not None:
        for t in scenario.task_types:
            missing = [n for n in (f"Is{t.name}", f"Execute{t.name}") if n not in palette]
            if missing:
                warnings.append(f"{path}: warning: task type '{t.name}' has no "
                                + " or ".join(f"<{n}>" for n in missing) + " in the node palette")
    return warnings


def check_grammar_of(scenario: Scenario, palette, path: str | Path | None = None) -> list[str]:
    """The scenario's grammar (or the one at ``path`` that replaces it) checked as an execution grammar:
    one that derives behavior trees of ``palette``'s nodes within the evolution's depth bounds. Its
    warnings; raises :class:`GrammarError`. A grammar for another problem (a string match) passes
    ``abte grammar check`` but no scenario can evolve with it, so every command that runs a scenario
    calls this before any work."""
    from ...ge.grammar import check_grammar, read_grammar

    grammar = read_grammar(path or scenario.grammar)
    if not grammar.is_tree:
        raise GrammarError("the grammar derives no behavior tree (none of its terminals holds an XML tag)",
                           Position(str(path or scenario.grammar)),
                           'an execution grammar writes "<Sequence>" … "</Sequence>"')
    return check_grammar(grammar, palette, scenario.evolution.max_derivation_depth, scenario.evolution.max_tree_depth)


class _Skip(Exception):
    """A check that cannot be made because something it depends on was already reported."""


class _Reader:
    """One scenario file: the schema pass, then each semantic check where the value was written."""

    def __init__(self, source: Source, plugins: Plugins):
        self.src = source
        self.plugins = plugins
        self.named: tuple[Plugin, ...] = ()  # the plugins the scenario names
        self.folder = Path(source.path).resolve().parent
        self.warnings: list[str] = []
        self.errors: list[AbteError] = []
        self.broken: set[str] = set()  # names whose definition had an error (not reported again where used)

    def attempt(self, check, *args, default=None):
        """``check(*args)``, or ``default`` with the error kept, so that one file reports all its errors."""
        try:
            return check(*args)
        except AbteError as err:
            self.errors.append(err)
        except _Skip:
            pass
        return default

    def scenario(self, n_tasks, n_groups, energy) -> tuple[Scenario, list[str]]:
        root = self.src.root
        if root.tag != "scenario":
            raise ScenarioError(f"<{root.tag}> is not a scenario", self.src.pos(root), "the top element is <scenario>")
        extensions = self.name_plugins(root)
        if not schema(extensions).validate(root.getroottree()):
            raise_all([schema_error(self.src, entry, extensions) for entry in schema(extensions).error_log])
        world = self.attempt(self.world, root.find("world"))
        elements = self.attempt(self.elements, root.find("world"), world, default=()) if world else ()
        task_types = self.task_types(root.findall("task_type"))
        robot_types = self.robot_types(root.findall("robot_type"), task_types, energy)
        team = self.attempt(self.team, root, robot_types, world, n_groups, default=((), None)) if world else None
        tasks = self.attempt(self.tasks, root, task_types, world, n_tasks, default=((), None)) if world else None
        evolution = root.find("evolution")
        sections = dict(auction=self.attempt(self.auction, root.find("auction")),
                        grammar=self.attempt(self.grammar, evolution), evolution=self.attempt(self.evolution, evolution),
                        fitness=self.attempt(self.fitness, root.find("fitness")),
                        simulation=self.attempt(self.simulation, root.find("simulation")))
        raise_all(self.errors)
        scenario = Scenario(
            name=root.get("name"), path=self.src.path, world=world, task_types=tuple(task_types.values()),
            robot_types=tuple(robot_types.values()), robots=team[0], tasks=tasks[0], **sections,
            geese=self.attempt(self.geese, root.find("geese"), default=GeeseConfig()),
            groups=team[1], task_seed=tasks[1], plugins=self.plugins, elements=elements)
        self.warn_unserved(scenario)
        self.warn_walled_in(scenario, root)
        return scenario, self.warnings

    # -- plugins -------------------------------------------------------------------------------

    def name_plugins(self, root) -> tuple[tuple[str, str, str], ...]:
        """The plugins of ``<scenario plugins="…">`` (names apart by spaces or commas), added to the run's
        from the installed ones; the schema extensions of their elements."""
        names = list(dict.fromkeys(n for n in re.split(r"[\s,]+", root.get("plugins", "")) if n))
        self.plugins = self.plugins.with_names(names, self.src.pos(root, "plugins"))
        self.named = tuple(self.plugins.get(n) for n in names)
        return tuple((p.name, e.tag, e.schema) for p in self.named for e in p.elements)

    def elements(self, elem, world: WorldMap) -> tuple[tuple[str, tuple], ...]:
        """The named plugins' elements inside ``<world>``, each read by its plugin, grouped by tag."""
        defined = {e.tag: (p, e) for p in self.named for e in p.elements}
        reader = ElementReader(self, world)
        records: dict[str, list] = {}
        for child in elem:
            if child.tag in defined:
                record = self.attempt(self.element, child, *defined[child.tag], reader)
                records.setdefault(child.tag, []).append(record)
        return tuple((tag, tuple(r for r in rs if r is not None)) for tag, rs in records.items())

    def element(self, child, plugin: Plugin, element: Element, reader: ElementReader):
        try:
            return element.read(child, reader)
        except AbteError:
            raise
        except Exception as err:  # noqa: BLE001 - a plugin's reader failed on this element
            raise PluginError(f"plugin '{plugin.name}' cannot read <{child.tag}>: {type(err).__name__}: {err}",
                              self.src.pos(child)) from None

    def term(self, elem) -> tuple[str, float]:
        """``<term name=… weight=…/>``: a fitness term of a plugin the scenario names."""
        name = elem.get("name")
        offered = {t.name for p in self.named for t in p.terms}
        if name not in offered:
            owner = self.plugins.owner("fitness term", name)
            raise ScenarioError(f"unknown fitness term '{name}'", self.src.pos(elem, "name"),
                            f'name its plugin: <scenario plugins="{owner.name}">' if owner
                            else did_you_mean(name, offered, lambda s: f"'{s}'")
                            or "a fitness term comes from a plugin the scenario names")
        return name, self.number(elem, "weight", what=f"term '{name}': ")

    # -- numbers -------------------------------------------------------------------------------

    def number(self, elem, attr: str, default=None, kind=float, rule: str | None = None, what: str = "",
               high: float | None = None):
        """``elem``'s ``attr`` as ``kind``, finite and at most ``high`` in size (:data:`MAX_INT` or
        :data:`MAX_NUMBER` by default); ``rule`` is ``positive``, ``nonneg`` or ``fraction``."""
        raw = elem.get(attr) if elem is not None else None
        if raw is None:
            return default
        high = high if high is not None else (MAX_INT if kind is int else MAX_NUMBER)
        shown = raw if len(raw) <= 24 else f"{raw[:20]}… ({len(raw)} characters)"
        try:
            value = int(raw) if kind is int else float(raw)
        except ValueError:  # Python refuses integers of over 4300 digits
            value = math.inf
        if (kind is not int and not math.isfinite(value)) or abs(value) > high:
            raise ScenarioError(f"{what}{attr} is out of range, got {shown}", self.src.pos(elem, attr),
                                f"at most {high:,}; {LIMITS_HINT}" if kind is int
                                else f"at most {high:g}; {LIMITS_HINT}")
        ok = {"positive": value > 0, "nonneg": value >= 0, "fraction": 0 <= value <= 1, None: True}[rule]
        if not ok:
            need = {"positive": "positive", "nonneg": ">= 0", "fraction": "between 0 and 1"}[rule]
            raise ScenarioError(f"{what}{attr} must be {need}, got {shown}", self.src.pos(elem, attr))
        return value

    def identifier(self, elem, attr: str, what: str) -> str:
        """A name the project uses as a node name or a file name: BT.CPP's rules, no control characters."""
        name = elem.get(attr)
        bad = [c for c in name if unicodedata.category(c) in ("Cc", "Cf", "Zl", "Zp")]
        if bad:
            raise ScenarioError(f"{what} {excerpt(name)} contains the control character {bad[0]!r}", self.src.pos(elem, attr),
                                "names are printable text")
        check_name(name, what, self.src.pos(elem, attr))
        return name

    def limit(self, count: int, most: int, what: str, elem) -> None:
        if count > most:
            raise ScenarioError(f"{count} {what}, over the limit of {most}", self.src.pos(elem), LIMITS_HINT)

    def point(self, elem, world: WorldMap, what: str) -> tuple[int, int]:
        if (elem.get("x") is None) != (elem.get("y") is None):
            given, missing = ("x", "y") if elem.get("y") is None else ("y", "x")
            raise ScenarioError(f"{what} has {given} but no {missing}", self.src.pos(elem, given),
                                "give both coordinates, or neither to start at the world's start")
        x, y = (self.number(elem, k, kind=int, high=MAX_SIDE, what=f"{what}: ") for k in ("x", "y"))
        if not world.inside(x, y):
            raise ScenarioError(f"{what} at ({x}, {y}) lies outside the {world.width} x {world.height} map",
                                self.src.pos(elem), f"coordinates run 0..{world.width} and 0..{world.height}")
        blocker = world.obstacle_at(x, y)
        if blocker is not None:
            raise ScenarioError(f"{what} at ({x}, {y}) lies inside the obstacle {blocker}", self.src.pos(elem))
        return x, y

    def unique(self, elems, attr: str, what: str) -> None:
        seen: dict[str, int] = {}
        for elem in elems:
            key = elem.get(attr)
            if key in seen:
                raise ScenarioError(f"{what} '{key}' is defined twice", self.src.pos(elem, attr),
                                    f"first defined on line {seen[key]}")
            seen[key] = self.src.pos(elem).line

    # -- sections ------------------------------------------------------------------------------

    def world(self, elem) -> WorldMap:
        width = self.number(elem, "width", kind=int, rule="positive", what="world ", high=MAX_SIDE)
        height = self.number(elem, "height", kind=int, rule="positive", what="world ", high=MAX_SIDE)
        if (width + 1) * (height + 1) > MAX_POINTS:
            raise ScenarioError(f"the {width} x {height} map has {(width + 1) * (height + 1):,} points, over the limit "
                                f"of {MAX_POINTS:,}", self.src.pos(elem), LIMITS_HINT)
        factor = self.number(elem, "energy_factor", rule="nonneg", what="world ")
        self.limit(len(elem.findall("obstacle")), MAX_OBSTACLES, "obstacles", elem)
        obstacles = tuple(self.obstacle(o) for o in elem.findall("obstacle"))
        world = WorldMap(width, height, factor, (width // 2, height // 2), obstacles)
        start = elem.find("start")
        if start is not None:
            world = replace(world, start=self.point(start, world, "the start"))
        elif world.obstacle_at(*world.start):
            raise ScenarioError(f"the default start {world.start} lies inside an obstacle", self.src.pos(elem),
                                "add <start x=… y=…/> on a free point")
        return world

    def obstacle(self, elem) -> Obstacle:
        o = Obstacle(*(self.number(elem, k, kind=int, what="obstacle ") for k in ("x_min", "x_max", "y_min", "y_max")))
        for low, high in (("x_min", "x_max"), ("y_min", "y_max")):
            if getattr(o, low) > getattr(o, high):
                raise ScenarioError(f"obstacle {low} {getattr(o, low)} exceeds {high} {getattr(o, high)}",
                                    self.src.pos(elem, low))
        return o

    def task_types(self, elems) -> dict[str, TaskType]:
        self.attempt(self.limit, len(elems), MAX_TYPES, "task types", elems[0])
        self.attempt(self.unique, elems, "name", "task type")
        types = {}
        for e in elems:
            kind = self.attempt(self.task_type, e)
            if kind is None:
                self.broken.add(e.get("name"))
            else:
                types.setdefault(kind.name, kind)
        return types

    def task_type(self, e) -> TaskType:
        what = f"task type '{e.get('name')}': "
        return TaskType(self.identifier(e, "name", "task type name"), self.number(e, "priority", kind=int, what=what),
                        self.number(e, "time_limit", rule="positive", what=what),
                        self.number(e, "energy_rate", rule="nonneg", what=what),
                        self.number(e, "workload", rule="positive", what=what))

    def robot_types(self, elems, task_types: dict[str, TaskType], energy: float | None) -> dict[str, RobotType]:
        self.attempt(self.limit, len(elems), MAX_TYPES, "robot types", elems[0])
        self.attempt(self.unique, elems, "name", "robot type")
        types = {}
        for e in elems:
            kind = self.attempt(self.robot_type, e, task_types, energy)
            if kind is None:
                self.broken.add(e.get("name"))
            else:
                types.setdefault(kind.name, kind)
        return types

    def robot_type(self, e, task_types: dict[str, TaskType], energy: float | None) -> RobotType:
        what = f"robot type '{e.get('name')}': "
        name = self.identifier(e, "name", "robot type name")
        caps = self.capabilities(e, task_types, what)
        if not any(value > 0 for _, value in caps):
            raise ScenarioError(f"robot type '{name}' can do no task", self.src.pos(e),
                                "give it a positive <capability> for at least one task type")
        e0 = self.number(e, "energy", rule="positive", what=what)
        return RobotType(name, self.number(e, "speed", rule="positive", what=what),
                         e0 if energy is None else float(energy), caps)

    def capabilities(self, elem, task_types, what: str) -> tuple[tuple[str, float], ...]:
        caps = elem.findall("capability")
        self.unique(caps, "task", f"{what}capability for")
        for c in caps:
            self.known(c, "task", task_types, "task type")
        values = []
        for c in caps:
            value = self.number(c, "value", what=f"{what}capability for {c.get('task')}: ")
            if value < 0:
                raise ScenarioError(f"{what}capability for {c.get('task')} must be >= 0, got {c.get('value')}",
                                    self.src.pos(c, "value"), "0 means the robot cannot do that task type")
            values.append((c.get("task"), value))
        return tuple(values)

    def known(self, elem, attr: str, names, what: str) -> None:
        name = elem.get(attr)
        if name in self.broken:
            raise _Skip()
        if name not in names:
            raise ScenarioError(f"unknown {what} '{name}'", self.src.pos(elem, attr),
                                did_you_mean(name, names, lambda s: f"'{s}'") or f"{what}s here: " + ", ".join(names))

    def team(self, root, robot_types: dict[str, RobotType], world: WorldMap,
             n_groups: int | None) -> tuple[tuple[Robot, ...], int | None]:
        team = root.find("team")
        elems = root.findall("robot") if team is None else team.findall("robot")
        groups = self.number(team, "groups", kind=int, rule="positive", what="team ", high=MAX_ROBOTS)
        if groups is not None and elems:
            raise ScenarioError("<team groups=…> cannot also list robots", self.src.pos(elems[0]),
                                "either generate groups or list <robot> elements")
        if n_groups is not None:
            if n_groups < 1:
                raise ScenarioError(f"--groups must be at least 1, got {n_groups}",
                                    self.src.pos(team if team is not None else root))
            groups = n_groups
        if groups is not None:
            self.limit(groups * len(robot_types), MAX_ROBOTS, f"robots ({groups} groups of {len(robot_types)})",
                       team if team is not None else root)
            return generate_team(robot_types.values(), groups, world.start), groups
        if not elems:
            raise ScenarioError("the team has no robots", self.src.pos(team), 'add groups="3" or <robot> elements')
        self.limit(len(elems), MAX_ROBOTS, "robots", elems[0])
        self.attempt(self.unique, elems, "id", "robot id")
        robots = [self.attempt(self.robot, e, robot_types, world) for e in elems]
        return tuple(r for r in robots if r is not None), None

    def robot(self, e, robot_types: dict[str, RobotType], world: WorldMap) -> Robot:
        rid = self.identifier(e, "id", "robot id")
        self.known(e, "type", robot_types, "robot type")
        placed = e.get("x") is not None or e.get("y") is not None
        where = self.point(e, world, f"robot '{rid}'") if placed else world.start
        return Robot(rid, robot_types[e.get("type")], *where)

    def tasks(self, root, task_types: dict[str, TaskType], world: WorldMap,
              n_tasks: int | None) -> tuple[tuple[Task, ...], int | None]:
        holder = root.find("tasks")
        elems = root.findall("task") if holder is None else holder.findall("task")
        count = self.number(holder, "generate", kind=int, rule="nonneg", what="tasks ", high=MAX_TASKS)
        if count is not None and elems:
            raise ScenarioError("<tasks generate=…> cannot also list tasks", self.src.pos(elems[0]),
                                "either generate tasks or list <task> elements")
        if count is not None:
            seed = self.number(holder, "seed", 0, kind=int, high=MAX_SEED)
            count = count if n_tasks is None else n_tasks
            free = world.free_cells()
            if count > len(free):
                raise ScenarioError(f"cannot place {count} tasks on the {len(free)} free points of the map",
                                    self.src.pos(holder, "generate"), "ask for fewer tasks or a larger map")
            return generate_tasks(task_types.values(), count, free, random.Random(seed)), seed
        if not elems:
            raise ScenarioError("the scenario has no tasks", self.src.pos(holder),
                                'add generate="…" or <task> elements')
        if n_tasks is not None and n_tasks > len(elems):
            raise ScenarioError(f"--tasks {n_tasks} asks for more than the {len(elems)} tasks listed",
                                Position(self.src.path),
                                f"give at most {len(elems)}, or let the scenario generate tasks")
        self.limit(len(elems), MAX_TASKS, "tasks", elems[0])
        self.attempt(self.unique, elems, "id", "task id")
        chosen = elems if n_tasks is None else elems[:n_tasks]
        tasks = [self.attempt(self.task, e, task_types, world) for e in chosen]
        return tuple(t for t in tasks if t is not None), None

    def task(self, e, task_types: dict[str, TaskType], world: WorldMap) -> Task:
        tid = self.identifier(e, "id", "task id")
        self.known(e, "type", task_types, "task type")
        return Task(tid, task_types[e.get("type")], *self.point(e, world, f"task '{tid}'"))

    def auction(self, elem) -> AuctionConfig:
        d = AuctionConfig()
        return AuctionConfig(elem.get("order", d.order) if elem is not None else d.order,
                             self.number(elem, "reply_timeout", d.reply_timeout, rule="positive", what="auction "))

    def grammar(self, elem) -> Path:
        """The grammar file's path: a regular file (never a folder, a device or a file of /proc)."""
        named, where = excerpt(elem.get("grammar"), 160), self.src.pos(elem, "grammar")
        try:
            grammar = (self.folder / elem.get("grammar")).resolve()
            found = grammar.exists()
        except (OSError, ValueError):
            found = False
        if not found:
            raise ScenarioError(f"grammar file {named} does not exist", where,
                                "a relative path is resolved against the scenario file's folder")
        refused = refusal(grammar)
        if refused:
            raise ScenarioError(f"grammar file {named} is {refused}", where, "name a grammar file (.bnf)")
        return grammar

    def evolution(self, elem) -> EvolutionConfig:
        """The GE engine's own config; XML names follow SPEC (``max_depth`` is the tree depth bound)."""
        d = EvolutionConfig()
        ints = {"population": "positive", "generations": "nonneg", "max_depth": "positive",
                "max_derivation_depth": "positive", "tournament_size": "positive", "elite": "nonneg",
                "codon_size": "positive", "genome_length": "positive", "wraps": "nonneg", "seed": None,
                "max_init_depth": "positive", "max_replace_depth": "positive", "futures": "positive"}
        values = {EVOLUTION_NAMES.get(k, k): self.number(elem, k, getattr(d, EVOLUTION_NAMES.get(k, k)), kind=int,
                                                         rule=r, what="evolution ", high=EVOLUTION_LIMITS.get(k))
                  for k, r in ints.items()}
        for k in ("crossover_probability", "mutation_probability", "neighbours"):
            values[k] = self.number(elem, k, getattr(d, k), rule="fraction", what="evolution ")
        for k in ("initialisation", "crossover", "mutation", "replacement", "duplicates"):
            name = EVOLUTION_NAMES.get(k, k)
            values[name] = elem.get(k, getattr(d, name))
        try:
            return EvolutionConfig(**values)
        except AbteError as err:
            raise ScenarioError(err.message, self.src.pos(elem), err.hint) from None

    def fitness(self, elem) -> FitnessConfig:
        d = FitnessConfig()
        if elem is None:
            return d
        weights = {k: self.number(elem, k, getattr(d, k), rule="nonneg", what="fitness ")
                   for k in ("alpha", "beta", "gamma", "unfinished_penalty")}
        terms = elem.findall("term")
        self.unique(terms, "name", "fitness term")
        return FitnessConfig(**weights, formula=elem.get("formula", d.formula),
                             terms=tuple(self.term(t) for t in terms))

    def simulation(self, elem) -> SimulationConfig:
        d = SimulationConfig()
        if elem is None:
            return d
        return SimulationConfig(
            self.number(elem, "max_ticks", d.max_ticks, kind=int, rule="positive", what="simulation "),
            self.number(elem, "max_root_failures", d.max_root_failures, kind=int, rule="positive", what="simulation "),
            self.number(elem, "stop_energy", d.stop_energy, rule="fraction", what="simulation "))

    def warn_walled_in(self, scenario: Scenario, root) -> None:
        """A task no robot can reach (obstacles wall it in) is legal (it stays undone) but worth a warning."""
        if not scenario.world.obstacles or not scenario.tasks:
            return
        reached = scenario.world.reachable({(r.x, r.y) for r in scenario.robots})
        listed = {e.get("id"): e for e in root.iter("task")}
        for t in scenario.tasks:
            if not reached(t.x, t.y):
                where = self.src.pos(listed.get(t.id, root.find("tasks") if root.find("tasks") is not None else root))
                self.warnings.append(f"{where}: warning: task '{t.id}' at ({t.x}, {t.y}) is walled in by obstacles: "
                                     "no robot can reach it, so it stays undone")

    def geese(self, elem) -> GeeseConfig:
        """``<geese>``: every attribute optional, named as :class:`GeeseConfig`'s fields."""
        d = GeeseConfig()
        if elem is None:
            return d
        values = {f.name: self.number(elem, f.name, getattr(d, f.name), kind=type(getattr(d, f.name)),
                                      rule="fraction" if f.name.endswith("probability") else "nonneg", what="geese ")
                  for f in fields(GeeseConfig) if f.name != "seed"}
        try:
            return GeeseConfig(**values)
        except AbteError as err:
            raise ScenarioError(err.message, self.src.pos(elem), err.hint) from None

    def warn_unserved(self, scenario: Scenario) -> None:
        """A task type no robot type can do is legal (its tasks stay undone) but almost always a slip."""
        for t in scenario.task_types:
            if all(rt.capability(t.name) <= 0 for rt in scenario.robot_types):
                self.warnings.append(f"{self.src.path}: warning: no robot type can do task type '{t.name}'")


class ElementReader:
    """What a plugin's :class:`~abte_dsl.plugins.Element` reads its element with: the reader's own
    checks, each error at the element's line and column. ``world`` is the map as read so far."""

    def __init__(self, reader: _Reader, world: WorldMap):
        self._reader, self.world = reader, world

    def number(self, elem, attr: str, default=None, kind=float, rule: str | None = None):
        """``elem``'s ``attr`` as ``kind`` (``float`` or ``int``), finite and within the limits; ``rule``
        is ``positive``, ``nonneg`` or ``fraction``; ``default`` when it is not written."""
        return self._reader.number(elem, attr, default, kind, rule, what=f"<{elem.tag}> ")

    def point(self, elem, what: str = "") -> tuple[int, int]:
        """``elem``'s ``x`` and ``y``: a free point of the map."""
        return self._reader.point(elem, self.world, what or f"<{elem.tag}>")

    def position(self, elem, attr: str | None = None) -> Position:
        """Where ``elem`` (or its ``attr``) stands in the file, for an error of the plugin's own."""
        return self._reader.src.pos(elem, attr)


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
