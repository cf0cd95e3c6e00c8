"""Both buses, their faults, and the handshake over them: rejected packets counted, allocation checked."""

from __future__ import annotations

import json
import logging
import math
import re
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_auction import paper_tasks, states_st, tasks_st, team

from abte_dsl.bt import xml as btxml
from abte_dsl.bt.palettes import read_palette
from abte_dsl.command.auction import Order, advance, auction, reauction
from abte_dsl.command.bus import Faults, Rule, SimulatedBus, ThreadedBus
from abte_dsl.command.handshake import Auctioneer, Bidder, HandshakeConfig
from abte_dsl.command.layer import CommandRobot
from abte_dsl.command.layer import run_handshake as run_command_tree
from abte_dsl.command.protocol import (AppointmentAck, CapabilityInstruction, RobotState, TaskAppointment,
                                      TaskInstruction, encode)
from abte_dsl.runtime import Status

# Bus seconds: real on the threaded bus. A run where every robot answers ends as soon as they have, so its
# deadlines are generous (never reached); a run that must wait out a deadline keeps it short, yet long
# enough that a loaded machine still schedules every present robot in time.
PRESENT = HandshakeConfig(reply_timeout=2.0, appoint_timeout=2.0, tries=1)  # exact packet counts: no retries
MISSING = HandshakeConfig(reply_timeout=0.4, appoint_timeout=0.6)
ROOMY = HandshakeConfig(reply_timeout=4.0, appoint_timeout=6.0)  # waits a loaded machine does not outlast
SIM = HandshakeConfig(reply_timeout=1.0, appoint_timeout=1.0)
TI, CI, TA, ACK = TaskInstruction.kind, CapabilityInstruction.kind, TaskAppointment.kind, AppointmentAck.kind
BUSES = {"simulated": SimulatedBus, "threaded": ThreadedBus}
ROOT = Path(__file__).resolve().parents[1]
PALETTE = read_palette(ROOT / "trees" / "nodes.xml")
COMMAND = btxml.read_tree(ROOT / "trees" / "command.xml", PALETTE)


def run_handshake(*args, **options):
    """The handshake as every robot runs it: by ticking the shipped command tree."""
    return run_command_tree(*args, command=COMMAND, palette=PALETTE, **options)


def handshake(kind: str, faults: Faults = Faults(), states=None, tasks=None, config=PRESENT, timeout: float = 5.0,
              **options):
    make = BUSES[kind]
    states = team(2) if states is None else states
    tasks = paper_tasks(24) if tasks is None else tasks
    return run_handshake(make(faults), states, tasks, config=config, timeout=timeout, **options), states, tasks


RETRY_NOISE = {"retransmitted", "duplicate"}


def assert_refused(kind: str, result, expected: dict, dropped: int, racy: tuple[str, ...] = ()) -> None:
    """Exact counts on the simulated bus. On the threaded bus a loaded machine can delay a reply past the
    next try, so a robot that did answer is asked again (``retransmitted``, then a ``duplicate`` reply),
    or past its deadline (``late``: the answer to a try already answered), and the last tries may come too
    late to be sent: there the reasons must match, give or take that noise and the ``racy`` ones, and at
    least one packet must have been lost where some was. (The callers check the allocation itself.)"""
    stats = result.stats
    if kind == "simulated":
        assert (stats.rejected, stats.dropped) == (expected, dropped)
        return
    allowed = set(expected) | RETRY_NOISE | {"late"}
    assert set(expected) - RETRY_NOISE - set(racy) <= set(stats.rejected) <= allowed, stats.rejected
    assert (stats.dropped > 0) == (dropped > 0)


def without(states, *robots):
    return [s for s in states if s.id not in robots]


# ------------------------------------------------------------------------------------------ the buses

def test_simulated_bus_delivers_in_time_order_only_when_advanced():
    bus = SimulatedBus(latency=0.5)
    a, b = bus.join("A"), bus.join("B")
    b.expect(TI)
    a.send("B", TaskInstruction("A1", "A", (), 1.0, 2.0))
    assert b.take(TI) is None and bus.next_arrival() == 0.5
    bus.advance(0.4)
    assert b.take(TI) is None
    bus.advance(0.6)
    assert b.take(TI).auction == "A1" and bus.now() == 0.6
    with pytest.raises(ValueError, match="cannot go back"):
        bus.advance(0.1)


def test_simulated_mailbox_never_blocks():
    box = SimulatedBus().join("A")
    with pytest.raises(RuntimeError, match="never blocks"):
        box.wait(0, 1.0)


def test_threaded_wait_wakes_on_arrival_and_on_deadline():
    bus = ThreadedBus(Faults(rules=(Rule("delay", kind=TI, delay=0.03),)))
    a, b = bus.join("A"), bus.join("B")
    b.expect(TI)
    start = time.monotonic()
    b.wait(b.arrivals, bus.now() + 0.02)  # nothing comes: returns at the deadline, not before
    assert time.monotonic() - start >= 0.015 and b.take(TI) is None
    since, start = b.arrivals, time.monotonic()
    a.send("B", TaskInstruction("A1", "A", (), 1.0, 2.0))
    b.wait(since, bus.now() + 60.0)  # the delayed packet wakes it, long before the deadline however loaded the machine
    assert b.arrivals > since and time.monotonic() - start < 30.0 and b.take(TI) is not None
    bus.flush()


@pytest.mark.parametrize("rule, copies", [
    (Rule("drop", to="B"), 0), (Rule("drop", to="A"), 1), (Rule("duplicate", kind=TI), 2),
    (Rule("drop", kind=CI), 1), (Rule("duplicate", sender="A", times=0), 1),
])
def test_rules_match_on_every_given_field(rule, copies):
    bus = SimulatedBus(Faults(rules=(rule,)), latency=0)
    a, b = bus.join("A"), bus.join("B")
    b.expect(TI)
    a.send("B", TaskInstruction("A1", "A", (), 1.0, 2.0))
    stats = bus.stats()
    assert (stats.delivered, stats.rejected.get("duplicate", 0)) == (min(copies, 1), max(0, copies - 1))


def test_random_faults_are_reproducible_by_seed():
    def run(seed):
        result, _, _ = handshake("simulated", Faults(drop=0.2, duplicate=0.2, seed=seed), team(3), paper_tasks(40))
        return result.stats, result.allocation
    assert run(3) == run(3)
    assert run(3) != run(4)


def test_a_robot_off_the_bus_gets_nothing():
    bus = SimulatedBus(latency=0)
    a = bus.join("A")
    bus.join("B")
    bus.leave("B")
    a.broadcast(TaskInstruction("A1", "A", (), 1.0, 2.0))
    assert bus.members == ("A",) and bus.stats().delivered == 0


# ---------------------------------------------------------------------------------- the handshake

@pytest.mark.parametrize("kind", BUSES)
def test_fault_free_handshake_equals_the_direct_auction(kind):
    result, states, tasks = handshake(kind)
    assert result.allocation == auction(states, tasks)
    assert result.stats.rejected == {} and result.unfinished == ()
    assert (result.stats.sent, result.stats.delivered) == (32, 32)  # 8 robots x 4 packets
    assert result.silent == result.unacknowledged == ()
    assert all(result.received[s.id] == result.allocation.tasks_of(s.id) for s in states)


@pytest.mark.parametrize("kind", BUSES)
def test_a_bidder_that_never_replies_is_left_out_at_the_deadline(kind):
    start = time.monotonic()
    result, states, tasks = handshake(kind, Faults(muted=frozenset({"R3-1"})), config=MISSING)
    assert result.allocation == auction(without(states, "R3-1"), tasks) and result.silent == ("R3-1",)
    # the instruction is tried again and again, R3-1 answers every try and acknowledges the appointment: all lost
    tries = MISSING.tries
    assert_refused(kind, result, {"retransmitted": tries - 1}, dropped=tries + 1)
    assert result.received["R3-1"] == ()  # it still hears the appointment: nothing for it
    if kind == "threaded":
        assert time.monotonic() - start >= MISSING.reply_timeout


@pytest.mark.parametrize("kind", BUSES)
def test_lost_instruction_the_robot_neither_bids_nor_accepts_the_appointment(kind):
    result, states, tasks = handshake(kind, Faults(rules=(Rule("drop", to="R2-2", kind=TI),)), config=MISSING)
    assert result.allocation == auction(without(states, "R2-2"), tasks)
    assert result.received["R2-2"] is None  # listening timed out
    # the appointment of an auction it never joined; every try of the instruction lost
    assert_refused(kind, result, {"foreign": 1}, dropped=MISSING.tries)


@pytest.mark.parametrize("kind", BUSES)
def test_lost_appointment_the_robot_gives_up_at_its_deadline(kind):
    result, states, tasks = handshake(kind, Faults(rules=(Rule("drop", to="R4-1", kind=TA),)), config=MISSING)
    full = auction(states, tasks)
    assert full.tasks_of("R4-1")  # it had won tasks: they must not be stranded with a robot that never heard
    assert result.received["R4-1"] is None and result.unacknowledged == ("R4-1",)
    assert result.allocation.tasks_of("R4-1") == ()
    assert result.allocation.unallocated == full.unallocated + full.tasks_of("R4-1")
    assert all(result.allocation.tasks_of(s.id) == full.tasks_of(s.id) for s in without(states, "R4-1"))
    assert_refused(kind, result, {}, dropped=MISSING.tries)


@pytest.mark.parametrize("kind", BUSES)
def test_a_late_appointment_is_refused_and_its_tasks_reported(kind):
    late = Faults(rules=(Rule("delay", to="R4-1", kind=TA, delay=2 * MISSING.appoint_timeout),))
    result, states, tasks = handshake(kind, late, config=MISSING)
    full = auction(states, tasks)
    assert result.received["R4-1"] is None and result.unacknowledged == ("R4-1",)
    assert result.allocation.unallocated == full.unallocated + full.tasks_of("R4-1")
    assert_refused(kind, result, {"late": MISSING.tries}, dropped=0)


@pytest.mark.parametrize("kind", BUSES)
def test_every_acknowledgement_lost_the_tasks_are_reported_never_resold(kind):
    """The two generals: R4-1 holds its appointment, the auctioneer cannot know it. Its tasks are
    reported unallocated rather than sold to a second robot, so no task is ever executed twice."""
    result, states, tasks = handshake(kind, Faults(rules=(Rule("drop", sender="R4-1", kind=ACK),)), config=MISSING)
    full = auction(states, tasks)
    assert result.received["R4-1"] == full.tasks_of("R4-1") and result.unacknowledged == ("R4-1",)
    assert result.allocation.unallocated == full.unallocated + full.tasks_of("R4-1")
    assert_nothing_lost_or_held_twice(result, states, tasks)
    # R4-1 answered every try, and every answer was lost
    assert_refused(kind, result, {"retransmitted": MISSING.tries - 1}, dropped=MISSING.tries)


@pytest.mark.parametrize("kind", BUSES)
@pytest.mark.parametrize("lost", [Rule("drop", to="R4-1", kind=TA, times=2), Rule("drop", kind=ACK, times=5),
                                  Rule("drop", to="R2-2", kind=TI, times=3), Rule("drop", kind=CI, times=6)],
                         ids=["appointment", "acknowledgements", "instruction", "replies"])
def test_a_lost_packet_is_retransmitted_and_the_allocation_is_unchanged(kind, lost):
    """Every robot answers in the end, so the allocation is exact: the waits are long enough for any load
    (the auctioneer stops waiting as soon as every answer is in)."""
    result, states, tasks = handshake(kind, Faults(rules=(lost,)), config=ROOMY, timeout=60.0)
    assert result.allocation == auction(states, tasks) and result.silent == result.unacknowledged == ()
    assert all(result.received[s.id] == result.allocation.tasks_of(s.id) for s in states)


def assert_nothing_lost_or_held_twice(result, states, tasks):
    """Every task is appointed once or reported unallocated; a robot holds exactly what it was appointed."""
    allocation = result.allocation
    appointed = [t.id for a in allocation.assignments for t in a.tasks]
    assert sorted(appointed + [t.id for t in allocation.unallocated]) == sorted(t.id for t in tasks)
    for s in states:
        if allocation.tasks_of(s.id):
            assert result.received[s.id] == allocation.tasks_of(s.id), f"{s.id} never heard of its tasks"
    held = [t.id for r in result.received.values() if r for t in r]
    assert len(held) == len(set(held)), "a task is held by two robots"


@pytest.mark.parametrize("drop", [0.0, 0.1, 0.3, 0.5])
def test_random_loss_and_duplication_lose_no_task_on_the_simulated_bus(drop):
    states, tasks = team(2), paper_tasks(24)
    full, equal = auction(states, tasks), 0
    for seed in range(25):
        result = run_handshake(SimulatedBus(Faults(drop=drop, duplicate=0.2, seed=seed)), states, tasks,
                               config=MISSING)
        assert_nothing_lost_or_held_twice(result, states, tasks)
        if not result.silent and not result.unacknowledged:
            assert result.allocation == full
            equal += 1
    assert equal >= {0.0: 25, 0.1: 25, 0.3: 22, 0.5: 8}[drop]  # retransmission mostly succeeds


@pytest.mark.parametrize("drop", [0.1, 0.3, 0.5])
def test_random_loss_and_duplication_lose_no_task_on_the_threaded_bus(drop):
    states, tasks = team(1), paper_tasks(12)
    config = HandshakeConfig(reply_timeout=0.25, appoint_timeout=0.25)
    for seed in range(2):
        result = run_handshake(ThreadedBus(Faults(drop=drop, duplicate=0.2, seed=seed)), states, tasks,
                               config=config, timeout=5.0)
        assert_nothing_lost_or_held_twice(result, states, tasks)
        if not result.silent and not result.unacknowledged:
            assert result.allocation == auction(states, tasks)


def test_a_deeply_nested_packet_is_counted_and_dropped():
    bus = SimulatedBus(latency=0)
    box = bus.join("R1")
    bus.inject("R1", b"[" * 100_000 + b"]" * 100_000)
    bus.inject("R1", b'{"v":2,"kind":"TaskInstruction","auction":"A","sender":"R","attempt":1,"tasks":[],'
                     b'"appoint_by":1,"reply_by":' + b"9" * 400 + b"}")
    assert box.rejected == {"malformed": 2} and bus.stats().rejected == {"malformed": 2}


@pytest.mark.parametrize("kind", BUSES)
def test_every_packet_duplicated_every_copy_rejected(kind):
    result, states, tasks = handshake(kind, Faults(duplicate=1.0))
    assert result.allocation == auction(states, tasks)
    # 8 robots x 4 packets, less the 4 a robot sends itself (they never cross the radio)
    assert result.stats.rejected == {"duplicate": 28} and result.stats.duplicated == 28


@pytest.mark.parametrize("kind", BUSES)
def test_a_late_reply_is_counted_and_left_out(kind):
    late = Faults(rules=(Rule("delay", sender="R2-1", kind=CI, delay=3 * MISSING.reply_timeout),))
    result, states, tasks = handshake(kind, late, config=MISSING)
    assert result.allocation == auction(without(states, "R2-1"), tasks)
    # the instruction is tried again and R2-1 answers each try, all late; it still hears the appointment
    # (nothing for it) and acknowledges it: refused as from a robot that did not bid -- or, on the threaded
    # bus, as late if the auctioneer already stopped waiting
    tries = MISSING.tries
    assert_refused(kind, result, {"late": tries, "retransmitted": tries - 1, "unexpected": 1}, dropped=0,
                   racy=("unexpected",))
    assert result.received["R2-1"] == ()


def test_forged_packets_during_the_auction_are_each_rejected_once():
    bus = SimulatedBus(latency=0.01)
    states, tasks = team(2), paper_tasks(24)
    for s in states:
        bus.join(s.id)
    second = states[1]
    forged = {
        "malformed": b"\x00garbage",
        "version": json.dumps({"v": 1, "kind": CI}).encode(),
        "foreign": encode(CapabilityInstruction("B7", second.id, second)),
        "unexpected": encode(CapabilityInstruction("A1", "X9", RobotState("X9", "R2", 100, {}, 0, 0, 1, 1))),
        "duplicate": encode(CapabilityInstruction("A1", second.id, second)),  # first copy wins, the real one is refused
    }
    for data in forged.values():
        bus.inject(states[0].id, data, delay=0.005)
    result = run_handshake(bus, states, tasks, config=SIM)
    assert result.allocation == auction(states, tasks)
    assert result.stats.rejected == {reason: 1 for reason in forged}
    assert bus.mailbox(states[0].id).rejected == {reason: 1 for reason in forged}


@pytest.mark.parametrize("kind", BUSES)
def test_reauction_over_the_bus_among_the_live_robots(kind):
    bus, config = BUSES[kind](), PRESENT
    states, tasks = team(2), paper_tasks(32)
    first = run_handshake(bus, states, tasks, config=config, timeout=5.0).allocation
    dead = "R1-1"
    bus.leave(dead)
    live = without(states, dead)
    pending = {s.id: first.tasks_of(s.id) for s in live}
    projected = [advance(s, pending[s.id]) for s in live]
    again = run_handshake(bus, projected, first.tasks_of(dead), auctioneer="R2-2", config=config,
                          auction_id="A2", timeout=5.0)
    assert again.allocation == reauction(first.tasks_of(dead), live, pending)
    assert again.stats.rejected == {}
    assert sorted(t.id for s in live for t in again.received[s.id]) == sorted(t.id for t in first.tasks_of(dead))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(states_st, tasks_st, st.sampled_from(Order))
def test_threaded_and_simulated_buses_give_the_same_allocation(states, tasks, order):
    outcomes = []
    for make in (SimulatedBus, ThreadedBus):
        config = HandshakeConfig(order=order, reply_timeout=2.0, appoint_timeout=2.0)
        result = run_handshake(make(), states, tasks, auctioneer=states[-1].id, config=config, timeout=5.0)
        assert result.unfinished == ()
        outcomes.append((result.allocation, result.received))
    assert outcomes[0] == outcomes[1]
    assert outcomes[0][0] == auction(states, tasks, order)


# ------------------------------------------------------------------------------- the steps themselves

def test_steps_return_running_until_their_packet_arrives():
    """What a command-tree leaf sees: RUNNING, RUNNING, ..., then SUCCESS, with wake_at as the deadline."""
    bus = SimulatedBus(latency=0.1)
    states, tasks = team(1), paper_tasks(8)
    boxes = {s.id: bus.join(s.id) for s in states}
    chief = Auctioneer(boxes["R1-1"], "A1", [s.id for s in states], tasks, SIM)
    bidder = Bidder(boxes["R2-1"], states[1], listen_until=5.0)
    assert bidder.receive_notification() is Status.RUNNING and bidder.wake_at() == 5.0
    assert chief.notify() is Status.SUCCESS
    retry = SIM.reply_timeout / SIM.tries  # the next try of the instruction comes before the deadline
    assert chief.receive_information() is Status.RUNNING and chief.wake_at() == pytest.approx(retry)
    bus.advance(0.1)
    assert bidder.receive_notification() is Status.SUCCESS and bidder.send_information() is Status.SUCCESS
    assert bidder.wait_allocation() is Status.RUNNING and bidder.wake_at() == pytest.approx(2.0)
    bus.advance(0.3)
    assert chief.receive_information() is Status.RUNNING  # three robots have not replied: tried again
    assert chief.wake_at() == pytest.approx(2 * retry)
    bus.advance(1.0)
    assert chief.receive_information() is Status.SUCCESS and list(chief.states) == ["R2-1"]
    assert chief.calculate_bid() is Status.SUCCESS and chief.allocate_tasks() is Status.SUCCESS
    assert chief.confirm_allocation() is Status.RUNNING and chief.unacknowledged == ("R2-1",)
    bus.advance(1.1)
    assert bidder.wait_allocation() is Status.SUCCESS  # and acknowledges it
    assert bidder.tasks == auction([states[1]], tasks).tasks_of("R2-1")
    bus.advance(1.3)
    assert chief.confirm_allocation() is Status.SUCCESS and chief.confirmed() == chief.allocation


def test_a_robot_that_hears_nothing_fails_at_its_listening_deadline():
    bus = SimulatedBus()
    box = bus.join("R1")
    robot = CommandRobot(COMMAND, PALETTE, box, Bidder(box, RobotState("R1", "R1", 1, {}, 0, 0, 1, 1), listen_until=3.0))
    assert bus.run([robot]) == () and robot.status is Status.FAILURE and bus.now() == 3.0
    assert math.isinf(SimulatedBus().next_arrival())


def test_the_documented_example_runs(capsys):
    doc = Path(__file__).resolve().parents[1] / "docs" / "command_layer.md"
    (example,) = re.findall(r"```python\n(.*?)```", doc.read_text(), re.S)
    import os
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        exec(compile(example, str(doc), "exec"), {})
    finally:
        os.chdir(cwd)
    assert capsys.readouterr().out == "T3 R1-1 8.93 4.6\n"


def test_refusals_are_logged_once_per_peer_per_interval(caplog):
    from abte_dsl.command.bus import RefusalLog

    now = [0.0]
    refusals = RefusalLog(interval=5.0, clock=lambda: now[0])
    with caplog.at_level("INFO", logger="abte_dsl.command.bus"):
        for t in (0.0, 1.0, 2.0, 4.9, 5.0, 5.5):
            now[0] = t
            refusals.note("A", "B", logging.WARNING, f"A refused x at {t}")
        refusals.note("A", "C", logging.WARNING, "A refused y")
    assert [r.getMessage() for r in caplog.records] == [
        "A refused x at 0.0", "A refused x at 5.0 (and 3 more refused from B since the last line)", "A refused y"]
