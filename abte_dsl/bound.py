"""How good an allocation can be: the scenario's allocation problem posed to a real solver (OR-Tools CP-SAT).

The problem is the world's, number for number. Each robot runs its listed tasks in order with the fixed
execution tree, one task per root tick: it walks to the task as ``MoveToTask`` and ``AvoidObstacle`` do
(the Manhattan route x first, then the shortest obstacle-free path from where an obstacle stopped it:
:func:`walk_length`, built on the world's own :class:`~abte_dsl.world.rescue.Terrain`), works ``sigma/C``,
and pays ``f*d + mu*sigma/C``. A task counts when it is timed (its type has a limit ``tau``, which makes it
high-priority) and finishes by ``tau`` on the robot's own clock. A route is feasible when every task ends
with at least the reserve (5 % of E0) and the robot still has more than the stop level (10 % of E0, the
scenario's ``stop_energy`` or ``CheckState``'s threshold, the higher) before each task after the first.

Model, per robot ``r`` (a CP-SAT ``AddCircuit`` over its start and the timed tasks it can do)::

    arc r:i->j chosen  =>  t_j >= t_i + d(i,j)/V_r + sigma_j/C_rj     (t: completion time, t_start = 0)
                           e_j >= e_i + f*d(i,j) + mu_j*sigma_j/C_rj   (e: energy used, e_start = 0)
                           e_i <  (1 - stop) * E0                      (i a task: the robot goes on after it)
    t_j <= tau_j,  e_j <= (1 - reserve) * E0,  each task on at most one robot
    sum_j on r (sigma_j/C_rj + shortest leg into j) <= max tau       (redundant: tightens the relaxation)
    maximise  W * (tasks done in time) - (energy of the chosen arcs),  W > any energy

Only the tasks that count are listed: any other task (late, untimed) costs energy and delays what follows,
so an allocation that lists it is never better -- as long as a detour through another task's point never
shortens a walk. :func:`detours_never_help` checks that on the scenario's points (the walks satisfy the
triangle inequality); when it holds, the solver's bound bounds every allocation, otherwise only those
that list no task done late or not timed. What is **proven** is the bound (CP-SAT's best objective
bound, rounded to a whole number of tasks); what is **found** is the best allocation within the time
limit, its value the world's: :func:`~abte_dsl.world.simulate.simulate` with the fixed tree gives the
same count. Times and energies go to the solver as integers at the smallest decimal scale where they are
whole (all shipped scenarios: 1/1000); where none is, durations are rounded up (the found allocation
stays feasible in the world) and the bound is reported as not proven.

Size: one model over 400 lines, because the walk, the variables and constraints, the counting bound
and the solve all read the same instance tables; splitting them would only pass those tables around.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .command import cost
from .command.auction import Allocation, Assignment
from .command.layer import task_specs
from .errors import AbteError
from .world.rescue import Terrain
from .world.scenario import Robot, Scenario, Task

SCALES = tuple(10 ** k for k in range(7))
HINTS = ("insertion", "priority")  # the auction orders whose allocations start the solver
TIME_LIMIT = "TIME_LIMIT"  # the status when the limit came before the solver could start


def walk_length(terrain: Terrain, x: int, y: int, tx: int, ty: int) -> int:
    """How far the fixed tree walks from (x, y) to (tx, ty): ``MoveToTask``'s leg, then, if an obstacle
    stopped it, ``AvoidObstacle``'s shortest path from there; -1 when the task is unreachable."""
    x1 = terrain.stop_x(x, tx, y)
    y1 = terrain.stop_y(y, ty, x1) if x1 == tx else y
    walked = abs(x1 - x) + abs(y1 - y)
    if (x1, y1) == (tx, ty):
        return walked
    rest = terrain.path_length(x1, y1, tx, ty)
    return -1 if rest < 0 else walked + rest


@dataclass(frozen=True)
class BoundResult:
    """The best allocation found, its value, the proven upper bound, and how the solve went."""

    plan: dict[str, tuple[str, ...]]  # robot id -> the tasks it does in time, in order
    found: int  # timed tasks the plan does in time
    bound: int  # proven: no allocation does more (see ``proven``)
    timed: int  # timed tasks in the scenario
    energy: float  # energy the plan uses, all robots
    status: str  # CP-SAT's: OPTIMAL, FEASIBLE, ...
    proven: bool  # the numbers were exact at the scale chosen
    detours_never_help: bool  # the bound bounds every allocation, not only those listing counted tasks
    wall: float

    @property
    def gap(self) -> float:
        """``(bound - found) / bound``; 0 when nothing can be done."""
        return (self.bound - self.found) / self.bound if self.bound else 0.0

    def allocation(self, scenario: Scenario) -> Allocation:
        """As an :class:`Allocation` (order ``bound``): ``to_json`` writes ``allocation.json``."""
        specs = {t.id: t for t in task_specs(scenario)}
        listed = {t for ids in self.plan.values() for t in ids}
        return Allocation("bound", tuple(Assignment(r.id, r.type.name, tuple(specs[t] for t in self.plan.get(r.id, ())))
                                         for r in scenario.robots),
                          tuple(s for s in specs.values() if s.id not in listed))


# ------------------------------------------------------------------------------------------ the instance

class Instance:
    """The problem in the world's numbers: for every robot, the timed tasks it can do, and the walks."""

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.terrain = Terrain(scenario.world)
        self.tasks = tuple(t for t in scenario.tasks if t.type.time_limit is not None)
        self._walks: dict[tuple[int, int, int, int], int] = {}
        sim = scenario.simulation
        self.stop = max(sim.stop_energy, cost.CHECK_THRESHOLD)

    def walk(self, x: int, y: int, task: Task) -> int:
        key = (x, y, task.x, task.y)
        if key not in self._walks:
            self._walks[key] = walk_length(self.terrain, x, y, task.x, task.y)
        return self._walks[key]

    def capable(self, robot: Robot) -> list[Task]:
        return [t for t in self.tasks if robot.type.capability(t.type.name) > 0
                and cost.execution_time(t.type.workload, robot.type.capability(t.type.name)) <= t.type.time_limit]

    def legs(self, robot: Robot, points: Sequence[tuple[int, int]], tasks: Sequence[Task]) -> tuple[np.ndarray, np.ndarray]:
        """(time, energy) of walking from each of ``points`` to each of ``tasks`` and doing it, as two
        matrices, inf where unreachable: Eq. 1-4 in :mod:`~abte_dsl.command.cost`'s order, element for
        element."""
        d = np.array([[self.walk(*p, t) for t in tasks] for p in points], dtype=float).reshape(len(points), len(tasks))
        c = np.array([robot.type.capability(t.type.name) for t in tasks], dtype=float)
        workload = np.array([t.type.workload for t in tasks], dtype=float)
        rate_work = np.array([t.type.energy_rate * t.type.workload for t in tasks], dtype=float)
        d[d < 0] = np.inf
        return d / robot.type.speed + workload / c, self.scenario.world.energy_factor * d + rate_work / c


def scale_of(values: Sequence[float]) -> tuple[int, bool]:
    """The smallest decimal scale at which every value is whole, and whether there is one."""
    for s in SCALES:
        if all(abs(v * s - round(v * s)) < 1e-6 for v in values):
            return s, True
    return SCALES[-1], False


def _units(scenario: Scenario, stop: float) -> list[float]:
    """What every time and energy of the model is a whole multiple of (walks are whole grid steps): 1/V,
    sigma/C, mu*sigma/C, f, each limit tau, E0 and its reserve and stop levels."""
    units = [scenario.world.energy_factor]
    for rt in scenario.robot_types:
        units += [1 / rt.speed, rt.energy, cost.RESERVE * rt.energy, stop * rt.energy]
        for tt in scenario.task_types:
            c = rt.capability(tt.name)
            if c > 0:
                units += [cost.execution_time(tt.workload, c), cost.execution_energy(tt.energy_rate, tt.workload, c)]
    return units + [tt.time_limit for tt in scenario.task_types if tt.time_limit is not None]


def detours_never_help(instance: Instance) -> bool:
    """Whether executing a task that does not count, on the way to one that does, never saves time or
    energy: for every start or task point ``a``, task ``s`` a robot can do, and timed task ``b``,
    ``walk(a, b) <= walk(a, s) + walk(s, b) + slack`` where ``slack`` is what doing ``s`` costs that
    robot in distance (``V * sigma/C`` for time, ``mu*sigma/C / f`` for energy). Then dropping such tasks
    from a route, the last before a counted one first, never makes a counted task later or poorer."""
    scenario = instance.scenario
    every = scenario.tasks
    origins = list(dict.fromkeys([(r.x, r.y) for r in scenario.robots] + [(t.x, t.y) for t in every]))
    walk = lambda points, targets: np.array([[instance.walk(*p, t) for t in targets] for p in points], float)
    a_s, a_b = walk(origins, every), walk(origins, instance.tasks)
    s_b = walk([(t.x, t.y) for t in every], instance.tasks)
    a_b = np.where(a_b >= 0, a_b, -np.inf)  # an unreachable b: no detour to compare
    excess = np.full(len(every), -np.inf)
    for k in range(len(every)):  # one task s at a time: origins x timed tasks, not the whole cube in memory
        reach = (a_s[:, k, None] >= 0) & (s_b[None, k, :] >= 0)
        if reach.any():
            excess[k] = np.where(reach, a_b - a_s[:, k, None] - s_b[None, k, :], -np.inf).max()
    f = scenario.world.energy_factor
    for rt in {r.type for r in scenario.robots}:
        for k, task in enumerate(every):
            c = rt.capability(task.type.name)
            if c > 0:
                work = cost.execution_time(task.type.workload, c) * rt.speed
                spend = cost.execution_energy(task.type.energy_rate, task.type.workload, c) / f if f > 0 else math.inf
                if excess[k] > min(work, spend):
                    return False
    return True


# -------------------------------------------------------------------------------------------- the model

class _RobotModel:
    """One robot's circuit: its arcs with their (time, energy), the completion and energy variables."""

    def __init__(self, instance: Instance, robot: Robot, ts: int, es: int, exact: bool):
        self.robot, self.tasks = robot, instance.capable(robot)
        start = (robot.x, robot.y)
        here = [start] + [(t.x, t.y) for t in self.tasks]
        up = (lambda v, s: np.rint(v * s)) if exact else (lambda v, s: np.ceil(v * s - 1e-9))
        times, energies = instance.legs(robot, here, self.tasks)
        usable = np.isfinite(times)
        usable[np.arange(1, len(here)), np.arange(len(self.tasks))] = False  # no arc from a task to itself
        rows, cols = np.nonzero(usable)
        pairs = zip(rows.tolist(), (cols + 1).tolist())
        self.costs: dict[tuple[int, int], tuple[int, int]] = dict(zip(pairs, zip(
            up(times[rows, cols], ts).astype(np.int64).tolist(), up(energies[rows, cols], es).astype(np.int64).tolist())))
        e0 = robot.type.energy
        self.limit = [0] + [math.floor(t.type.time_limit * ts + 1e-9) for t in self.tasks]
        self.energy_cap = math.floor((1 - cost.RESERVE) * e0 * es + 1e-9)
        self.go_on_cap = math.ceil((1 - instance.stop) * e0 * es - 1e-9) - 1
        self.max_ticks = instance.scenario.simulation.max_ticks  # the fixed tree does one task a root tick
        self._prune()

    def _prune(self) -> None:
        """Drop arcs no route can use in time: into ``j`` after ``i``'s earliest completion."""
        earliest: dict[int, int] = {}
        for (_, j), (dt, _) in self.costs.items():
            earliest[j] = min(dt, earliest.get(j, dt))
        self.earliest = earliest
        self.costs = {(i, j): c for (i, j), c in self.costs.items()
                      if j in earliest and (i == 0 or i in earliest) and (0 if i == 0 else earliest[i]) + c[0] <= self.limit[j]}

    def build(self, model) -> None:
        n = len(self.tasks)
        self.visit = [None] + [model.NewBoolVar("") for _ in range(n)]
        self.t = [0] + [model.NewIntVar(0, self.limit[j], "") for j in range(1, n + 1)]
        self.e = [0] + [model.NewIntVar(0, self.energy_cap, "") for _ in range(n)]
        self.arcs = {a: model.NewBoolVar("") for a in self.costs}
        idle = model.NewBoolVar("")
        circuit = [(0, 0, idle)] + [(j, j, self.visit[j].Not()) for j in range(1, n + 1)]
        self.ends = [idle] + [model.NewBoolVar("") for _ in range(n)]  # the route ends after j
        circuit += [(j, 0, self.ends[j]) for j in range(1, n + 1)]
        circuit += [(i, j, lit) for (i, j), lit in self.arcs.items()]
        model.AddCircuit(circuit)
        for (i, j), lit in self.arcs.items():
            dt, de = self.costs[(i, j)]
            model.Add(self.t[j] >= self.t[i] + dt).OnlyEnforceIf(lit)
            model.Add(self.e[j] >= self.e[i] + de).OnlyEnforceIf(lit)
            if i:
                model.Add(self.e[i] <= self.go_on_cap).OnlyEnforceIf(lit)
        for j in range(1, n + 1):
            if j not in self.earliest:
                model.Add(self.visit[j] == 0)
        if self.earliest:  # the knapsack of work time that fits before the latest limit, and its count
            model.Add(sum(self.earliest[j] * self.visit[j] for j in self.earliest) <= max(self.limit))
            model.Add(sum(self.visit[j] for j in self.earliest) <= self.most())

    def most(self) -> int:
        """How many tasks fit at most: the shortest earliest completions that add up to the latest limit
        (and no more than the root ticks the robot may take)."""
        total, count = 0, 0
        for e in sorted(self.earliest.values()):
            total += e
            if total > max(self.limit):
                break
            count += 1
        return min(count, self.max_ticks)

    def energy(self):
        return sum(self.costs[a][1] * lit for a, lit in self.arcs.items())

    def counted(self, task_ids: Sequence[str]) -> list[Task]:
        """The tasks of ``task_ids`` this robot does in time when it lists only those: each kept in order
        when the model's arc to it exists and it ends in time and within the energy rules."""
        index = {t.id: j for j, t in enumerate(self.tasks, 1)}
        here, clock, energy, kept = 0, 0, 0, []
        for j in (index[t] for t in task_ids if t in index):
            dt, de = self.costs.get((here, j), (None, None))
            if dt is None or clock + dt > self.limit[j] or energy + de > self.energy_cap \
                    or (here and energy > self.go_on_cap):
                continue
            here, clock, energy = j, clock + dt, energy + de
            kept.append(self.tasks[j - 1])
        return kept

    def route_energy(self, route: Sequence[Task]) -> int:
        index = {t.id: j for j, t in enumerate(self.tasks, 1)}
        steps = [0] + [index[t.id] for t in route]
        return sum(self.costs[a][1] for a in zip(steps, steps[1:]))

    def hint(self, model, route: Sequence[Task]) -> None:
        """Tell the solver ``route`` (a feasible route of tasks in time) as its starting point."""
        index = {t.id: j for j, t in enumerate(self.tasks, 1)}
        steps = [0] + [index[t.id] for t in route]
        chosen = set(zip(steps, steps[1:]))
        for a, lit in self.arcs.items():
            model.AddHint(lit, a in chosen)
        for j in range(1, len(self.tasks) + 1):
            model.AddHint(self.visit[j], j in steps)
            model.AddHint(self.ends[j], j == steps[-1])
        model.AddHint(self.ends[0], len(steps) == 1)
        clock = energy = 0
        for i, j in zip(steps, steps[1:]):
            clock, energy = clock + self.costs[(i, j)][0], energy + self.costs[(i, j)][1]
            model.AddHint(self.t[j], clock)
            model.AddHint(self.e[j], energy)

    def route(self, solver) -> list[Task]:
        nxt = {i: j for (i, j), lit in self.arcs.items() if solver.Value(lit)}
        order, here = [], 0
        while here in nxt:
            here = nxt[here]
            order.append(self.tasks[here - 1])
        return order


def _robot_models(instance: Instance, ts: int, exact: bool) -> list[_RobotModel]:
    """One model per robot; robots of one type at one start share the tables of the first (a copy each, for
    the variables each builds)."""
    made: dict[tuple, _RobotModel] = {}
    models = []
    for robot in instance.scenario.robots:
        key = (robot.type, robot.x, robot.y)
        if key not in made:
            made[key] = _RobotModel(instance, robot, ts, ts, exact)
        models.append(copy.copy(made[key]))
        models[-1].robot = robot
    return models


def solve(scenario: Scenario, time_limit: float = 60.0, workers: int = 2, seed: int = 0,
          prove_energy: bool = False) -> BoundResult:
    """The best allocation found within ``time_limit`` seconds (building the model included) and its
    proven bound. The search starts from the auctions' allocations and stops as soon as the count is
    proven -- before the solver is even called when the auctions reach the first bound (tasks doable at
    all, tasks that fit); the energy of the allocation is then the best found, not proven least, unless
    ``prove_energy`` keeps the solver searching until the whole objective is optimal (``OPTIMAL``).

    At the limit it returns what it has: the solver's best allocation and bound (``FEASIBLE``), or, when
    the limit came before the solver could start (``TIME_LIMIT``), the auctions' allocation and the first
    bound; ``gap`` says how far apart they are."""
    start = time.perf_counter()
    deadline = start + time_limit
    instance = Instance(scenario)
    ts, exact = scale_of(_units(scenario, instance.stop))
    robots = _robot_models(instance, ts, exact)
    doable = {t.id for m in robots for j, t in enumerate(m.tasks, 1) if j in m.earliest}
    first = min(len(doable), sum(m.most() for m in robots))  # a bound before any LP: what can be done, what fits
    hint = _auction_routes(scenario, robots)
    result = lambda routes, bound, energy, status: BoundResult(
        {m.robot.id: tuple(t.id for t in r) for m, r in zip(robots, routes) if r}, sum(map(len, routes)),
        max(sum(map(len, routes)), bound), len(instance.tasks), energy / ts, status, exact,
        detours_never_help(instance), time.perf_counter() - start)
    hinted = lambda status: result(hint, first, sum(m.route_energy(r) for m, r in zip(robots, hint)), status)
    if sum(map(len, hint)) >= first and not prove_energy:
        return hinted("FIRST_BOUND_MET")
    if time.perf_counter() >= deadline:
        return hinted(TIME_LIMIT)
    return _solve(robots, hint, first, deadline, workers, seed, prove_energy, result, hinted)


def _solve(robots: list[_RobotModel], hint: list[list[Task]], first: int, deadline: float, workers: int,
           seed: int, prove_energy: bool, result, hinted) -> BoundResult:
    """The CP-SAT model of the module docstring, started from ``hint``; the hint if nothing better is found
    (or the deadline passes while the model is built)."""
    try:
        from ortools.sat.python import cp_model
    except ImportError:
        raise AbteError("the bound needs OR-Tools' CP-SAT solver", hint="pip install 'abte_dsl[bound]'") from None
    model = cp_model.CpModel()
    for m, route in zip(robots, hint):
        if time.perf_counter() >= deadline:
            return hinted(TIME_LIMIT)
        m.build(model)
        m.hint(model, route)
    _one_robot_each(model, robots)
    _break_symmetry(model, robots)
    weight = sum(m.energy_cap for m in robots) + 1
    done = sum(v for m in robots for v in m.visit[1:])
    model.Add(done <= first)
    model.Maximize(weight * done - sum(m.energy() for m in robots))
    left = deadline - time.perf_counter()
    if left <= 0:
        return hinted(TIME_LIMIT)
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = left
    solver.parameters.num_workers = workers
    solver.parameters.random_seed = seed
    solver.parameters.cp_model_presolve = False  # presolve costs more than it gains here: the hint is close
    watch = _Watch(solver, weight, first, stop=not prove_energy)
    solver.best_bound_callback = watch.on_bound
    status = solver.Solve(model, watch.callback)
    if status not in (cp_model.OPTIMAL, cp_model.FEASIBLE):  # not even the hint loaded in time
        return hinted(solver.StatusName(status))
    routes = [m.route(solver) for m in robots]
    bound = sum(map(len, routes)) if status == cp_model.OPTIMAL else \
        min(watch.bound, math.ceil(solver.BestObjectiveBound() / weight - 1e-9))
    return result(routes, bound, sum(solver.Value(m.energy()) for m in robots), solver.StatusName(status))


class _Watch:
    """Stops the search once no allocation can do more tasks in time than the best found (the energy
    term only orders allocations of equal count)."""

    def __init__(self, solver, weight: int, bound: int, stop: bool = True):
        from ortools.sat.python import cp_model

        class Found(cp_model.CpSolverSolutionCallback):
            def on_solution_callback(inner) -> None:
                self.found = max(self.found, math.ceil(inner.ObjectiveValue() / weight - 1e-9))
                self._check()

        self.solver, self.weight, self.stop = solver, weight, stop
        self.found, self.bound = -1, bound
        self.callback = Found()

    def on_bound(self, bound: float) -> None:
        self.bound = min(self.bound, math.ceil(bound / self.weight - 1e-9))
        self._check()

    def _check(self) -> None:
        if self.found >= self.bound and self.stop:
            self.solver.StopSearch()


def _auction_routes(scenario: Scenario, robots: list[_RobotModel]) -> list[list[Task]]:
    """The best of the auctions' allocations, each robot keeping what it does in time (the search's start)."""
    from .command.auction import auction
    from .command.layer import team_states

    specs = task_specs(scenario)
    plans = [auction(team_states(scenario), specs, order).plan() for order in HINTS]
    return max(([m.counted(plan.get(m.robot.id, ())) for m in robots] for plan in plans),
               key=lambda rs: sum(map(len, rs)))


def _one_robot_each(model, robots: list[_RobotModel]) -> None:
    takers: dict[str, list] = {}
    for m in robots:
        for t, v in zip(m.tasks, m.visit[1:]):
            takers.setdefault(t.id, []).append(v)
    for vs in takers.values():
        if len(vs) > 1:
            model.AddAtMostOne(vs)


def _break_symmetry(model, robots: list[_RobotModel]) -> None:
    """Robots of one type at one start are interchangeable: let the earlier one do at least as many tasks."""
    last: dict[tuple, _RobotModel] = {}
    for m in robots:
        key = (m.robot.type.name, m.robot.x, m.robot.y)
        if key in last:
            model.Add(sum(last[key].visit[1:]) >= sum(m.visit[1:]))
        last[key] = m


# --------------------------------------------------------------------------------------- the experiment

ALLOCATORS = {"ssi": "priority", "insertion": "insertion"}  # experiment method -> auction order
METHODS = ("bound", *ALLOCATORS)


def allocation_metrics(scenario: Scenario, method: str, command, tree, palette, time_limit: float = 60.0) -> dict:
    """One cell of the ``coverage-bound`` experiment: allocate by ``method`` and execute every robot's
    tasks with the fixed ``tree`` in the world. ``ssi`` and ``insertion`` allocate by the command layer
    (every robot ticks ``command``, the auction order is the method's); ``bound`` by the solver, and its
    row's ``coverage_pct`` is the proven ceiling while ``tasks_accomplished`` is what its allocation
    did in the world (the two agree when the gap is 0)."""
    from .command.layer import auction_scenario
    from .world.options import SimulationOptions
    from .world.simulate import simulate

    if method == "bound":
        result = solve(scenario, time_limit)
        plan = result.plan
    else:
        plan = auction_scenario(scenario, command, palette, ALLOCATORS[method]).allocation.plan()
    run = simulate(scenario, {r.id: tree for r in scenario.robots}, plan, palette=palette,
                   options=SimulationOptions(trace=False))
    metrics = run.metrics.as_dict()
    if method == "bound":
        if metrics["tasks_accomplished"] != result.found:
            raise AbteError(f"the solver's allocation does {result.found} tasks in time, the world "
                            f"{metrics['tasks_accomplished']}", hint="the model and the world disagree: a bug")
        metrics["coverage_pct"] = 100.0 * result.bound / result.timed if result.timed else 100.0
    return metrics
