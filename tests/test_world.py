"""The world: movement and detours by hand-checked numbers, its leaves' kinds, and Hypothesis properties
over random leaf sequences on random maps (energy, clocks, obstacles, at-most-once execution, events)."""

from __future__ import annotations

import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from abte_dsl.bt.nodes import BUILTINS
from abte_dsl.command import cost
from abte_dsl.runtime import Status
from abte_dsl.world.events import EXECUTED, Kind
from abte_dsl.world.rescue import TaskState, Terrain, World, leaves, palette_for
from abte_dsl.world.scenario import (
    Obstacle,
    Robot,
    RobotType,
    Task,
    TaskType,
    WorldMap,
    generate_tasks,
    read_scenario,
)

TYPES = tuple(TaskType(name, p, 60.0 if p > 1 else None, 100.0, 100.0)
              for name, p in (("Excavation", 4), ("Communication", 3), ("Transportation", 2), ("Search", 1)))
SPECIALISTS = tuple(RobotType(f"R{i + 1}", 100.0, 20000.0, tuple((t.name, 10.0 if j == i else 5.0)
                                                                  for j, t in enumerate(TYPES))) for i in range(4))


@pytest.fixture(scope="module")
def tiny(root):
    return read_scenario(root / "scenarios" / "tiny.xml")


def tiny_world(tiny, order=("T1", "T2", "T3", "T4")):
    world = World(tiny.world, tiny.robots, tiny.tasks, {"R1-1": list(order)})
    return world, leaves(world, "R1-1"), world.agent("R1-1")


def test_move_stops_before_the_obstacle_and_the_detour_is_shortest(tiny):
    world, leaf, agent = tiny_world(tiny)
    assert leaf["GetTasks"]() is Status.SUCCESS and leaf["IsExcavation"]() is Status.SUCCESS
    assert leaf["MoveToTask"]() is Status.FAILURE and leaf["IsBlocked"]() is Status.SUCCESS
    assert (agent.x, agent.y, agent.energy, agent.clock) == (7, 10, 495.0, 0.5)  # 5 steps, f = 1, V = 10
    assert leaf["ReachLocation"]() is Status.FAILURE
    assert leaf["AvoidObstacle"]() is Status.SUCCESS  # down to y = 5, along, up: 5 + 7 + 5
    assert (agent.x, agent.y, agent.distance, agent.energy) == (14, 10, 22.0, 478.0)
    assert leaf["ReachLocation"]() is Status.SUCCESS and leaf["IsBlocked"]() is Status.FAILURE
    assert leaf["ExecuteSearch"]() is Status.FAILURE  # wrong type
    assert leaf["ExecuteExcavation"]() is Status.SUCCESS
    assert agent.energy == 478.0 - cost.execution_energy(10, 10, 10) and agent.clock == pytest.approx(3.2)
    assert world.state[0] is TaskState.ACCOMPLISHED


def test_avoid_obstacle_needs_a_block_and_execute_needs_the_place(tiny):
    world, leaf, agent = tiny_world(tiny, ("T4",))
    assert leaf["AvoidObstacle"]() is Status.FAILURE  # no current task
    leaf["GetTasks"]()
    assert leaf["AvoidObstacle"]() is Status.FAILURE  # not blocked
    assert leaf["ExecuteTransportation"]() is Status.FAILURE  # not there yet
    assert leaf["MoveToTask"]() is Status.SUCCESS and leaf["ExecuteTransportation"]() is Status.SUCCESS
    assert leaf["GetTasks"]() is Status.FAILURE and agent.work_done()


def test_detour_matches_a_hand_count_and_enclosed_tasks_are_unreachable():
    ring = WorldMap(10, 10, 1.0, (0, 0), (Obstacle(3, 7, 3, 3), Obstacle(3, 7, 7, 7), Obstacle(3, 3, 4, 6),
                                            Obstacle(7, 7, 4, 6)))
    terrain = Terrain(ring)
    assert terrain.path_length(5, 5, 5, 5) == 0
    assert terrain.path_length(0, 0, 5, 5) == -1
    assert terrain.path_length(0, 5, 10, 5) == 16  # |dx| plus 3 down to y = 2 and 3 back up
    world = World(ring, (Robot("A", SPECIALISTS[0], 0, 5),), (Task("T1", TYPES[0], 5, 5),), {"A": ["T1"]})
    leaf, agent = leaves(world, "A"), world.agent("A")
    leaf["GetTasks"]()
    assert leaf["MoveToTask"]() is Status.FAILURE and (agent.x, agent.y) == (2, 5)
    assert leaf["AvoidObstacle"]() is Status.FAILURE and agent.current == -1  # given up: unreachable
    assert agent.work_done()


def test_reserve_rule_skips_what_the_robot_cannot_afford(tiny):
    world, leaf, agent = tiny_world(tiny, ("T2", "T4"))
    # From (2, 10): T2 costs 20 travel + 20 execution, T4 7 + 20; the reserve is 5 % of 500 = 25.
    agent.energy = 25 + 40 - 0.5
    assert leaf["GetTasks"]() is Status.SUCCESS and world.tasks[agent.current].id == "T4"
    assert agent.dropped[1] and world.state[1] is TaskState.IDLE


def test_check_state_threshold(tiny):
    _, leaf, agent = tiny_world(tiny)
    agent.energy = 50.000001
    assert leaf["CheckState"]() is Status.SUCCESS
    agent.energy = 50.0  # exactly 10 % of E0
    assert leaf["CheckState"]() is Status.FAILURE


def test_claims_take_the_nearest_idle_task_once(tiny):
    world = World(tiny.world, tiny.robots, tiny.tasks, claiming=True)
    a, b = leaves(world, "R1-1"), leaves(world, "R4-1")
    assert a["GetTasks"]() is Status.SUCCESS and b["GetTasks"]() is Status.SUCCESS
    ta, tb = world.agent("R1-1").current, world.agent("R4-1").current
    assert ta != tb and world.tasks[ta].id == "T4"  # (3, 4) is 7 from the start (2, 10)
    assert world.state[ta] is TaskState.CLAIMED and world.owner[ta] == 0


def test_reset_restores_the_initial_state(tiny):
    world, leaf, agent = tiny_world(tiny)
    for _ in range(3):
        for name in ("GetTasks", "MoveToTask", "AvoidObstacle", "ExecuteExcavation"):
            leaf[name]()
    world.reset()
    assert (agent.x, agent.y, agent.energy, agent.clock, agent.current) == (2, 10, 500.0, 0.0, -1)
    assert all(s is TaskState.IDLE for s in world.state)


def test_the_worlds_leaves_have_the_kinds_the_palette_file_declares(tiny, palette):
    world = World(tiny.world, tiny.robots, tiny.tasks, type_names=("Excavation", "Communication",
                                                                  "Transportation", "Search"))
    own = palette_for(world)
    names = set(leaves(world, "R1-1"))
    assert names == set(own) - set(BUILTINS)
    assert {n: own[n].kind for n in names} == {n: palette[n].kind for n in names}


# ---------------------------------------------------------------------------------------------- properties

LEAF_NAMES = ["CheckState", "GetTasks", "MoveToTask", "AvoidObstacle", "IsBlocked", "ReachLocation",
              *(f"{p}{t.name}" for t in TYPES for p in ("Is", "Execute"))]


@st.composite
def worlds(draw):
    size = draw(st.integers(8, 30))
    rects = []
    for _ in range(draw(st.integers(0, 3))):
        x0, y0 = draw(st.integers(1, size - 2)), draw(st.integers(1, size - 2))
        rects.append(Obstacle(x0, min(size - 1, x0 + draw(st.integers(0, 6))),
                              y0, min(size - 1, y0 + draw(st.integers(0, 6)))))
    start = (0, 0)
    free_of_start = tuple(r for r in rects if not r.contains(*start))
    world_map = WorldMap(size, size, draw(st.sampled_from([1.0, 5.0])), start, free_of_start)
    rng = random.Random(draw(st.integers(0, 2 ** 16)))
    tasks = generate_tasks(TYPES, draw(st.integers(1, 12)), world_map.free_cells(), rng)
    energy = draw(st.sampled_from([300.0, 3000.0, 20000.0]))
    robots = tuple(Robot(f"R{i}", RobotType(f"X{i}", 100.0, energy, SPECIALISTS[i % 4].capabilities), *start)
                   for i in range(draw(st.integers(1, 3))))
    claiming = draw(st.booleans())
    allocation = {r.id: [t.id for t in tasks[i::len(robots)]] for i, r in enumerate(robots)}
    world = World(world_map, robots, tasks, None if claiming else allocation, claiming=claiming,
                  type_names=[t.name for t in TYPES])
    names = st.one_of(st.sampled_from(LEAF_NAMES), st.just("ExecuteCurrent"), st.just("Visit"))
    calls = draw(st.lists(st.tuples(st.integers(0, len(robots) - 1), names), max_size=120))
    return world, calls


def call(world, table, agent, name):
    """One leaf; ``ExecuteCurrent`` executes the current task's type, ``Visit`` goes there and does it."""
    if name == "Visit":
        for step in ("GetTasks", "MoveToTask", "AvoidObstacle"):
            table[step]()
        name = "ExecuteCurrent"
    if name == "ExecuteCurrent":
        name = f"Execute{world.task_type[agent.current]}" if agent.current >= 0 else "ExecuteSearch"
    task = agent.current
    return name, table[name](), task


@settings(max_examples=150)
@given(worlds())
def test_world_invariants(case):
    world, calls = case
    table = [leaves(world, a.robot.id) for a in world.agents]
    executed = [0] * len(world.tasks)
    for agent in world.agents:
        agent.notes = []
    for i, called in calls:
        agent = world.agents[i]
        before = (agent.energy, agent.clock, agent.distance)
        name, status, task = call(world, table[i], agent, called)
        check_events(world, agent, name, status, task, before[2], one_leaf=called != "Visit")
        assert status in (Status.SUCCESS, Status.FAILURE)
        assert 0 <= agent.energy <= before[0]
        assert agent.clock >= before[1] and agent.distance >= before[2]
        assert world.map.free(agent.x, agent.y)
        if name.startswith("Execute") and status is Status.SUCCESS:
            executed[task] += 1
            assert agent.energy >= cost.RESERVE * agent.e0
    assert max(executed, default=0) <= 1
    assert sum(executed) == sum(1 for s in world.state if s >= TaskState.ACCOMPLISHED)


def check_events(world, agent, name, status, task, distance_before, one_leaf: bool) -> None:
    """The events the leaves noted: about this robot (after one leaf: where it stands now); the steps
    they walked are the distance it went; a task executed is one executed event, of the kind its state says."""
    events, agent.notes[:] = list(agent.notes), []
    assert all(e.robot == agent.robot.id for e in events)
    if one_leaf:
        assert all((e.x, e.y, e.time, e.energy) == (agent.x, agent.y, agent.clock, agent.energy) for e in events)
    walked = sum(e.steps for e in events if e.kind in (Kind.BLOCKED, Kind.ARRIVE, Kind.DETOUR))
    assert walked == agent.distance - distance_before
    done = [e for e in events if e.kind in EXECUTED]
    if name.startswith("Execute") and status is Status.SUCCESS:
        state = world.state[task]
        assert [(e.kind, e.task) for e in done] == [
            (Kind.ACCOMPLISH if state == TaskState.ACCOMPLISHED else Kind.LATE, world.tasks[task].id)]
    else:
        assert done == []
