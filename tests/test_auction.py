"""The SSI auction: its invariants, and each order against a naive implementation of its rule written here."""

from __future__ import annotations

import csv
from dataclasses import replace
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from abte_dsl.command import cost
from abte_dsl.command.auction import Allocation, Order, advance, auction, offer, reauction
from abte_dsl.command.protocol import RobotState, TaskSpec
from abte_dsl.errors import AbteError

TYPES = ("Excavation", "Communication", "Transportation", "Search")
PRIORITY = dict(zip(TYPES, (4, 3, 2, 1)))
REFERENCE = Path(__file__).resolve().parent / "data" / "abte_tasks_120.csv"  # the authors' published list


# ------------------------------------------------------------------------------------------- builders

def robot(rid: str, kind: int, energy: float = 20000, x: float = 50, y: float = 50, e0: float = 20000) -> RobotState:
    caps = {t: (10 if i == kind else 5) for i, t in enumerate(TYPES)}
    return RobotState(rid, f"R{kind + 1}", 100, caps, x, y, energy, e0)


def team(groups: int, energy: float = 20000) -> list[RobotState]:
    return [robot(f"R{k + 1}-{g}", k, energy, e0=energy) for g in range(1, groups + 1) for k in range(4)]


def task(tid: str, kind: str, x: float, y: float) -> TaskSpec:
    return TaskSpec(tid, kind, x, y, PRIORITY[kind], None if kind == "Search" else 60)


def paper_tasks(n: int = 120) -> list[TaskSpec]:
    with open(REFERENCE, newline="") as handle:
        rows = list(csv.DictReader(handle))[:n]
    return [task(r["id"], r["type"], int(r["x"]), int(r["y"])) for r in rows]


# Small integer ranges on purpose: they make equal bids (ties) common.
states_st = st.lists(
    st.builds(lambda caps, x, y, e, e0: (caps, x, y, e, e0),
              st.tuples(*(st.sampled_from((0, 5, 10)) for _ in TYPES)),
              st.integers(0, 10), st.integers(0, 10),
              st.sampled_from((1000, 2500, 5000, 20000)), st.sampled_from((5000, 20000))),
    min_size=1, max_size=6,
).map(lambda rows: [RobotState(f"R{i}", "X", 100, dict(zip(TYPES, caps)), x, y, min(e, e0), e0)
                    for i, (caps, x, y, e, e0) in enumerate(rows)])
tasks_st = st.lists(
    st.tuples(st.sampled_from(TYPES), st.integers(0, 10), st.integers(0, 10), st.integers(1, 4),
              st.sampled_from((50, 100, 200))),
    max_size=14,
).map(lambda rows: [TaskSpec(f"T{i}", k, x, y, p, None, 100, w) for i, (k, x, y, p, w) in enumerate(rows)])


# ------------------------------------------------------------------------------ naive reference rules

def ref_energy_cost(x, y, s: RobotState, t: TaskSpec) -> float:
    return cost.task_energy(cost.path_cost(x, y, t.x, t.y), s.energy_factor, t.energy_rate, t.workload,
                            s.capability(t.type))


def ref_where(s: RobotState, won: list[TaskSpec]) -> tuple[float, float, float]:
    """Replay the robot's wins from its reported state: no virtual-state bookkeeping to get wrong."""
    x, y, energy = s.x, s.y, s.energy
    for t in won:
        energy -= ref_energy_cost(x, y, s, t)
        x, y = t.x, t.y
    return x, y, energy


def ref_bid(s: RobotState, won: list[TaskSpec], t: TaskSpec) -> float | None:
    if s.capability(t.type) <= 0:
        return None
    x, y, energy = ref_where(s, won)
    ec = ref_energy_cost(x, y, s, t)
    if energy - ec < 0.05 * s.initial_energy:
        return None
    tc = cost.path_cost(x, y, t.x, t.y) / s.speed + t.workload / s.capability(t.type)
    return cost.bid(energy, ec, s.initial_energy, tc)


def ref_sequential(states, tasks, sequence) -> dict[str, list[str]]:
    won = {s.id: [] for s in states}
    for t in sequence:
        offers = [(b, -i, s.id) for i, s in enumerate(states) if (b := ref_bid(s, won[s.id], t)) is not None]
        if offers:
            won[max(offers)[2]].append(t)
    return {r: [t.id for t in ts] for r, ts in won.items()}


def ref_priority(states, tasks):
    return ref_sequential(states, tasks, [tasks[j] for j in sorted(range(len(tasks)),
                                                                   key=lambda j: (-tasks[j].priority, j))])


def ref_listed(states, tasks):
    return ref_sequential(states, tasks, tasks)


def ref_global(states, tasks):
    won = {s.id: [] for s in states}
    left = list(range(len(tasks)))
    while True:
        offers = [(b, -i, -j) for i, s in enumerate(states) for j in left
                  if (b := ref_bid(s, won[s.id], tasks[j])) is not None]
        if not offers:
            return {r: [t.id for t in ts] for r, ts in won.items()}
        _, i, j = max(offers)
        won[states[-i].id].append(tasks[-j])
        left.remove(-j)


REFERENCES = {"priority": ref_priority, "listed": ref_listed, "global": ref_global}


# ------------------------------------------------------------------------------------------ properties

@settings(max_examples=150, deadline=None)
@given(states_st, tasks_st, st.sampled_from(sorted(REFERENCES)))  # insertion: tests/test_insertion.py
def test_matches_the_naive_rule(states, tasks, order):
    assert auction(states, tasks, order).plan() == {r: tuple(ts) for r, ts in REFERENCES[order](states, tasks).items()}


@settings(max_examples=150, deadline=None)
@given(states_st, tasks_st, st.sampled_from(Order))
def test_every_task_goes_to_at_most_one_robot(states, tasks, order):
    result = auction(states, tasks, order)
    sold = [t.id for a in result.assignments for t in a.tasks]
    assert len(sold) == len(set(sold))
    assert sorted(sold + [t.id for t in result.unallocated]) == sorted(t.id for t in tasks)


@settings(max_examples=150, deadline=None)
@given(states_st, tasks_st, st.sampled_from(Order))
def test_no_robot_is_allocated_past_its_reserve(states, tasks, order):
    result = auction(states, tasks, order)
    for s in states:
        x, y, energy = s.x, s.y, s.energy
        for t in result.tasks_of(s.id):
            energy -= ref_energy_cost(x, y, s, t)
            x, y = t.x, t.y
            assert energy >= cost.RESERVE * s.initial_energy


@settings(max_examples=60, deadline=None)
@given(states_st, tasks_st, st.sampled_from(Order))
def test_each_round_is_won_by_its_best_bid(states, tasks, order):
    for r, summary in zip(auction(states, tasks, order, bids=True).rounds, auction(states, tasks, order).rounds):
        assert summary == replace(r, bids=())  # the summary is the same with or without every bid
        assert r.bidders == len(r.bids)
        if r.winner is not None:
            assert r.price == max(b.value for b in r.bids)
            assert r.winner == next(b.robot for b in r.bids if b.value == r.price)
            assert r.margin is None or r.margin >= 0
            others = [b for b in r.bids if b.robot != r.winner]
            runner = max(others, key=lambda b: b.value, default=None)  # the first best of the others
            assert (r.runner_up, r.runner_up_bid) == ((runner.robot, runner.value) if runner else (None, None))


@settings(max_examples=150, deadline=None)
@given(states_st, tasks_st, st.sampled_from(sorted(REFERENCES)))
def test_the_array_offers_are_the_robot_by_robot_ones_bit_for_bit(states, tasks, order):
    """A large auction makes its offers as arrays (command.virtual), a small one robot by robot: on the
    same inputs, the same rounds (every bid's value) and the same routes."""
    from abte_dsl.command.auction import auction_sequence
    from abte_dsl.command.virtual import VirtualTeam, sell_globally, sell_in_sequence

    one_by_one = auction(states, tasks, order, bids=True)
    team = VirtualTeam(states, tasks)
    rounds = (sell_globally(team, tasks, True) if order == "global"
              else sell_in_sequence(team, auction_sequence(tasks, order), True))
    assert tuple(rounds) == one_by_one.rounds
    assert [tuple(w) for w in team.won] == [a.tasks for a in one_by_one.assignments]


# --------------------------------------------------------------------------------------------- examples

def test_ties_go_to_the_robot_first_in_the_team():
    twins = [robot("B", 0), robot("A", 0)]
    result = auction(twins, [task("T1", "Excavation", 60, 50)])
    assert result.plan() == {"B": ("T1",), "A": ()}
    assert result.rounds[0].margin == 0


def test_global_ties_between_tasks_go_to_the_first_listed():
    same = [task("T2", "Search", 40, 50), task("T1", "Search", 60, 50)]
    assert auction([robot("R", 3)], same, "global").plan() == {"R": ("T2", "T1")}


def test_virtual_state_advances_with_each_win():
    near, far = task("T1", "Excavation", 51, 50), task("T2", "Excavation", 52, 50)
    first = robot("R1", 0)
    result = auction([first], [near, far], "listed")
    after_one = advance(first, [near])
    assert (after_one.x, after_one.y) == (51, 50)
    assert result.rounds[1].price == offer(after_one, far)


def test_a_task_nobody_can_afford_is_unallocated_and_reported():
    poor = [robot("R1", 0, energy=2000)]  # executing costs 1000 (specialist) or 2000; reserve 100
    tasks = [task("T1", "Excavation", 50, 50), task("T2", "Search", 50, 50)]
    result = auction(poor, tasks)
    assert result.plan() == {"R1": ("T1",)}
    assert [t.id for t in result.unallocated] == ["T2"]
    assert result.rounds[1].winner is None and result.rounds[1].bids == ()
    assert result.to_json()["unallocated"] == [{"id": "T2", "type": "Search", "x": 50, "y": 50}]


def test_priority_order_sells_high_priority_tasks_first():
    tasks = [task("T1", "Search", 50, 50), task("T2", "Excavation", 50, 50), task("T3", "Communication", 50, 50)]
    assert [r.task.id for r in auction(team(1), tasks).rounds] == ["T2", "T3", "T1"]
    assert [r.task.id for r in auction(team(1), tasks, "listed").rounds] == ["T1", "T2", "T3"]


def test_json_has_the_spec_shape_in_execution_order():
    result = auction(team(3), paper_tasks(24))
    doc = result.to_json()
    assert [a["robot"] for a in doc["allocation"]][:2] == [{"id": "R1-1", "type": "R1"}, {"id": "R2-1", "type": "R2"}]
    for entry, assignment in zip(doc["allocation"], result.assignments):
        assert [t["id"] for t in entry["tasks"]] == [t.id for t in assignment.tasks]
        assert all(set(t) == {"id", "type", "x", "y"} for t in entry["tasks"])
    summary = {"task", "winner", "price", "runner_up", "runner_up_bid", "margin", "bidders"}
    assert len(doc["rounds"]) == 24 and set(doc["rounds"][0]) == summary
    assert set(auction(team(3), paper_tasks(24), bids=True).to_json()["rounds"][0]) == summary | {"bids"}
    assert "rounds" not in result.to_json(rounds=False)


@pytest.mark.parametrize("energy, unallocated, by_specialists", [(20000, 0, 98), (10000, 60, 27), (2500, 106, 5)])
def test_paper_team_on_the_reference_list(energy, unallocated, by_specialists):
    """Pinned figures for 12 robots on the authors' 120 tasks; with too little energy the low priorities go."""
    result = auction(team(3, energy), paper_tasks(120))
    assert len(result.unallocated) == unallocated
    assert all(t.priority <= 2 for t in result.unallocated) or energy < 10000
    specialists = sum(t.type == TYPES[int(a.type[1]) - 1] for a in result.assignments for t in a.tasks)
    assert specialists == by_specialists


@pytest.mark.parametrize("call, message", [
    (lambda: auction(team(1), [], "random"), "unknown auction order 'random' (one of priority, listed, global, insertion)"),
    (lambda: auction([robot("R", 0), robot("R", 1)], []), "robot R appears twice in the auction"),
    (lambda: auction(team(1), [task("T", "Search", 0, 0)] * 2), "task T appears twice in the auction"),
])
def test_bad_calls_say_what_is_wrong(call, message):
    with pytest.raises(AbteError) as err:
        call()
    assert message in str(err.value)


# ------------------------------------------------------------------------------------------ re-auction

def test_reauction_gives_a_dead_robots_unfinished_tasks_to_the_live_ones():
    states, tasks = team(2), paper_tasks(40)
    first = auction(states, tasks)
    dead = "R1-1"
    orphans = first.tasks_of(dead)[2:]  # it finished two, then died
    live = [s for s in states if s.id != dead]
    pending = {s.id: first.tasks_of(s.id) for s in live}
    again = reauction(orphans, live, pending, bids=True)
    assert dead not in again.plan()
    assert sorted(t for ts in again.plan().values() for t in ts) == sorted(t.id for t in orphans)
    # each live robot bid from where its own pending tasks leave it
    assert again.rounds[0].bids[0].value == offer(advance(live[0], pending[live[0].id]), again.rounds[0].task)
    merged = first.extended(again)
    assert merged.tasks_of(dead) == first.tasks_of(dead)[:2]
    for s in live:
        assert merged.tasks_of(s.id) == first.tasks_of(s.id) + again.tasks_of(s.id)


def test_advance_refuses_a_task_the_robot_cannot_do():
    unable = RobotState("R", "X", 100, {"Search": 5}, 0, 0, 100, 100)
    with pytest.raises(AbteError, match="cannot execute Excavation task T1"):
        advance(unable, [task("T1", "Excavation", 0, 0)])


def test_allocation_is_a_value():
    one = auction(team(1), paper_tasks(8))
    assert isinstance(one, Allocation) and one == auction(team(1), paper_tasks(8))


# ------------------------------------------------------------------------------------------- the table

def test_the_table_shows_a_task_won_by_the_only_bid():
    """A task only one robot can afford has no runner-up: its margin is None, and the table says so."""
    from click.testing import CliRunner

    from abte_dsl.cli import main

    scenario = Path(__file__).resolve().parents[1] / "scenarios" / "disaster_rescue.xml"
    result = CliRunner().invoke(main, ["auction", str(scenario), "--groups", "3", "--tasks", "200"])
    assert result.exit_code == 0, result.output
    assert "only bid" in result.output and "Traceback" not in result.output
