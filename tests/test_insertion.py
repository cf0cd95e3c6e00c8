"""The insertion auction order: it keeps time windows, and it runs through the same handshake as SSI."""

from __future__ import annotations

import hashlib
import importlib.util
import json
import math
import os
import random
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from abte_dsl.command import cost
from abte_dsl.command.auction import auction
from abte_dsl.command.bus import SimulatedBus
from abte_dsl.command.handshake import HandshakeConfig
from abte_dsl.command.layer import run_handshake
from abte_dsl.command.layer import task_specs, team_states
from abte_dsl.command.protocol import RobotState, TaskSpec
from abte_dsl.world.scenario import read_scenario

TYPES = ("Excavation", "Search")
ROOT = Path(__file__).resolve().parents[1]


def robot(rid: str, excavation: float, x: float = 0, y: float = 0, energy: float = 20000) -> RobotState:
    return RobotState(rid, "X", 100, {"Excavation": excavation, "Search": 5}, x, y, energy, energy)


def in_time(state: RobotState, route) -> list[bool]:
    """Each task of ``route`` in time, by the auction's own cost model (Manhattan routes)."""
    x, y, clock, done = state.x, state.y, 0.0, []
    for t in route:
        c = state.capability(t.type)
        clock += cost.task_time(cost.path_cost(x, y, t.x, t.y), state.speed, t.workload, c)
        done.append(t.time_limit is None or clock <= t.time_limit)
        x, y = t.x, t.y
    return done


def covered(states, allocation) -> int:
    return sum(ok for s in states for t, ok in zip(allocation.tasks_of(s.id), in_time(s, allocation.tasks_of(s.id)))
               if t.time_limit is not None)


def test_a_task_the_fast_robot_would_do_late_goes_to_the_slow_one_in_time():
    """SSI gives all three to the specialist (it bids more on each), the third ends at 30.1 > 25; the
    insertion auction sees the window and gives the third to the other robot, in time at 20.1."""
    states = [robot("A", 10), robot("B", 5)]
    tasks = [TaskSpec(f"T{i}", "Excavation", 10, 0, 4, 25) for i in range(3)]
    assert covered(states, auction(states, tasks, "priority")) == 2
    result = auction(states, tasks, "insertion")
    assert covered(states, result) == 3
    assert result.plan() == {"A": ("T1", "T0"), "B": ("T2",)}  # equal added time: the earlier position


def test_a_timed_task_is_inserted_before_untimed_work():
    states = [robot("A", 10)]
    tasks = [TaskSpec("S", "Search", 50, 0), TaskSpec("E", "Excavation", 10, 0, 4, 15)]
    assert auction(states, tasks, "insertion").plan() == {"A": ("E", "S")}


timed_tasks_st = st.lists(
    st.tuples(st.sampled_from(TYPES), st.integers(0, 100), st.integers(0, 100), st.sampled_from((20, 40, 60))),
    max_size=12,
).map(lambda rows: [TaskSpec(f"T{i}", k, x, y, 2 if k == "Excavation" else 1, None if k == "Search" else limit)
                    for i, (k, x, y, limit) in enumerate(rows)])
team_st = st.lists(st.tuples(st.sampled_from((5, 10)), st.integers(0, 100), st.integers(0, 100),
                             st.sampled_from((3000, 20000))), min_size=1, max_size=4).map(
    lambda rows: [robot(f"R{i}", c, x, y, e) for i, (c, x, y, e) in enumerate(rows)])


@settings(max_examples=80, deadline=None)
@given(team_st, timed_tasks_st)
def test_a_sale_in_time_is_never_made_late_by_a_later_one(states, tasks):
    """Every round sold in time stays in time in the final routes: later insertions respect the slack."""
    result = auction(states, tasks, "insertion")
    for s in states:
        route = result.tasks_of(s.id)
        x, y, energy = s.x, s.y, s.energy
        for t in route:
            energy -= cost.task_energy(cost.path_cost(x, y, t.x, t.y), s.energy_factor, t.energy_rate, t.workload,
                                       s.capability(t.type))
            x, y = t.x, t.y
        assert energy >= cost.RESERVE * s.initial_energy - 1e-9
    sold = [t.id for a in result.assignments for t in a.tasks]
    assert len(sold) == len(set(sold))
    # Replaying the rounds: a task whose route had it in time when it was sold is in time at the end.
    routes = {s.id: [] for s in states}
    final = {t.id: ok for s in states for t, ok in zip(result.tasks_of(s.id), in_time(s, result.tasks_of(s.id)))}
    for r in result.rounds:
        order = [t for t in result.tasks_of(r.winner) if t.id in {x.id for x in routes[r.winner]} | {r.task.id}]
        routes[r.winner] = order
        state = next(s for s in states if s.id == r.winner)
        if r.task.time_limit is not None and dict(zip([t.id for t in order], in_time(state, order)))[r.task.id]:
            assert final[r.task.id], f"{r.task.id} was sold in time and ended late"


@settings(max_examples=10, deadline=None)
@given(team_st, timed_tasks_st)
def test_runs_through_the_same_handshake_as_ssi(states, tasks):
    """The command tree's CalculateBid runs the order: the same packets, the direct auction's allocation."""
    runs = {}
    for order in ("priority", "insertion"):
        config = HandshakeConfig(order=order, reply_timeout=2.0, appoint_timeout=2.0)
        result = run_handshake(SimulatedBus(), states, tasks, config=config, timeout=math.inf,
                               command=_command())
        assert result.unfinished == ()
        assert result.allocation == auction(states, tasks, order)
        assert {r: tuple(t.id for t in ts or ()) for r, ts in result.received.items()} == \
            {s.id: result.allocation.plan()[s.id] for s in states}
        runs[order] = result.stats
    assert runs["priority"] == runs["insertion"]  # the same packets, counted by kind


def _command():
    from abte_dsl.bt.nodes import BUILTINS
    from abte_dsl.bt.xml import read_tree

    return read_tree(ROOT / "trees" / "command.xml", BUILTINS)


# ------------------------------------------------------------------------- the fast path, pinned

GOLDEN = ROOT / "tests" / "golden" / "insertion.json"
SCENARIOS = [("tiny.xml", None), ("disaster_rescue.xml", None), ("limited_energy.xml", None),
             ("paper_tasks.xml", 60), ("paper_tasks.xml", 120)]


def _reference():
    """The insertion auction as first written, kept beside the benchmark that times the fast one against it."""
    spec = importlib.util.spec_from_file_location("reference_insertion", ROOT / "bench" / "reference_insertion.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.insertion_auction


def scattered(seed: int, robots: int, tasks: int) -> tuple[list[RobotState], list[TaskSpec]]:
    """A team spread over the map with mixed energies, speeds and skills, and tasks with fractional
    coordinates and mixed windows: what the generated benchmark team (all at one point) does not cover."""
    rng = random.Random(seed)
    kinds = ("Excavation", "Communication", "Search")
    states = [RobotState(f"R{i}", "X", rng.choice((50, 100, 150)),
                         {k: rng.choice((0, 5, 10)) for k in kinds} | {"Search": 5},
                         rng.uniform(0, 100), rng.uniform(0, 100), e, max(e, 20000))
              for i in range(robots) for e in [rng.choice((2000, 8000, 20000))]]
    specs = [TaskSpec(f"T{j}", rng.choice(kinds), round(rng.uniform(0, 100), 2), round(rng.uniform(0, 100), 2),
                      rng.randint(1, 4), rng.choice((None, 5, 15, 30, 60)), rng.choice((50, 100)),
                      rng.choice((50, 100, 200)))
             for j in range(tasks)]
    return states, specs


def cases() -> dict[str, tuple[list[RobotState], list[TaskSpec]]]:
    out = {}
    for name, n in SCENARIOS:
        scenario = read_scenario(ROOT / "scenarios" / name, tasks=n)
        out[f"{name}:{n or 'all'}"] = team_states(scenario), task_specs(scenario)
    for seed, robots, tasks in ((1, 3, 30), (2, 8, 80), (3, 16, 150)):
        out[f"scattered:{seed}:{robots}x{tasks}"] = scattered(seed, robots, tasks)
    return out


def digest(allocation) -> str:
    """Every round's winner, task and bids (values exact: ``repr`` round-trips) and the routes, hashed, in
    the JSON form of the first implementation (a round: task, winner, price, margin, every bid)."""
    first_form = allocation.to_json(rounds=False) | {"rounds": [
        {"task": r.task.id, "winner": r.winner, "price": r.price, "margin": r.margin,
         "bids": [{"robot": b.robot, "task": b.task, "value": b.value} for b in r.bids]} for r in allocation.rounds]}
    return hashlib.sha256(json.dumps(first_form, sort_keys=True).encode()).hexdigest()


def test_the_allocations_are_those_of_the_first_implementation():
    """Pinned on the shipped scenarios and scattered teams: same winners, same order, same prices."""
    made = {name: auction(*case, "insertion", bids=True) for name, case in cases().items()}
    got = {name: {"plan": {r: " ".join(ts) for r, ts in a.plan().items()}, "digest": digest(a)}
           for name, a in made.items()}
    if os.environ.get("ABTE_UPDATE_GOLDEN"):
        GOLDEN.write_text(json.dumps(got, indent=1, sort_keys=True) + "\n")
    want = json.loads(GOLDEN.read_text())
    for name in want:
        assert got[name]["plan"] == want[name]["plan"], name
        assert got[name]["digest"] == want[name]["digest"], name


@settings(max_examples=60, deadline=None)
@given(team_st, timed_tasks_st, st.integers(0, 2**16))
def test_equals_the_first_implementation(states, tasks, seed):
    """Random teams and tasks, plus a scattered case per example: the fast path and the reference agree
    round for round, bids included."""
    reference = _reference()
    assert auction(states, tasks, "insertion", bids=True) == reference(states, tasks)
    more = scattered(seed, 1 + seed % 5, seed % 40)
    assert auction(*more, "insertion", bids=True) == reference(*more)
