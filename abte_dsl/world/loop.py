"""The simulation core: the discrete-event loop every run of the world goes through.

The team run (:func:`abte_dsl.world.simulate.simulate`), the GE's fitness
(:class:`abte_dsl.world.fitness.Fitness`), the team-ge baseline's team fitness
(:class:`abte_dsl.baselines.TeamFitness`) and GEESE (:mod:`abte_dsl.geese`, through an adopt hook) all call
:func:`run`, so a score is exactly what the same trees do in a simulation. Each robot has its own clock,
advanced by the actions it takes; the robot with the smallest clock is ticked next (ties: team order), one
root tick at a time::

    queue <- (0, i) for every robot i with a tree
    while queue:
        pop the smallest (clock, i)
        if robot i meets a stopping rule: record why, drop it
            if it failed (injected at a time, or out of energy) with allocated work left and a
            ``reassign`` is given: its unfinished tasks go to live robots, with their new trees
        else: (an adopt hook may give it a new tree first; the plugins' states hear the tick) tick its
            tree once; if the tree waits on a timer (Delay, Sleep, Timeout: on the robot's clock), the
            robot idles until its deadline; push (its new clock, i)
            if the tick revealed hidden tasks and a ``discover`` is given: they go to live robots,
            which keep their trees (a robot stopped as done runs again)

A robot alone (one tree, untraced, no faults: the GE's fitness) needs no queue: :func:`alone` is that
loop for one robot, with ticks that change nothing fast-forwarded; a property test
(``tests/test_fast_paths.py``) holds it to the queue's result on random trees of the shipped grammars
in random worlds.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Mapping, Sequence

from .. import runtime
from ..bt.tree import Node
from ..runtime import Status, btcpp
from .events import Event, Kind, TraceRecord
from .rescue import Agent, World
from .scenario import SimulationConfig

FAILURE, RUNNING = Status.FAILURE, Status.RUNNING


def stop_reason(agent: Agent, ticks: int, failures: int, config: SimulationConfig) -> str | None:
    """Which stopping rule, if any, holds for a robot before its next tick."""
    if agent.work_done():
        return "done"
    if agent.energy <= config.stop_energy * agent.e0:
        return "energy"
    if failures >= config.max_root_failures:
        return "failures"
    if ticks >= config.max_ticks:
        return "ticks"
    return None


FAILED = ("failed", "energy")  # stops that leave allocated work to re-auction

# (world, the failed robot, its unfinished task ids, the live robots) -> per live robot: the task ids it
# takes over and its new execution tree
Reassign = Callable[[World, str, tuple[str, ...], tuple[str, ...]], Mapping[str, tuple[Sequence[str], Node]]]
# (world, the revealed task ids, the live robots) -> per live robot: the task ids it wins (it keeps its tree)
Discover = Callable[[World, tuple[str, ...], tuple[str, ...]], Mapping[str, Sequence[str]]]
Tickable = runtime.Tree | btcpp.BtcppTree  # or anything with ``tick_once() -> Status``
Tally = tuple[int, int, str]  # a robot's root ticks, root failures, and why it stopped
# Before each root tick of a robot: None to tick its tree, or (a new tree or None, events to record); a new
# tree replaces the robot's and its root failures count from 0 (online evolution adopts trees mid-run)
Adopt = Callable[[Agent], tuple[Node | None, tuple[Event, ...]] | None]


def run(world: World, trees: Mapping[str, Tickable], config: SimulationConfig,
        records: list[TraceRecord] | None = None, failures: Mapping[str, float] | None = None,
        reassigning: tuple[Reassign, Callable] | None = None, adopting: tuple[Adopt, Callable] | None = None,
        discover: Discover | None = None) -> list[Tally]:
    """The event loop of the module docstring on ``world`` as it stands, for the robots with a tree in
    ``trees``; each robot's :data:`Tally`, in team order. ``records`` collects the robots' own records
    (the trees' come from their tick hooks); ``failures`` and ``reassigning`` inject faults;
    ``adopting`` is an :data:`Adopt` hook and the loader of the trees it returns; ``discover`` hands
    revealed tasks to live robots."""
    if (len(trees) == 1 and records is None and not failures and reassigning is None and adopting is None
            and discover is None):
        ((rid, tree),) = trees.items()
        agent = world.agent(rid)
        ticks, failed = alone(agent, tree, config)
        return [(ticks, failed, stop_reason(agent, ticks, failed, config)) if a is agent else (0, 0, "idle")
                for a in world.agents]
    return queued(world, trees, config, records, failures or {}, reassigning, adopting, discover)


def queued(world: World, trees: Mapping[str, Tickable], config: SimulationConfig, records: list[TraceRecord] | None,
           failures: Mapping[str, float], reassigning: tuple[Reassign, Callable] | None = None,
           adopting: tuple[Adopt, Callable] | None = None, discover: Discover | None = None) -> list[Tally]:
    """:func:`run` for any number of robots: always tick the robot whose clock is smallest."""
    agents, failure, running, pop, push = world.agents, Status.FAILURE, Status.RUNNING, heapq.heappop, heapq.heappush
    ticking = {a.index: trees[a.robot.id] for a in agents if a.robot.id in trees}
    ticks, fails = [0] * len(agents), [0] * len(agents)
    stops = ["" if a.index in ticking else "idle" for a in agents]  # "": still running
    fail_at = [failures.get(a.robot.id, math.inf) for a in agents] if failures else None
    queue = [(0.0, i) for i in ticking]
    heapq.heapify(queue)
    while queue:
        _, i = pop(queue)
        agent = agents[i]
        if fail_at is not None and agent.clock >= fail_at[i]:
            reason = "failed"
        else:
            reason = stop_reason(agent, ticks[i], fails[i], config)
            if reason is None:
                if adopting is not None:
                    _adopt(agent, ticking, fails, records, *adopting)
                for hear in world.ticking:
                    hear(agent)
                ticks[i] += 1
                status = ticking[i].tick_once()
                fails[i] += status is failure
                if status is running:
                    wait(agent, ticking[i])
                push(queue, (agent.clock, i))
                if world.revealed:
                    for other in _announce(world, ticking, stops, records, discover):
                        stops[other.index] = ""
                        push(queue, (other.clock, other.index))
                continue
        stops[i] = reason
        if records is not None:
            _record(records, agent, (agent.event(Kind.STOP, cause=reason),))
        if reason in FAILED and reassigning is not None:
            for other in _reassign(world, agent, ticking, stops, records, *reassigning):
                stops[other.index] = ""
                push(queue, (other.clock, other.index))
    return list(zip(ticks, fails, stops))


def alone(agent: Agent, tree: Tickable, config: SimulationConfig, start: tuple | None = None) -> tuple[int, int]:
    """:func:`queued` for a robot alone in its world (nothing else acts), untraced: its root ticks and
    root failures (:func:`stop_reason` then says why it stopped). This is the GE's inner loop.

    An evolved tree often ends up ticking the same way tick after tick, failing (stopped at an
    obstacle) or succeeding without doing anything (holding a task it never moves to). The world's
    leaves return only SUCCESS or FAILURE, so a memoryless tree
    (:attr:`~abte_dsl.runtime.Tree.memoryless`) starts every tick as loaded, and a tick is a function of
    the world alone: once a tick leaves the world as it found it
    (:meth:`~abte_dsl.world.rescue.Agent.snapshot`; :meth:`~abte_dsl.world.rescue.Agent.mark` tells two
    ticks apart), every later tick returns what it returned and changes nothing. The loop then stops counting them one by one and returns the counts the rules would stop at.
    ``start`` is the robot's :meth:`~abte_dsl.world.rescue.Agent.mark` as the world stands, if the
    caller has it (a world just reset is always the same)."""
    if config.max_root_failures <= 0:
        return 0, 0
    if getattr(tree, "memoryless", False):
        return _memoryless(agent, tree.tick_once, config, start or agent.mark())
    stop_level, max_failures, max_ticks = config.stop_energy * agent.e0, config.max_root_failures, config.max_ticks
    tick_once, work_done, failures, hearing = tree.tick_once, agent.work_done, 0, agent.world.ticking
    for tick in range(max_ticks):
        if work_done() or agent.energy <= stop_level:
            return tick, failures
        for hear in hearing:
            hear(agent)
        status = tick_once()
        failures += status is FAILURE
        if failures >= max_failures:
            return tick + 1, failures
        if status is RUNNING:
            wait(agent, tree)
    return max_ticks, failures


def _memoryless(agent: Agent, tick_once: Callable[[], Status], config: SimulationConfig, before: tuple
                ) -> tuple[int, int]:
    """:func:`alone` for a memoryless tree (which never waits on a timer) from the world ``before`` its
    next tick, with the ticks that change nothing fast-forwarded."""
    stop_level, max_failures, max_ticks = config.stop_energy * agent.e0, config.max_root_failures, config.max_ticks
    claiming, failures, hearing = agent.world.claiming, 0, agent.world.ticking
    for tick in range(max_ticks):
        if (agent.work_done() if claiming else agent.next_allocated() < 0) or agent.energy <= stop_level:
            return tick, failures
        for hear in hearing:
            hear(agent)
        failed = tick_once() is FAILURE
        failures += failed
        if failures >= max_failures:
            return tick + 1, failures
        after = agent.mark()
        if after == before:
            return repeated(tick + 1, failed, failures, config)
        before = after
    return max_ticks, failures


def repeated(ticked: int, failed: bool, failures: int, config: SimulationConfig) -> tuple[int, int]:
    """The root ticks and failures a run stops at when its ``ticked``-th tick changed nothing, so every
    later one repeats it: a success until ``max_ticks``, a failure until ``max_root_failures`` (or
    ``max_ticks``, whichever comes first)."""
    if not failed:
        return config.max_ticks, failures
    ticks = min(ticked + config.max_root_failures - failures, config.max_ticks)
    return ticks, failures + ticks - ticked


def clock_of(agent: Agent) -> Callable[[], float]:
    """The robot's clock (simulated seconds) for the timed nodes of its tree: Delay, Sleep, Timeout."""
    return lambda: agent.clock


def wait(agent: Agent, tree: Tickable) -> None:
    """After a RUNNING root tick: a tree waiting on a timer (a Delay, a Sleep, a Timeout over a running
    child) of our runtime has nothing to do before the timer's deadline, so the robot idles until it.
    (BT.CPP's timers run on wall time; its trees are ticked again at once, as before.)"""
    next_deadline = getattr(tree, "next_deadline", None)
    deadline = next_deadline() if next_deadline is not None else None
    if deadline is not None and deadline > agent.clock:
        agent.clock = deadline


def _reassign(world: World, failed: Agent, ticking: dict, stops: list[str], records, reassign: Reassign,
              reload: Callable) -> list[Agent]:
    """Hand the failed robot's unfinished tasks to live robots; the stopped robots that must run again."""
    left = tuple(world.tasks[t].id for t in failed.remaining())
    live = tuple(a.robot.id for a in world.agents if a.index in ticking and stops[a.index] not in FAILED)
    if not left or not live:
        return []
    woken = []
    for rid, (task_ids, tree) in reassign(world, failed.robot.id, left, live).items():
        agent = world.agent(rid)
        agent.queue.extend(world.task_index[t] for t in task_ids)
        ticking[agent.index] = reload(rid, tree)
        _record(records, agent, tuple(agent.event(Kind.TAKE_OVER, world.task_index[t], cause=failed.robot.id)
                                      for t in task_ids))
        woken.append(agent)
    return [a for a in woken if stops[a.index]]


def _announce(world: World, ticking: dict, stops: list[str], records, discover: Discover | None) -> list[Agent]:
    """Hand the tasks revealed since the last look to live robots (none without ``discover``: robots that
    claim find them idle); the robots stopped as done that won some, which must run again."""
    found = tuple(world.tasks[t].id for t in world.revealed)
    world.revealed.clear()
    live = tuple(a.robot.id for a in world.agents if a.index in ticking and stops[a.index] in ("", "done"))
    if discover is None or not live:
        return []
    woken = []
    for rid, task_ids in discover(world, found, live).items():
        agent = world.agent(rid)
        agent.queue.extend(world.task_index[t] for t in task_ids)
        _record(records, agent, tuple(agent.event(Kind.AWARD, world.task_index[t]) for t in task_ids))
        if task_ids and stops[agent.index] == "done":
            woken.append(agent)
    return woken


def _adopt(agent: Agent, ticking: dict, fails: list[int], records, adopt: Adopt, load: Callable) -> None:
    """Ask the :data:`Adopt` hook before the robot's tick; load the tree it gives, record its events."""
    adopted = adopt(agent)
    if adopted is not None:
        tree, events = adopted
        if tree is not None:
            ticking[agent.index], fails[agent.index] = load(agent.robot.id, tree), 0
        _record(records, agent, events)


def _record(records: list[TraceRecord] | None, agent: Agent, events: tuple[Event, ...]) -> None:
    """A record of the robot's own (no node ticked it)."""
    if records is not None:
        records.append(TraceRecord(agent.clock, agent.robot.id, "", "", events))


