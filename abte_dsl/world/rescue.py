"""The Disaster Rescue world: robots' bodies, tasks' states, obstacles, and the leaves that act on them.

Each robot has its own clock; an action takes simulated time by advancing that clock, and completes in
the tick that starts it (leaves return SUCCESS or FAILURE, never RUNNING). The discrete-event loop of
:mod:`abte_dsl.world.simulate` always ticks the robot whose clock is smallest, so robots still interleave in
time order. Costs are those of :mod:`abte_dsl.command.cost` (paper Eq. 1-4).

Movement. ``MoveToTask`` walks the Manhattan route, x first then y, and stops on the last free point
before an obstacle (then ``IsBlocked`` holds). ``AvoidObstacle`` takes the shortest obstacle-free
4-connected path to the task. That length comes from a breadth-first search of the integer grid from
the task, one per task, kept and run only as far as the queries so far needed (a detour starts near
its task, so most of the map is never searched): it is exact for any obstacles (overlapping, touching
the border, enclosing a task, which makes the task unreachable), where a closed-form rectangle detour is
exact only for one free-standing rectangle, and a detour from a point already reached costs one list
lookup.

The world is built once and :meth:`World.reset` puts it back in place, so the GE's inner loop neither
copies nor allocates a world per evaluation. Leaves report what they did as
:class:`~abte_dsl.world.events.Event` records, and only when tracing (``Agent.notes`` is a list): the
GE's inner loop builds none. Every leaf is registered once, with its node kind (:func:`leaves`,
:func:`palette_for`).
"""

from __future__ import annotations

from array import array
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from enum import IntEnum

from ..bt.nodes import BUILTINS, NodeModel, Palette
from ..command import cost
from ..plugins import PluginError, Plugins
from ..runtime import Status
from .events import Event, EventKind, Kind
from .extensions import bind as plugged
from .extensions import element_states
from .scenario import Robot, Scenario, Task, WorldMap

SUCCESS, FAILURE = Status.SUCCESS, Status.FAILURE


class TaskState(IntEnum):
    IDLE = 0
    CLAIMED = 1
    ACCOMPLISHED = 2  # executed within its time limit
    TIMED_OUT = 3  # executed, but after its time limit
    HIDDEN = 4  # in the world, unknown to the robots until a leaf reveals it (World.reveal)


# Plain ints for the hot paths (an enum member's attribute lookup costs more than the comparison).
_IDLE, _EXECUTED = int(TaskState.IDLE), int(TaskState.ACCOMPLISHED)  # executed: ACCOMPLISHED or TIMED_OUT
_HIDDEN = int(TaskState.HIDDEN)
IDLE, CLAIMED, ACCOMPLISHED, TIMED_OUT, HIDDEN = TaskState  # the members, as a class attribute lookup costs more


FIELD_SETS = 256  # sets of collapses whose searches a terrain keeps (beyond, it starts again from its own obstacles')


class Terrain:
    """The map's free points and obstacle legs, plus cached shortest-path fields, one per target.

    Obstacles may come down during a run (:meth:`block`, a plugin's collapse) and the terrain is put
    back for the next (:meth:`restore`). The fields are kept per set of obstacles added, so a run that
    meets the same collapses as an earlier one (the GE scores a generation in the same futures again and again)
    finds their searches already made."""

    def __init__(self, world: WorldMap):
        self.map = world
        self.columns = world.width + 1
        self.free = self._free_points(world)
        self.rects = tuple((o.x_min, o.x_max, o.y_min, o.y_max) for o in world.obstacles)
        self.added: tuple = ()  # the rectangles blocked since the start, in order
        self._initial = (bytes(self.free), self.rects)
        self._fields: dict[tuple[int, int], tuple[array, deque]] = {}  # per target: a search, run on demand
        self._by_added: dict[tuple, dict] = {(): self._fields}

    def block(self, x_min: int, x_max: int, y_min: int, y_max: int) -> None:
        """An obstacle, the inclusive rectangle, from now on (clipped to the map)."""
        x0, x1 = max(x_min, 0), min(x_max, self.map.width)
        if x0 <= x1:
            for y in range(max(y_min, 0), min(y_max, self.map.height) + 1):
                self.free[y * self.columns + x0:y * self.columns + x1 + 1] = bytes(x1 - x0 + 1)
        self.rects += ((x_min, x_max, y_min, y_max),)
        self.added += ((x_min, x_max, y_min, y_max),)
        if self.added not in self._by_added and len(self._by_added) > FIELD_SETS:  # futures drawn anew each generation
            self._by_added = {(): self._by_added[()]}
        self._fields = self._by_added.setdefault(self.added, {})

    def restore(self) -> None:
        """The map's own obstacles alone, as at the start of a run."""
        if self.added:
            self.free[:], self.rects = self._initial
            self.added = ()
            self._fields = self._by_added[()]

    def _free_points(self, world: WorldMap) -> bytearray:
        """``world.free(x, y)`` for every point, row by row: every point, less each obstacle's (clipped to
        the map), one slice per obstacle row instead of one call per point."""
        free = bytearray(b"\x01") * (self.columns * (world.height + 1))
        for o in world.obstacles:
            x0, x1 = max(o.x_min, 0), min(o.x_max, world.width)
            if x0 <= x1:
                for y in range(max(o.y_min, 0), min(o.y_max, world.height) + 1):
                    free[y * self.columns + x0:y * self.columns + x1 + 1] = bytes(x1 - x0 + 1)
        return free

    def stop_x(self, x0: int, x1: int, y: int) -> int:
        """Where a walk along row ``y`` from ``x0`` towards ``x1`` ends: ``x1``, or before an obstacle."""
        stop = x1
        for x_min, x_max, y_min, y_max in self.rects:
            if y_min <= y <= y_max:
                if x0 < x_min <= stop:
                    stop = x_min - 1
                elif stop <= x_max < x0:
                    stop = x_max + 1
        return stop

    def stop_y(self, y0: int, y1: int, x: int) -> int:
        stop = y1
        for x_min, x_max, y_min, y_max in self.rects:
            if x_min <= x <= x_max:
                if y0 < y_min <= stop:
                    stop = y_min - 1
                elif stop <= y_max < y0:
                    stop = y_max + 1
        return stop

    def path_length(self, x: int, y: int, tx: int, ty: int) -> int:
        """Shortest obstacle-free path length from (x, y) to (tx, ty); -1 when none exists. A robot that
        an obstacle came down on walks out: its path leaves through the nearest free neighbour; a target
        it came down on is lost."""
        search = self._fields.get((tx, ty))
        if search is None:
            search = self._fields[(tx, ty)] = self._start(tx, ty)
        dist, queue = search
        i = y * self.columns + x
        if self.added:  # obstacles came down in this run
            if not self.free[ty * self.columns + tx]:
                return -1  # on the target
            if not self.free[i] and (x != tx or y != ty):
                return self._walk_out(dist, queue, i)  # on the robot
        if dist[i] < 0 and queue:
            self._search(dist, queue, i)
        return dist[i]

    def _walk_out(self, dist: array, queue: deque, i: int) -> int:
        """From a point an obstacle came down on: through that rubble to the nearest free point, then its
        path; -1 when none has one."""
        cols, size, best = self.columns, len(self.free), -1
        steps, rubble = {i: 0}, deque([i])
        while rubble:
            k = rubble.popleft()
            x = k % cols
            for j in (k - cols, k + cols, k - 1 if x > 0 else -1, k + 1 if x < cols - 1 else -1):
                if not 0 <= j < size or j in steps:
                    continue
                steps[j] = steps[k] + 1
                if self.free[j]:
                    if dist[j] < 0 and queue:
                        self._search(dist, queue, j)
                    if dist[j] >= 0 and (best < 0 or steps[j] + dist[j] < best):
                        best = steps[j] + dist[j]
                elif self._fallen(j % cols, j // cols):
                    rubble.append(j)
        return best

    def _fallen(self, x: int, y: int) -> bool:
        """Whether (x, y) lies under an obstacle that came down in this run."""
        return any(x_min <= x <= x_max and y_min <= y <= y_max for x_min, x_max, y_min, y_max in self.added)

    def _start(self, tx: int, ty: int) -> tuple[array, deque]:
        """A breadth-first search from (tx, ty), not yet run: distances (-1: not reached yet) and the queue."""
        dist = array("i", [-1]) * len(self.free)
        start = ty * self.columns + tx
        dist[start] = 0
        return dist, deque([start])

    def _search(self, dist: array, queue: deque, goal: int) -> None:
        """Run the search on until it reaches ``goal`` or runs out. A point's distance is final when it is
        first reached, so a search stopped early and resumed for a farther point gives every point the
        distance a full search would."""
        cols, free, distances = self.columns, self.free, dist  # compiled, a typed view of the array
        size = len(free)
        while queue:
            i = queue.popleft()
            d = distances[i] + 1
            x = i % cols
            for j in (i - cols, i + cols, i - 1 if x > 0 else -1, i + 1 if x < cols - 1 else -1):
                if 0 <= j < size and free[j] and distances[j] < 0:
                    distances[j] = d
                    queue.append(j)
            if distances[goal] >= 0:
                return


class World:
    """Robots and tasks in one map. ``allocation`` gives each robot its ordered task list; with
    ``claiming=True`` robots instead claim the nearest idle task (the greedy baseline). ``hidden`` tasks
    are in the world from the start, unknown to the robots until a leaf reveals them (:meth:`reveal`).

    A plugin's element state (``states``) may take part in every run: ``tick(robot)`` before each root
    tick of a robot (the one with the smallest clock: time-driven events), ``fails(robot, t)`` whether an
    execution attempt of task ``t`` fails (its time and energy spent, the task still pending), and
    ``executed(robot, t)`` after one succeeds. ``future`` names the run's draw of a stochastic world: a
    state's ``reset()`` reads it to seed its own draws."""

    def __init__(self, world: WorldMap, robots: Sequence[Robot], tasks: Sequence[Task],
                 allocation: Mapping[str, Sequence[str]] | None = None, *, claiming: bool = False,
                 type_names: Sequence[str] = (), terrain: Terrain | None = None, plugins: Plugins | None = None,
                 elements: Mapping[str, tuple] | None = None, hidden: Mapping[str, Sequence[Task]] | None = None,
                 future: object = 0):
        self.map = world
        self.terrain = terrain or Terrain(world)
        self.future = future
        hidden = hidden or {}
        self.tasks = tuple(tasks) + tuple(t for ts in hidden.values() for t in ts)
        self.hidden_by = hidden_indices(len(tasks), hidden)  # an element's tag -> the tasks it hides
        self.task_index = {t.id: i for i, t in enumerate(self.tasks)}
        self.task_x = [t.x for t in self.tasks]
        self.task_y = [t.y for t in self.tasks]
        self.task_type = [t.type.name for t in self.tasks]
        self.type_names = tuple(dict.fromkeys([*type_names, *self.task_type]))
        self.task_limit = [t.type.time_limit if t.type.time_limit is not None else float("inf") for t in self.tasks]
        self._initial_state = (IDLE,) * len(tasks) + (HIDDEN,) * (len(self.tasks) - len(tasks))
        self._initial_owner = (-1,) * len(self.tasks)
        self.revealed: list[int] = []  # tasks revealed in the run and not yet handed to the command layer
        self.state = list(self._initial_state)
        self.owner = list(self._initial_owner)
        self.changes = 0  # how often the leaves changed a task's state or owner, or gave a task up
        self.claiming = claiming
        allocation = allocation or {}
        self.agents = tuple(Agent(self, i, r, [self.task_index[t] for t in allocation.get(r.id, ())])
                            for i, r in enumerate(robots))
        self.agent_index = {a.robot.id: a for a in self.agents}
        self.plugins = plugins or Plugins()
        check_plugin_leaves(self.plugins, self.type_names)
        self.elements = dict(elements or {})  # a plugin element's tag -> the scenario's records of it
        self.states = element_states(self, self.plugins, self.elements)  # tag -> the world's state for them
        self.parts = tuple(self.states.values())
        self.ticking = hooks(self.parts, "tick")
        self.trials = hooks(self.parts, "fails")
        self.completions = hooks(self.parts, "executed")

    def reset(self) -> None:
        """Back to the initial state, in place (the lists stay the same objects: agents hold them)."""
        self.state[:] = self._initial_state
        self.owner[:] = self._initial_owner
        self.changes = 0
        self.revealed.clear()
        self.terrain.restore()
        for agent in self.agents:
            agent.reset()
        for part in self.parts:
            part.reset()

    def reveal(self, t: int) -> bool:
        """Make the hidden task ``t`` known (idle: a robot that claims may take it; the command layer
        auctions it among the live robots); whether it was hidden."""
        if self.state[t] != _HIDDEN:
            return False
        self.state[t] = IDLE
        self.changes += 1
        self.revealed.append(t)
        return True

    def part_marks(self) -> tuple:
        """The marks of the plugins' element states (:class:`~abte_dsl.plugins.Element`)."""
        marks = []
        for part in self.parts:
            marks.append(part.mark())
        return tuple(marks)

    def agent(self, robot_id: str) -> Agent:
        return self.agent_index[robot_id]

    def count(self, state: TaskState) -> int:
        return sum(1 for s in self.state if s == state)


class Agent:
    """One robot's body in the world and the leaves that act on it (bound by palette name in :func:`leaves`)."""

    __slots__ = ("world", "index", "robot", "queue", "e0", "speed", "factor", "check_level", "exec_energy",
                 "exec_time", "dropped", "_no_drops", "notes", "x", "y", "energy", "clock", "distance", "current",
                 "current_type", "head", "blocked")

    def __init__(self, world: World, index: int, robot: Robot, queue: list[int]):
        self.world, self.index, self.robot, self.queue = world, index, robot, queue
        rt = robot.type
        self.e0, self.speed, self.factor = rt.energy, rt.speed, world.map.energy_factor
        self.check_level = cost.CHECK_THRESHOLD * rt.energy
        caps = [rt.capability(t.type.name) for t in world.tasks]
        self.exec_energy = [cost.execution_energy(t.type.energy_rate, t.type.workload, c) if c > 0 else -1.0
                            for t, c in zip(world.tasks, caps)]
        self.exec_time = [cost.execution_time(t.type.workload, c) if c > 0 else -1.0
                          for t, c in zip(world.tasks, caps)]
        self.dropped = bytearray(len(world.tasks))
        self._no_drops = bytes(len(world.tasks))
        self.notes: list[Event] | None = None  # what the leaves did, when tracing
        self.reset()

    def reset(self) -> None:
        self.x, self.y = self.robot.x, self.robot.y
        self.energy = self.e0
        self.clock = 0.0
        self.distance = 0.0
        self.current = -1
        self.current_type = ""
        self.head = 0
        self.blocked = False
        if 1 in self.dropped:  # few runs give a task up: looking costs less than clearing
            self.dropped[:] = self._no_drops
        if self.notes is not None:
            self.notes.clear()

    def snapshot(self) -> tuple:
        """Everything of the world a leaf of this robot reads and may change, as one value: from two
        equal snapshots the same leaves do the same things. (What :meth:`reset` puts back, and the tasks'
        states and owners.)"""
        w = self.world
        return (self.x, self.y, self.energy, self.clock, self.distance, self.current, self.current_type, self.head,
                self.blocked, bytes(self.dropped), tuple(w.state), tuple(w.owner)) + w.part_marks()

    def mark(self) -> tuple:
        """:meth:`snapshot` for telling two moments of one run apart, cheaper: the tasks' states and owners
        and the robot's drops by how often they changed (``World.changes``: each change is counted, none
        is undone within a run), and the plugins' element states by their own marks."""
        mark = (self.x, self.y, self.energy, self.clock, self.distance, self.current, self.current_type, self.head,
                self.blocked, self.world.changes)
        return mark + self.world.part_marks() if self.world.parts else mark

    # -- state ---------------------------------------------------------------------------------

    def pending(self, t: int) -> bool:
        """Still to do for this robot: not executed by anyone, not given up by this robot."""
        owner = self.world.owner[t]
        return self.world.state[t] < _EXECUTED and not self.dropped[t] and (owner < 0 or owner == self.index)

    def remaining(self) -> list[int]:
        """The allocated tasks still pending for this robot, in its order."""
        return [t for t in self.queue[self.head:] if self.pending(t)]

    def next_allocated(self) -> int:
        """The first pending task of the allocation, or -1. Allocated tasks only ever stop being pending,
        so ``head`` moves forward only and the scan is amortised O(1) per tick."""
        queue, head = self.queue, self.head
        state, owner, dropped = self.world.state, self.world.owner, self.dropped
        me = self.index
        while head < len(queue):
            t = queue[head]
            if state[t] < _EXECUTED and not dropped[t] and (owner[t] < 0 or owner[t] == me):
                self.head = head
                return t
            head += 1
        self.head = head
        return -1

    def work_done(self) -> bool:
        if self.world.claiming:
            return self.current < 0 and self._nearest_idle() < 0
        return self.next_allocated() < 0

    def event(self, kind: Kind, t: int = -1, *, steps: int = 0, cause: str = "") -> Event:
        """What just happened to this robot (about task ``t``, if any), where it stands now."""
        task = self.world.tasks[t].id if t >= 0 else ""
        return Event(kind, self.robot.id, self.clock, self.x, self.y, self.energy, task, steps, cause)

    def _note(self, kind: Kind, t: int = -1, *, steps: int = 0, cause: str = "") -> None:
        self.notes.append(self.event(kind, t, steps=steps, cause=cause))

    def record(self, kind: Kind | EventKind, t: int = -1, *, steps: int = 0, cause: str = "") -> None:
        """Report an event (a plugin's leaves report theirs here), kept only when the run is traced."""
        if self.notes is not None:
            self._note(kind, t, steps=steps, cause=cause)

    def _drop(self, t: int, why: str) -> Status:
        self.dropped[t] = 1
        self.world.changes += 1
        if self.world.owner[t] == self.index and self.world.state[t] == CLAIMED:
            self.world.state[t], self.world.owner[t] = IDLE, -1
        self.current, self.current_type = -1, ""
        if self.notes is not None:
            self._note(Kind.GIVE_UP, t, cause=why)
        return FAILURE

    def affordable(self, t: int) -> bool:
        """The reserve rule for travelling there on the Manhattan route and executing it."""
        if self.exec_energy[t] < 0:
            return False
        distance = cost.path_cost(self.x, self.y, self.world.task_x[t], self.world.task_y[t])
        return cost.affordable(self.energy, cost.travel_energy(distance, self.factor) + self.exec_energy[t], self.e0)

    def _move(self, x: int, y: int, distance: float) -> bool:
        """Pay for ``distance`` and stand at (x, y); refuse a move the battery cannot pay for."""
        energy = cost.travel_energy(distance, self.factor)
        if energy > self.energy:
            return False
        self.energy -= energy
        self.clock += cost.travel_time(distance, self.speed)
        self.distance += distance
        self.x, self.y = x, y
        return True

    def walk_to(self, x: int, y: int) -> bool:
        """Walk the shortest obstacle-free path to (x, y), paying its energy and time; ``False``, and no
        step taken, when there is none or the battery cannot pay for it."""
        length = self.world.terrain.path_length(self.x, self.y, x, y)
        return length >= 0 and self._move(x, y, length)

    # -- leaves --------------------------------------------------------------------------------

    def check_state(self) -> Status:
        return SUCCESS if self.energy > self.check_level else FAILURE

    def get_tasks(self) -> Status:
        """Make the next allocated unfinished task current (claim the nearest idle one when claiming);
        a task this robot cannot afford from here is given up, so it goes on to cheaper ones."""
        if self.current >= 0 and self.pending(self.current):
            return SUCCESS
        self.current = -1
        while True:
            t = self._nearest_idle() if self.world.claiming else self.next_allocated()
            if t < 0:
                return FAILURE
            if self.affordable(t):
                break
            self._drop(t, "cannot afford it")
        self.current, self.current_type, self.blocked = t, self.world.task_type[t], False
        if self.world.claiming:
            self.world.state[t], self.world.owner[t] = CLAIMED, self.index
            self.world.changes += 1
        if self.notes is not None:
            self._note(Kind.SELECT, t)
        return SUCCESS

    def _nearest_idle(self) -> int:
        """The idle task nearest on the Manhattan route (ties: listed first) this robot may take."""
        best, best_d = -1, 0
        w = self.world
        for t, s in enumerate(w.state):
            if s == _IDLE and not self.dropped[t] and self.exec_energy[t] >= 0:
                d = cost.path_cost(self.x, self.y, w.task_x[t], w.task_y[t])
                if best < 0 or d < best_d:
                    best, best_d = t, d
        return best

    def move_to_task(self) -> Status:
        t = self.current
        if t < 0:
            return FAILURE
        tx, ty = self.world.task_x[t], self.world.task_y[t]
        terrain = self.world.terrain
        x = terrain.stop_x(self.x, tx, self.y)
        y = terrain.stop_y(self.y, ty, x) if x == tx else self.y
        steps = abs(x - self.x) + abs(y - self.y)
        if not self._move(x, y, steps):
            return FAILURE
        self.blocked = blocked = x != tx or y != ty
        if self.notes is not None:
            self._note(Kind.BLOCKED if blocked else Kind.ARRIVE, t, steps=steps)
        return FAILURE if blocked else SUCCESS

    def avoid_obstacle(self) -> Status:
        t = self.current
        if t < 0 or not self.blocked:
            return FAILURE
        tx, ty = self.world.task_x[t], self.world.task_y[t]
        length = self.world.terrain.path_length(self.x, self.y, tx, ty)
        if length < 0:
            return self._drop(t, "unreachable")
        if not self._move(tx, ty, length):
            return FAILURE
        self.blocked = False
        if self.notes is not None:
            self._note(Kind.DETOUR, t, steps=length)
        return SUCCESS

    def is_blocked(self) -> Status:
        return SUCCESS if self.blocked else FAILURE

    def reach_location(self) -> Status:
        t = self.current
        return SUCCESS if t >= 0 and self.x == self.world.task_x[t] and self.y == self.world.task_y[t] else FAILURE

    def execute(self) -> Status:
        """Perform the current task if the robot stands at it: time sigma/C, energy mu*sigma/C; refused
        (and the task given up) if it would break the reserve. ``Execute<Type>`` checks the type first."""
        t, w = self.current, self.world
        if t < 0 or self.x != w.task_x[t] or self.y != w.task_y[t]:
            return FAILURE
        energy = self.exec_energy[t]
        if not self.pending(t) or not cost.affordable(self.energy, energy, self.e0):
            return self._drop(t, "taken or unaffordable")
        self.energy -= energy
        self.clock += self.exec_time[t]
        if w.trials and self._failed(t):
            return FAILURE
        w.state[t] = ACCOMPLISHED if self.clock <= w.task_limit[t] else TIMED_OUT
        w.owner[t] = self.index
        w.changes += 1
        self.current, self.current_type = -1, ""
        if self.notes is not None:
            self._note(Kind.ACCOMPLISH if w.state[t] == ACCOMPLISHED else Kind.LATE, t)
        for completed in w.completions:
            completed(self, t)
        return SUCCESS

    def _failed(self, t: int) -> bool:
        """Whether a plugin's state makes this attempt at ``t`` fail (its time and energy are spent, the
        task stays pending and current, so the robot may try again)."""
        for fails in self.world.trials:
            if fails(self, t):
                if self.notes is not None:
                    self._note(Kind.FAIL, t)
                return True
        return False


def leaves(world: World, robot_id: str) -> dict[str, Callable[[], Status]]:
    """The Disaster Rescue leaves of one robot, keyed by palette name, then the world's plugins' leaves
    (:func:`~abte_dsl.world.extensions.bind`); ``Is<Type>`` and ``Execute<Type>`` exist for every task
    type the world was given or holds a task of."""
    agent = world.agent(robot_id)
    table = {name: bind(agent) for name, (_, bind) in _registry(world.type_names).items()}
    return table | {name: plugged(leaf, agent, world) for name, leaf in world.plugins.leaves.items()}


def check_plugin_leaves(plugins: Plugins, type_names: Sequence[str]) -> None:
    """No plugin's leaf takes the name of one of the world's own."""
    for name in plugins.leaves.keys() & _registry(type_names).keys():
        raise PluginError(f"leaf '{name}' of plugin {plugins.owner('leaf', name)} is a Disaster Rescue leaf",
                          hint="give the plugin's leaf another name")


def palette_for(world: World) -> Palette:
    """The built-ins plus the world's leaves, each of the kind it is registered as (``trees/nodes.xml``
    declares them alike), and its plugins' leaves, for phenotypes checked without a palette file."""
    own = [NodeModel(name, kind) for name, (kind, _) in _registry(world.type_names).items()]
    return BUILTINS | own | world.plugins.models()


def world_for(scenario: Scenario, robots: Sequence[Robot] | None = None, tasks: Sequence[Task] | None = None,
              allocation: Mapping[str, Sequence[str]] | None = None, *, claiming: bool = False,
              future: object = 0) -> World:
    """The world of ``scenario`` (its map, task types, plugins, their elements and the tasks they hide)
    with ``robots`` and ``tasks`` (default: the scenario's own), in the draw ``future``."""
    return World(scenario.world, scenario.robots if robots is None else robots,
                 scenario.tasks if tasks is None else tasks, allocation, claiming=claiming,
                 type_names=[t.name for t in scenario.task_types], plugins=scenario.plugins,
                 elements=dict(scenario.elements), hidden=hidden_tasks(scenario), future=future)


def hidden_tasks(scenario: Scenario) -> dict[str, tuple[Task, ...]]:
    """The tasks the scenario's plugin elements hide in the world (``Element.hidden``), by element."""
    defined = scenario.plugins.elements
    return {tag: tuple(defined[tag].hidden(records, scenario)) for tag, records in scenario.elements
            if tag in defined and defined[tag].hidden is not None}


def world_tasks(scenario: Scenario) -> tuple[Task, ...]:
    """The scenario's tasks and those its plugin elements hide, as its world lists them."""
    return tuple(scenario.tasks) + tuple(t for tasks in hidden_tasks(scenario).values() for t in tasks)


def hidden_indices(first: int, hidden: Mapping[str, Sequence[Task]]) -> dict[str, tuple[int, ...]]:
    """Each element's hidden tasks by their index in the world, which lists them after ``first`` tasks."""
    out, at = {}, first
    for tag, tasks in hidden.items():
        out[tag], at = tuple(range(at, at + len(tasks))), at + len(tasks)
    return out


def hooks(parts: Sequence, name: str) -> tuple:
    """The element states' ``name`` methods, for those that have one."""
    return tuple(getattr(part, name) for part in parts if callable(getattr(part, name, None)))


Bind = Callable[[Agent], Callable[[], Status]]


def _registry(type_names: Sequence[str]) -> dict[str, tuple[str, Bind]]:
    """Every leaf of the world: its palette name, its node kind (a condition only reads the world) and
    how it binds to a robot."""
    table: dict[str, tuple[str, Bind]] = {
        "CheckState": ("Action", lambda agent: agent.check_state),
        "GetTasks": ("Action", lambda agent: agent.get_tasks),
        "MoveToTask": ("Action", lambda agent: agent.move_to_task),
        "AvoidObstacle": ("Action", lambda agent: agent.avoid_obstacle),
        "IsBlocked": ("Condition", lambda agent: agent.is_blocked),
        "ReachLocation": ("Condition", lambda agent: agent.reach_location),
    }
    for name in type_names:
        table[f"Is{name}"] = ("Condition", lambda agent, name=name: _is_type(agent, name))
        table[f"Execute{name}"] = ("Action", lambda agent, name=name: _execute_type(agent, name))
    return table


def _is_type(agent: Agent, name: str) -> Callable[[], Status]:
    """``Is<name>`` as a closure: the typed leaves are ticked most often, so no extra call."""
    def is_type() -> Status:
        return SUCCESS if agent.current_type == name else FAILURE

    return is_type


def _execute_type(agent: Agent, name: str) -> Callable[[], Status]:
    execute = agent.execute

    def execute_type() -> Status:
        return execute() if agent.current_type == name else FAILURE

    return execute_type
