"""The network bus: the handshake between ZeroMQ endpoints on 127.0.0.1 (free ports), lossy and not."""

from __future__ import annotations

import json
import math
import threading
import time
from concurrent.futures import Future
from pathlib import Path

import pytest

zmq = pytest.importorskip("zmq")

from abte_dsl.bt.nodes import BUILTINS  # noqa: E402
from abte_dsl.bt.xml import read_tree  # noqa: E402
from abte_dsl.command.bus import SimulatedBus  # noqa: E402
from abte_dsl.command.faults import Faults  # noqa: E402
from abte_dsl.command.handshake import Auctioneer, Bidder, HandshakeConfig  # noqa: E402
from abte_dsl.command.layer import auction_scenario, task_specs, team_states  # noqa: E402
from abte_dsl.command.keys import make_keys, read_keys  # noqa: E402
from abte_dsl.command.netbus import NetBus, check_address  # noqa: E402
from abte_dsl.command.protocol import RobotState  # noqa: E402
from abte_dsl.command.wire import new_epoch, read_beat  # noqa: E402
from abte_dsl.errors import AbteError  # noqa: E402
from abte_dsl.team.launch import free_addresses  # noqa: E402
from abte_dsl.team.roles import EVOLVING_POLL, NetRobot  # noqa: E402
from abte_dsl.world.scenario import read_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent

COMMAND = read_tree(ROOT / "trees" / "command.xml", BUILTINS)
CONFIG = HandshakeConfig(reply_timeout=3.0, appoint_timeout=3.0, tries=15)
EPOCH = new_epoch()


@pytest.fixture(scope="module")
def keyring(tmp_path_factory):
    """``keyring(robots)``: each robot's TeamKeys, one team (keys made once per set of names)."""
    made = {}

    def keys(robots):
        robots = tuple(robots)
        if robots not in made:
            folder = make_keys(tmp_path_factory.mktemp("keys"), robots)
            made[robots] = {r: read_keys(folder, r, robots) for r in robots}
        return made[robots]

    return keys


def net_bus(robot, addresses, keyring, **kwargs) -> NetBus:
    return NetBus(robot, addresses, keyring(addresses)[robot], kwargs.pop("epoch", EPOCH), **kwargs)


def handshake_over_zmq(scenario, keyring, faults=lambda k: Faults()):
    """Every robot of ``scenario`` on its own NetBus, in its own thread; the auctioneer's confirmed allocation."""
    states, tasks = team_states(scenario), task_specs(scenario)
    addresses = free_addresses([s.id for s in states])
    buses = [net_bus(s.id, addresses, keyring, faults=faults(k)) for k, s in enumerate(states)]
    try:
        start = buses[0].now()
        boss = Auctioneer(buses[0].mailbox(states[0].id), "A1", [s.id for s in states], tasks, CONFIG)
        robots = [NetRobot(COMMAND, BUILTINS, bus.mailbox(s.id), Bidder(bus.mailbox(s.id), s, start + 5.0),
                           boss if k == 0 else None) for k, (s, bus) in enumerate(zip(states, buses))]
        left = []
        threads = [threading.Thread(target=lambda b=bus, r=robot: left.extend(b.run([r], 20.0)))
                   for bus, robot in zip(buses, robots)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(30.0)
        assert not left and not any(t.is_alive() for t in threads)
        return boss.confirmed(), robots, buses
    finally:
        for bus in buses:
            bus.close()


def test_an_evolution_that_ends_between_two_looks_still_wakes_its_robot():
    """Its thread can end after a tick saw it running and before the robot asks when to wake: the robot
    looks again within a poll to take the result, instead of sleeping until a packet or its deadline."""
    bus = SimulatedBus()
    box = bus.join("R1")
    robot = NetRobot(COMMAND, BUILTINS, box, Bidder(box, RobotState("R1", "R1", 1, {}, 0, 0, 1, 1)))
    robot._job = Future()
    robot._job.set_result("evolved")  # done, and not yet taken by the tree's EvolveBehaviors
    assert robot.wake_at() == bus.now() + EVOLVING_POLL
    robot.evolved = robot._job.result()
    assert math.isinf(robot.wake_at())


@pytest.fixture(scope="module")
def scenario():
    return read_scenario(ROOT / "scenarios" / "disaster_rescue.xml", tasks=12)


def test_the_handshake_over_zmq_allocates_as_the_simulated_bus(scenario, keyring):
    allocation, robots, _ = handshake_over_zmq(scenario, keyring)
    expected = auction_scenario(scenario, COMMAND, BUILTINS).allocation
    assert allocation.plan() == expected.plan()
    assert {r.mailbox.robot: tuple(t.id for t in r.tasks) for r in robots} == expected.plan()


def test_twenty_percent_loss_and_duplication_leave_the_allocation_as_it_was(scenario, keyring):
    lossy = lambda k: Faults(drop=0.2, duplicate=0.2, seed=k)
    allocation, robots, buses = handshake_over_zmq(scenario, keyring, lossy)
    assert allocation.plan() == auction_scenario(scenario, COMMAND, BUILTINS).allocation.plan()
    stats = [b.stats() for b in buses]
    assert sum(s.dropped for s in stats) > 0 and sum(s.duplicated for s in stats) > 0
    assert sum(s.rejected.get("duplicate", 0) for s in stats) > 0  # the doubles arrived and were refused


def wait_until(condition, timeout: float = 60.0, what: str = "it") -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"{what} never happened"
        time.sleep(0.02)


def test_a_malformed_packet_is_counted_never_raised(keyring):
    addresses = free_addresses(["A", "B"])
    with net_bus("A", addresses, keyring) as a, net_bus("B", addresses, keyring) as b:
        a._push("B", b"packet", b"{not json")
        a._push("B", b"beat", b'{"v": 2}')
        a._push("B", b"noise", b"x")
        box = b.mailbox("B")
        wait_until(lambda: sum(box.rejected.values()) >= 1 and b.stats().rejected.get("malformed", 0) >= 3,
                   what="the bad packets' arrival")
        assert box.rejected["malformed"] == 1


def beat(**fields):
    return {"at": time.time(), "phase": "mission", "held": [], "done": [], "late": [], "acks": {}, "dead": [],
            "auction": 1} | fields


def test_heartbeats_say_what_a_robot_holds_and_did(keyring):
    addresses = free_addresses(["A", "B", "C"])
    with net_bus("A", addresses, keyring) as a, net_bus("B", addresses, keyring) as b:
        b.beat(beat(held=["T1", "T2"], done=["T1"], late=["T2"]))
        wait_until(lambda: "B" in a.heard(), what="B's heartbeat")
        at, got = a.heard()["B"]
        assert got["done"] == ["T1"] and got["late"] == ["T2"] and got["held"] == ["T1", "T2"]
        assert at <= a.now() and set(a.heard()) == {"B"}  # C never started
def test_addresses_are_loopback_unless_told_otherwise():
    assert check_address("tcp://127.0.0.1:5601") == "tcp://127.0.0.1:5601"
    with pytest.raises(AbteError, match="not on this machine"):
        check_address("tcp://10.0.0.7:5601")
    assert check_address("tcp://10.0.0.7:5601", remote=True)
    for bad in ("udp://127.0.0.1:1", "tcp://127.0.0.1", "tcp://127.0.0.1:99999"):
        with pytest.raises(AbteError, match="bus address"):
            check_address(bad)


GOOD_BEAT = {"v": 2, "at": 1.0, "phase": "x", "held": [], "done": [], "late": [], "acks": {}, "dead": [],
             "auction": 1}


@pytest.mark.parametrize("change", [{"v": 1}, {"at": "soon"}, {"done": [1]}, {"acks": {"A": "x"}},
                                    {"auction": -1}, {"dead": [""]}, {"sender": "A"}])
def test_a_bad_heartbeat_is_refused(change):
    import json

    assert not isinstance(read_beat(json.dumps(GOOD_BEAT).encode()), str)
    assert isinstance(read_beat(json.dumps(GOOD_BEAT | change).encode()), str)


@pytest.mark.parametrize("data", [b"[]", b"{" * 100_000, b"x" * 70_000])
def test_what_is_no_heartbeat_is_refused_without_quoting_it(data):
    assert isinstance(read_beat(data), str) and len(read_beat(data)) < 100


def test_corrupted_packets_are_refused_on_receipt(keyring):
    from abte_dsl.command.protocol import AppointmentAck

    addresses = free_addresses(["A", "B"])
    with net_bus("A", addresses, keyring) as a, net_bus("B", addresses, keyring, corrupt=1.0) as b:
        a.mailbox("A").expect(AppointmentAck.kind, "A1", ["B"])
        for attempt in range(1, 21):
            b.mailbox("B").send("A", AppointmentAck("A1", "B", attempt))
        box, deadline, admitted = a.mailbox("A"), a.now() + 5.0, []
        while sum(box.rejected.values()) + len(admitted) < 20 and a.now() < deadline:
            admitted += box.take_all(AppointmentAck.kind)
            threading.Event().wait(0.02)
        assert sum(box.rejected.values()) + len(admitted) == 20  # every copy arrived and was judged
        assert box.rejected["malformed"] >= 10, box.rejected  # most changed bytes break the JSON or a field
        assert b.stats().sent == 20


# ------------------------------------------------------------------------------- nobody without a key

def attacker_sockets(context, address, server_key):
    """What a process with the project's packet code but no team key can do: a plain socket, and a CURVE
    one with a key pair of its own (the robot's public key is no secret)."""
    plain = context.socket(zmq.PUSH)
    curve = context.socket(zmq.PUSH)
    curve.curve_publickey, curve.curve_secretkey = zmq.curve_keypair()
    curve.curve_serverkey = server_key
    for sock in (plain, curve):
        sock.setsockopt(zmq.LINGER, 0)
        sock.connect(address)
    return plain, curve


def test_a_process_without_a_team_key_delivers_nothing(keyring):
    from abte_dsl.command.protocol import AppointmentAck, encode
    from abte_dsl.command.wire import envelope

    addresses = free_addresses(["A", "B"])
    with net_bus("A", addresses, keyring) as a:
        a.mailbox("A").expect(AppointmentAck.kind, "A1", ["B"])
        context = zmq.Context()
        socks = attacker_sockets(context, addresses["A"], keyring(addresses)["A"].public)
        forged = encode(AppointmentAck("A1", "B"))
        for seq in range(1, 51):
            for sock in socks:
                sock.send_multipart([b"packet", envelope(EPOCH, seq), forged])
                sock.send_multipart([b"beat", envelope(EPOCH, seq), json.dumps(GOOD_BEAT).encode()])
        wait_until(lambda: a.refused_connections >= 2, what="both refusals")
        time.sleep(0.3)
        for sock in socks:
            sock.close()
        context.term()
        box = a.mailbox("A")
        assert box.arrivals == 0 and not box.rejected and a.heard() == {}
        assert a.stats().delivered == 0 and a.stats().rejected == {}  # nothing got as far as the screen


def test_a_packet_naming_another_robot_as_its_sender_is_forged(keyring):
    from abte_dsl.command.protocol import AppointmentAck, encode

    addresses = free_addresses(["A", "B", "C"])
    with net_bus("A", addresses, keyring) as a, net_bus("B", addresses, keyring) as b:
        a.mailbox("A").expect(AppointmentAck.kind, "A1", ["B", "C"])
        b._push("A", b"packet", encode(AppointmentAck("A1", "C")))  # B's key, C's name
        b._push("A", b"packet", encode(AppointmentAck("A1", "B")))
        box = a.mailbox("A")
        wait_until(lambda: box.arrivals == 1 and box.rejected["forged"] == 1, what="the verdicts")
        assert [p.sender for p in box.take_all(AppointmentAck.kind)] == ["B"]


def test_a_message_sent_again_or_from_another_mission_is_replayed(keyring):
    from abte_dsl.command.protocol import AppointmentAck, encode

    addresses = free_addresses(["A", "B"])
    with net_bus("A", addresses, keyring) as a:
        a.mailbox("A").expect(AppointmentAck.kind, "A1", ["B"])
        with net_bus("B", addresses, keyring, epoch=new_epoch()) as old:  # the same key, another mission
            old._push("A", b"packet", encode(AppointmentAck("A1", "B")))
            wait_until(lambda: a.stats().rejected.get("replayed") == 1, what="the old mission's refusal")
        with net_bus("B", addresses, keyring) as b:
            sent = []
            socket = b._peers["A"]
            send = socket.send_multipart
            b._peers["A"] = type("Tap", (), {"send_multipart": lambda self, frames, flags=0: (sent.append(frames),
                                                                                              send(frames, flags))})()
            b._push("A", b"packet", encode(AppointmentAck("A1", "B")))
            wait_until(lambda: a.mailbox("A").arrivals == 1, what="the first copy")
            socket.send_multipart(sent[0])  # the same three frames again
            wait_until(lambda: a.stats().rejected.get("replayed") == 2, what="the replay's refusal")
            b._peers["A"] = socket
        assert a.mailbox("A").arrivals == 1


def test_a_flooding_robot_is_held_to_its_rate_and_the_others_are_still_heard(keyring):
    from abte_dsl.command.wire import Limits

    addresses = free_addresses(["A", "B", "C"])
    limits = Limits(rate=10, burst=50)  # 2000 beats take 95 s to earn a thousand: a refusal for most
    with net_bus("A", addresses, keyring, limits=limits) as a, net_bus("B", addresses, keyring) as b, \
            net_bus("C", addresses, keyring) as c:
        for _ in range(2000):
            b.beat(beat())
        c.beat(beat(done=["T9"]))
        wait_until(lambda: "C" in a.heard(), what="C's heartbeat")
        wait_until(lambda: a.stats().rejected.get("flood", 0) > 1000, what="the flood's refusal")
        assert a.heard()["C"][1]["done"] == ["T9"]


def test_huge_malformed_packets_cost_the_log_one_line(keyring, tmp_path):
    import logging

    addresses = free_addresses(["A", "B"])
    handler = logging.FileHandler(tmp_path / "A.log")
    root = logging.getLogger("abte_dsl")
    root.addHandler(handler)
    level, root.level = root.level, logging.INFO
    try:
        with net_bus("A", addresses, keyring) as a, net_bus("B", addresses, keyring) as b:
            huge = 7 * 1024 * 1024
            b._push("A", b"packet", b"x" * huge)
            for _ in range(3):
                b._push("A", b"packet", json.dumps({"v": 2, "kind": "AppointmentAck", "auction": "A1",
                                                    "sender": "B" * huge, "attempt": 1}).encode())
            b._push("A", b"beat", b"y" * huge)
            wait_until(lambda: sum(a.stats().rejected.values()) == 5, timeout=30, what="five refusals")
    finally:
        root.removeHandler(handler)
        root.setLevel(level)
        handler.close()
    text = (tmp_path / "A.log").read_text()
    assert len(text.splitlines()) == 1 and len(text) < 300, text  # once per peer per interval, never the content
    assert text.startswith("A rejected packet: malformed: not JSON") and f"({huge} bytes, from B)" in text
