"""Run every robot's tree in one world, discrete-event, and measure the team (SPEC "Metrics").

Each robot has its own clock, advanced by the actions it takes. The robot with the smallest clock is
ticked next (ties: team order), one root tick at a time, so robots interleave in simulated time and the
run is deterministic: same scenario, trees and allocation, same trace. A robot stops when its work is
done, its energy is at or below ``stop_energy`` of E0, after ``max_root_failures`` root failures or
``max_ticks`` root ticks (the authors' code's rules); a robot without a tree idles.

The event loop is :func:`abte_dsl.world.loop.run`, the one simulation core (the GE's fitness and the
baselines' team fitness run it too); this module loads the trees into a runtime, runs the loop, and
measures. What the robots did is recorded as :class:`~abte_dsl.world.events.Event` records: the leaves'
own, collected per node tick into a :class:`~abte_dsl.world.events.TraceRecord`, and the loop's (a robot
stops, takes over tasks).

Two runtimes run the trees: ours (:mod:`abte_dsl.runtime`, the default, the one the GE's fitness uses)
and the real BehaviorTree.CPP (:mod:`abte_dsl.runtime.btcpp`), with the same world leaves registered from Python.
Both follow BT.CPP's tick semantics, so they give the same metrics, outcomes and task states; the choice
is made once before the loop, so the default pays nothing for the other. BT.CPP reports no per-node
ticks to Python, so under it the trace holds only the records of the world's leaves, written where each
leaf is called; ours also records every control and decorator tick. The leaf records, and the robots'
stop records, are the same in both.

Each running tree can be published to Groot2 (``groot_port``): team robot ``k`` (from 0) on
``groot_port + 2k``, since Groot2 uses a port and the one after it; ours through
:mod:`abte_dsl.runtime.groot2` on ``groot_host`` (loopback unless told otherwise), BT.CPP's through its own
publisher (every interface). ``tick_delay`` pauses after each root tick, in wall-clock seconds, so a
watcher can follow a run that would otherwise end in milliseconds.
"""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import ExitStack
from dataclasses import asdict, dataclass
from pathlib import Path

from .. import runtime
from ..atomic import read_bytes
from ..bt.nodes import BUILTINS, Palette
from ..bt.tree import Node
from ..bt.xml import Document
from ..errors import AbteError, Position, did_you_mean
from ..runtime import Status, btcpp
from .events import FIELDS, Event, TraceRecord, columns
from .loop import Adopt, Discover, Reassign, clock_of, run
from .options import SimulationOptions
from .rescue import Agent, TaskState, World, leaves, world_for
from .scenario import Scenario, SimulationConfig


@dataclass(frozen=True)
class Metrics:
    energy_mean_pct: float
    energy_std_pct: float
    dissipation_pct: float
    coverage_pct: float
    tasks_accomplished: int
    tasks_timed_out: int
    tasks_total: int
    distance: float
    makespan: float

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class RobotOutcome:
    id: str
    x: int
    y: int
    energy: float
    clock: float
    distance: float
    ticks: int
    root_failures: int
    stop: str  # done | energy | failures | ticks | idle


@dataclass(frozen=True)
class SimulationResult:
    metrics: Metrics
    robots: tuple[RobotOutcome, ...]
    tasks: tuple[tuple[str, str], ...]  # (task id, final state)
    trace: tuple[TraceRecord, ...]
    btlogs: tuple[tuple[str, bytes], ...] = ()  # (robot id, its .btlog), with SimulationOptions.btlog

    def events(self) -> Iterator[Event]:
        """Every event of the trace, in order (none when run with ``trace=False``)."""
        return (e for record in self.trace for e in record.events)


def simulate(scenario: Scenario, trees: Mapping[str, Node | Document],
             allocation: Mapping[str, Sequence[str]] | None = None, *, palette: Palette = BUILTINS,
             config: SimulationConfig | None = None, options: SimulationOptions = SimulationOptions(),
             reassign: Reassign | None = None, adopt: Adopt | None = None,
             discover: Discover | None = None) -> SimulationResult:
    """Run ``trees`` (robot id to its executing tree) with ``allocation`` (robot id to task ids, in
    execution order), or, without one, with nearest-task claiming. ``config`` overrides the scenario's
    stopping rules; ``options`` say how to run (runtime, trace, faults, Groot2, pacing: see
    :class:`~abte_dsl.world.options.SimulationOptions`); ``reassign`` re-auctions a failed robot's
    unfinished tasks among the live ones; ``adopt`` may give a robot a new tree before any of its ticks;
    ``discover`` auctions the tasks a plugin's leaves reveal on the way among the live robots (without it,
    a revealed task is left to robots that claim). A stochastic world runs in the draw
    ``options.future``, by default the scenario's seed."""
    claiming, trace, runtime, tick_delay = allocation is None, options.trace, options.runtime, options.tick_delay
    groot_port, failures = options.groot_port, dict(options.failures)
    config = config or scenario.simulation
    palette = palette | scenario.plugins.models()
    future = scenario.evolution.seed if options.future is None else options.future
    world = world_for(scenario, allocation=allocation, claiming=claiming, future=future)
    records: list[TraceRecord] | None = [] if trace else None
    load = _load if runtime == "ours" else _load_btcpp
    logs: dict[str, object] = {}
    ports = groot_ports(scenario, trees, groot_port)
    shown: dict | None = {} if load is _load and ports else None  # robot -> the watch our publisher serves
    compiled = {rid: load(world, rid, tree, palette, records, logs if options.btlog else None,
                          shown if rid in ports else None)
                for rid, tree in trees.items()}
    with ExitStack() as published:
        for rid, port in ports.items():
            published.enter_context(_publisher(shown[rid], port, palette, options.groot_host) if shown is not None
                                    else btcpp.groot2(compiled[rid], port))
        if tick_delay > 0:
            compiled = {rid: _Paced(tree, tick_delay) for rid, tree in compiled.items()}
        reload = lambda rid, tree: load(world, rid, tree, palette, records)
        tally = run(world, compiled, config, records, failures, reassign and (reassign, reload),
                    adopt and (adopt, reload), discover)
    outcomes = tuple(RobotOutcome(a.robot.id, a.x, a.y, a.energy, a.clock, a.distance, *tally[a.index])
                     for a in world.agents)
    btcpp.FileRecording.await_all(logs.values())
    return SimulationResult(metrics(world), outcomes,
                            tuple((t.id, s.name.lower()) for t, s in zip(world.tasks, world.state)),
                            tuple(records or ()), tuple((rid, log.data()) for rid, log in logs.items()))


def groot_ports(scenario: Scenario, trees: Mapping[str, object], port: int | None) -> dict[str, int]:
    """The Groot2 port of each robot with a tree: team robot ``k`` on ``port + 2k`` (Groot2 also uses
    the next port), so a robot keeps its port whichever robots have trees."""
    if port is None:
        return {}
    ports = {r.id: port + 2 * k for k, r in enumerate(scenario.robots) if r.id in trees}
    if ports and max(ports.values()) > 65534:
        raise AbteError(f"Groot2 port {port} leaves no room for {len(scenario.robots)} robots",
                        hint=f"robot k uses port {port} + 2k and the one after it; choose a port up to "
                             f"{65536 - 2 * len(scenario.robots)}")
    return ports


@dataclass(frozen=True)
class _Paced:
    """A tree that pauses after each root tick, so a live watcher (Groot2) sees each state."""

    tree: runtime.Tree | btcpp.BtcppTree
    delay: float

    def tick_once(self) -> Status:
        status = self.tree.tick_once()
        time.sleep(self.delay)
        return status

    def next_deadline(self) -> float | None:
        return self.tree.next_deadline() if isinstance(self.tree, runtime.Tree) else None


def _load(world: World, robot_id: str, tree: Node | Document, palette: Palette,
          records: list[TraceRecord] | None, logs: dict | None = None, shown: dict | None = None) -> runtime.Tree:
    """The tree in our runtime with the world's leaves, tracing each node's tick into ``records``; with
    ``logs``, recorded for a ``.btlog`` into ``logs[robot_id]``, on the robot's clock; with ``shown``, its
    watch (hooks on) kept in ``shown[robot_id]`` for a Groot2 publisher."""
    agent = world.agent(robot_id)
    clock = clock_of(agent)
    on_tick = None
    if records is not None:
        agent.notes = []

        def on_tick(path, node: Node, status: Status) -> None:
            records.append(TraceRecord(agent.clock, robot_id, node.tag, status.name, tuple(agent.notes)))
            agent.notes.clear()

    watched = logs is not None or shown is not None
    compiled = runtime.load(tree, leaves(world, robot_id), palette, on_tick=on_tick, clock=clock, watched=watched)
    if watched:  # one watch a tree, which both the .btlog and Groot2 follow
        from ..runtime.observe import Watch

        watch = Watch(compiled, clock if logs is not None else time.time, hooks=shown is not None)
        if logs is not None:
            logs[robot_id] = _recording(watch, palette)
        if shown is not None:
            shown[robot_id] = watch
    return compiled


def _models(compiled: runtime.Tree, palette: Palette) -> dict:
    """The palette's models of the custom nodes ``compiled`` uses, as BT.CPP's factory writes them."""
    from ..runtime.btlog import manifest_elements

    used = {n.tag for root in (compiled.layout.root, *compiled.layout.trees.values()) for n in root.walk()}
    return manifest_elements(m for m in palette.custom() if m.id in used)


def _recording(watch, palette: Palette):
    """FileLogger2's record of a watched tree, its custom nodes modelled as the palette declares them."""
    from ..runtime.loggers import Recording

    return Recording(watch, _models(watch.tree, palette), canonical=True)


def _publisher(watch, port: int, palette: Palette, host: str):
    """Our Groot2 publisher of a watched tree, on ``host`` (``*``: every interface)."""
    from ..runtime.groot2 import Publisher

    return Publisher(watch, port, _models(watch.tree, palette), host=host)


def _load_btcpp(world: World, robot_id: str, tree: Node | Document, palette: Palette,
                records: list[TraceRecord] | None, logs: dict | None = None, shown=None) -> btcpp.BtcppTree:
    """The tree in BT.CPP with the world's leaves; when tracing, each leaf records its own tick, since
    BT.CPP has no per-node tick hook that reaches Python; with ``logs``, BT.CPP's own FileLogger2
    records it."""
    table = leaves(world, robot_id)
    if records is not None:
        agent = world.agent(robot_id)
        agent.notes = []
        table = {name: _traced_leaf(records, agent, name, leaf) for name, leaf in table.items()}
    created = btcpp.load(tree, table, palette)
    if logs is not None:
        logs[robot_id] = btcpp.FileRecording(created)
    return created


def _traced_leaf(records: list[TraceRecord], agent: Agent, name: str, leaf: runtime.Leaf) -> runtime.Leaf:
    """``leaf`` writing the record our runtime's ``on_tick`` writes for it (a plugin's, bound per node or
    stateful, in each of its calls)."""
    if isinstance(leaf, runtime.PerNode):
        return runtime.PerNode(lambda node: _traced_leaf(records, agent, name, leaf.bind(node)))
    if isinstance(leaf, runtime.StatefulLeaf):
        return runtime.StatefulLeaf(_traced_call(records, agent, name, leaf.on_start),
                                    _traced_call(records, agent, name, leaf.on_running), leaf.on_halted)
    return _traced_call(records, agent, name, leaf)


def _traced_call(records: list[TraceRecord], agent: Agent, name: str,
                 leaf: Callable[[], Status]) -> Callable[[], Status]:
    """``leaf`` writing a record after each call: the clock after the call and what the leaf noted in
    the world."""
    robot_id = agent.robot.id

    def traced() -> Status:
        status = leaf()
        records.append(TraceRecord(agent.clock, robot_id, name, status.name, tuple(agent.notes)))
        agent.notes.clear()
        return status

    return traced


def metrics(world: World) -> Metrics:
    """SPEC "Metrics": energy consumed (mean and sample std of each robot's share of its E0), energy
    per task as a share of E0 (ideal 5 %), and high-priority coverage (timed tasks done within their limit)."""
    agents = world.agents
    used = [(a.e0 - a.energy) / a.e0 for a in agents]
    total_e0 = sum(a.e0 for a in agents)
    consumed = sum(a.e0 - a.energy for a in agents)
    timed = [i for i, t in enumerate(world.tasks) if t.type.time_limit is not None]
    covered = sum(1 for i in timed if world.state[i] == TaskState.ACCOMPLISHED)
    n_tasks = len(world.tasks)
    return Metrics(
        energy_mean_pct=100.0 * consumed / total_e0 if total_e0 else 0.0,
        energy_std_pct=100.0 * statistics.stdev(used) if len(used) > 1 else 0.0,
        dissipation_pct=100.0 * consumed / n_tasks / (total_e0 / len(agents)) if n_tasks and agents else 0.0,
        coverage_pct=100.0 * covered / len(timed) if timed else 100.0,
        tasks_accomplished=world.count(TaskState.ACCOMPLISHED),
        tasks_timed_out=world.count(TaskState.TIMED_OUT),
        tasks_total=n_tasks,
        distance=sum(a.distance for a in agents),
        makespan=max((a.clock for a in agents), default=0.0))


# ---------------------------------------------------------------------------------------------- files

TRACE_COLUMNS = ("time", "robot", "node", "status", "event", *FIELDS)


def trace_csv(trace: Sequence[TraceRecord]) -> str:
    """The trace as CSV, :data:`TRACE_COLUMNS`: ``time,robot,node,status,event`` and then the events'
    fields (:func:`~abte_dsl.world.events.columns`)."""
    import csv
    import io

    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(TRACE_COLUMNS)
    writer.writerows([r.time, r.robot, r.node, r.status, r.event, *columns(r.events)] for r in trace)
    return out.getvalue()


def read_trees(folder: str | Path, scenario: Scenario, palette: Palette = BUILTINS,
               tree_id: str | None = None) -> dict[str, Node]:
    """``folder/<robot id>.xml`` for each robot that has one: ``tree_id``, else its execution slot's tree
    when it has one (the files ``abte run`` writes), else its main tree."""
    from ..bt.splice import SLOT
    from ..bt.xml import read_tree

    folder = Path(folder)
    if not folder.is_dir():
        raise AbteError(f"no folder '{folder}'", Position(str(folder)), "--trees names a folder of <robot id>.xml")
    found = {}
    for robot in scenario.robots:
        path = folder / f"{robot.id}.xml"
        if path.is_file():
            doc = read_tree(path, palette)
            if tree_id is not None and tree_id not in doc.all_trees():
                raise AbteError(f"no tree '{tree_id}' in {path}", Position(str(path), 1, 1),
                                did_you_mean(tree_id, doc.all_trees()) or "trees here: " + ", ".join(doc.all_trees()))
            found[robot.id] = doc.tree(tree_id or (SLOT if SLOT in doc.all_trees() else None))
    return found


def read_allocation(path: str | Path, scenario: Scenario) -> dict[str, list[str]]:
    """The allocation of ``abte auction --json``: ``{"allocation": [{"robot": {"id"}, "tasks": [{"id"}…]}…]}``."""
    where = Position(str(path), 1, 1)
    try:
        data = json.loads(read_bytes(path, 16 * 1024 * 1024))
        plan = {entry["robot"]["id"]: [t["id"] for t in entry["tasks"]] for entry in data["allocation"]}
    except OSError as err:
        raise AbteError(f"cannot read file: {err.strerror}", where) from None
    except json.JSONDecodeError as err:
        raise AbteError(f"malformed JSON: {err.msg}", Position(str(path), err.lineno, err.colno)) from None
    except UnicodeDecodeError:
        raise AbteError("malformed JSON: not UTF-8 text", where) from None
    except (KeyError, TypeError):
        raise AbteError("not an allocation", where,
                        'expected {"allocation": [{"robot": {"id": …}, "tasks": [{"id": …}, …]}, …]}') from None
    robots, tasks = {r.id for r in scenario.robots}, {t.id for t in scenario.tasks}
    for robot, ids in plan.items():
        if robot not in robots:
            raise AbteError(f"allocation names robot '{robot}', not in the scenario", where,
                            did_you_mean(robot, robots, lambda s: f"'{s}'"))
        for task in ids:
            if task not in tasks:
                raise AbteError(f"allocation names task '{task}', not in the scenario", where,
                                did_you_mean(task, tasks, lambda s: f"'{s}'"))
    return plan
