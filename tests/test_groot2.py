"""Our Groot2 publisher against BT.CPP's: the same tree in both runtimes, the same requests, the same
replies (byte for byte where the protocol fixes the bytes: headers, statuses, blackboards, hooks, errors)."""

from __future__ import annotations

import json
import struct
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

zmq = pytest.importorskip("zmq")
bt = pytest.importorskip("behaviortreepy")

from lxml import etree  # noqa: E402

from abte_dsl import runtime  # noqa: E402
from abte_dsl.bt.nodes import BUILTINS, NodeModel, Palette  # noqa: E402
from abte_dsl.bt.xml import parse_tree  # noqa: E402
from abte_dsl.runtime import Status, StatefulLeaf, btcpp, groot2  # noqa: E402
from abte_dsl.runtime.btlog import manifest_elements  # noqa: E402
from abte_dsl.runtime.observe import Watch  # noqa: E402
from conftest import free_ports  # noqa: E402
from ports import LOOPBACK, listening  # noqa: E402  (tests/ports.py)

TREE = """<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence name="top">
      <Script code="a:=1; b:=2.5; c:='hi'; n:=0; big:=70000; neg:=-200"/>
      <Parallel success_count="2" failure_count="2">
        <Repeat num_cycles="2"><ScriptCondition code="a==1"/></Repeat>
        <SubTree ID="Sub" name="inner" x="{a}"/>
        <Fallback><AlwaysFailure/><Script code="n:=n+1"/></Fallback>
      </Parallel>
      <Step/>
      <SubTree ID="Sub" _autoremap="true"/>
      <Inverter><AlwaysFailure/></Inverter>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Sub">
    <ReactiveSequence><ScriptCondition code="true"/><SubTree ID="Leaf"/><Step name="again"/></ReactiveSequence>
  </BehaviorTree>
  <BehaviorTree ID="Leaf"><Sequence><Script code="g:=7; h:='x'"/><AlwaysSuccess/></Sequence></BehaviorTree>
  <TreeNodesModel><Action ID="Step"/></TreeNodesModel>
</root>"""
PALETTE = BUILTINS | Palette([NodeModel("Step", "Action")])
BOARDS = b"Main;inner;inner/Leaf::9;Sub::18;Sub::18/Leaf::21;nobody"


def step() -> StatefulLeaf:
    """A leaf RUNNING for one tick, then SUCCESS."""
    return StatefulLeaf(lambda: Status.RUNNING, lambda: Status.SUCCESS)


class Pair:
    """The tree loaded in both runtimes, each behind its publisher."""

    def __init__(self, text: str = TREE):
        doc = parse_tree(text, PALETTE)
        self.ours = runtime.load(doc, {"Step": step()}, PALETTE, watched=True)
        self.watch = Watch(self.ours)
        self.models = manifest_elements(PALETTE.custom())
        self.theirs = btcpp.load(doc, {"Step": step()}, PALETTE)
        self.our_port, self.their_port = free_ports(2), free_ports(2)
        self.publisher = groot2.Publisher(self.watch, self.our_port, self.models)
        self.btcpp = bt.Groot2Publisher(self.theirs.tree, self.their_port)
        self.context = zmq.Context()

    def ask(self, port: int, kind: str, *body: bytes, unique: int = 7) -> list[bytes]:
        sock = self.context.socket(zmq.REQ)
        sock.setsockopt(zmq.RCVTIMEO, 30000)
        sock.setsockopt(zmq.LINGER, 0)
        try:
            sock.connect(f"tcp://127.0.0.1:{port}")
            sock.send_multipart([struct.pack("<BBI", 2, ord(kind), unique) if len(kind) == 1 else kind.encode(),
                                 *body])
            return sock.recv_multipart()
        finally:
            sock.close()

    def both(self, kind: str, *body: bytes) -> tuple[list[bytes], list[bytes]]:
        return self.ask(self.our_port, kind, *body), self.ask(self.their_port, kind, *body)

    def tick(self) -> None:
        assert self.ours.tick_once() == self.theirs.tick_once()

    def close(self) -> None:
        self.publisher.close()
        del self.btcpp
        self.context.term()


@pytest.fixture()
def pair():
    made = Pair()
    yield made
    made.close()


def same_reply(ours: list[bytes], theirs: list[bytes]) -> bool:
    """Equal frames, header and tree id included (BT.CPP's generator is never seeded: one id for every
    tree, which ours sends too)."""
    return ours == theirs


def test_status_and_blackboards_match_btcpp_byte_for_byte_tick_after_tick(pair):
    for _ in range(4):
        ours, theirs = pair.both("S")
        assert ours[0][:6] == theirs[0][:6] == struct.pack("<BBI", 2, ord("S"), 7)
        assert ours[1] == theirs[1]
        assert pair.both("B", BOARDS)[0][1] == pair.both("B", BOARDS)[1][1]
        pair.tick()
    assert {v for _, v in struct.iter_unpack("<HB", pair.both("S")[0][1])} >= {1, 2, 11, 12, 13}  # seen moving
    boards = __import__("msgpack").unpackb(pair.both("B", BOARDS)[0][1])
    assert boards == {"Main": {"a": 1, "b": 2.5, "big": 70000, "c": "hi", "n": 1, "neg": -200.0}, "inner": None,
                      "inner/Leaf::9": {"g": 7, "h": "x"}, "Sub::18": None, "Sub::18/Leaf::21": {"g": 7, "h": "x"}}


def test_the_full_tree_is_btcpp_s_under_the_tree_s_own_ids(pair):
    ours, theirs = (etree.fromstring(reply[1]) for reply in pair.both("T"))
    shape = lambda e: (e.tag, dict(e.attrib), [shape(c) for c in e])
    assert [shape(t) for t in ours.iter("BehaviorTree")] == [shape(t) for t in theirs.iter("BehaviorTree")]
    used = {e.tag for t in ours.iter("BehaviorTree") for e in t.iter()} - {"BehaviorTree", "SubTree"}
    models = lambda root: {m.get("ID"): (m.tag, sorted((p.tag, p.get("name")) for p in m))
                           for m in root.find("TreeNodesModel")}
    assert {i: models(ours)[i] for i in used} == {i: models(theirs)[i] for i in used}


def test_the_tree_id_is_btcpp_s(pair):
    ours, theirs = pair.both("T")
    assert ours[0] == theirs[0] and ours[0][6:] == groot2.TREE_UUID


BAD = [("abc", ()), ("Q", ()), ("B", ()), ("I", ()), ("R", ()), ("U", ()), ("r", ()),
       ("R", (b'{"uid": 99, "position": 0}',)), ("U", (b'{"uid": 3, "position": 0, "desired_status": "SUCCESS", '
                                                     b'"remove_when_done": true}',)),
       ("R", (b'{"uid": 3, "position": 1}',))]


@pytest.mark.parametrize("kind, body", BAD, ids=[f"{k}-{len(b)}" for k, b in BAD])
def test_a_bad_request_gets_btcpp_s_error(pair, kind, body):
    ours, theirs = pair.both(kind, *body)
    assert ours[0] == b"error" and ours == theirs


def test_replace_hooks_and_their_dump_match_btcpp(pair):
    hooks = [{"uid": 3, "position": 0, "enabled": True, "mode": 1, "once": False, "desired_status": "FAILURE"}]
    ours, theirs = pair.both("I", json.dumps(hooks).encode())
    assert same_reply(ours, theirs) and len(ours) == 1
    ours, theirs = pair.both("D")
    assert same_reply(ours, theirs)
    assert json.loads(ours[1]) == [{"desired_status": "FAILURE", "enabled": True, "mode": 1, "once": False,
                                    "position": 0, "uid": 3}]
    for _ in range(3):
        pair.tick()
        assert pair.both("S")[0][1] == pair.both("S")[1][1]
    assert same_reply(*pair.both("R", b'{"uid": 3, "position": 0}'))
    assert same_reply(*pair.both("D"))


BTCPP_TICKER = """
import sys
sys.path.insert(0, sys.argv[1])
from test_groot2 import PALETTE, TREE, step
import behaviortreepy as bt
from abte_dsl.bt.xml import parse_tree
from abte_dsl.runtime import btcpp
tree = btcpp.load(parse_tree(TREE, PALETTE), {"Step": step()}, PALETTE)
publisher = bt.Groot2Publisher(tree.tree, int(sys.argv[2]))
print("ready", flush=True)
for line in sys.stdin:
    print(tree.tick_once().name, flush=True)
"""


def test_a_breakpoint_holds_the_tick_until_groot2_unlocks_it(pair, root):
    """In both: the node's tick waits, Groot2 hears of it on port + 1, and the unlock's status is taken.
    BT.CPP's runs in a process of its own, since its blocked tick holds the interpreter's lock."""
    import subprocess
    import sys

    port = free_ports(2)
    theirs = subprocess.Popen([sys.executable, "-c", BTCPP_TICKER, str(root / "tests"), str(port)],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert theirs.stdout.readline().strip() == "ready"
        pair.their_port = port
        heard = []
        for port_ in (pair.our_port, pair.their_port):
            sub = pair.context.socket(zmq.SUB)
            sub.setsockopt(zmq.SUBSCRIBE, b"")
            sub.setsockopt(zmq.RCVTIMEO, 30000)
            sub.connect(f"tcp://127.0.0.1:{port_ + 1}")
            heard.append(sub)
        time.sleep(1.0)  # the subscriptions reach the publishers (a SUB socket cannot tell when they have)
        hook = {"uid": 2, "position": 0, "enabled": True, "mode": 0, "once": True, "desired_status": "SKIPPED"}
        assert same_reply(*pair.both("I", json.dumps(hook).encode()))
        with ThreadPoolExecutor(1) as pool:
            ours = pool.submit(pair.ours.tick_once)
            theirs.stdin.write("tick\n")
            theirs.stdin.flush()
            notes = [sub.recv_multipart() for sub in heard]
            assert [n[0][:2] for n in notes] == [b"\x02N"] * 2 and [n[1] for n in notes] == [b"2", b"2"]
            assert not ours.done()
            unlock = b'{"uid": 2, "position": 0, "desired_status": "FAILURE", "remove_when_done": true}'
            assert same_reply(*pair.both("U", unlock))
            assert ours.result(60).name == theirs.stdout.readline().strip() == "FAILURE"
        for sub in heard:
            sub.close()
        assert pair.both("S")[0][1] == pair.both("S")[1][1]
        assert same_reply(*pair.both("D"))  # once: gone
    finally:
        theirs.kill()
        theirs.wait()


def test_recording_gives_each_node_s_transitions(pair):
    ours, theirs = pair.both("r", b"start")
    assert len(ours) == len(theirs) == 2 and abs(int(ours[1]) - int(theirs[1])) < 5e6
    for _ in range(2):
        pair.tick()
    final = {}
    for reply in pair.both("t"):
        records = [(int.from_bytes(reply[1][i:i + 6], "little"), *struct.unpack("<HB", reply[1][i + 6:i + 9]))
                   for i in range(0, len(reply[1]), 9)]
        assert records and all(a <= b for (a, _, _), (b, _, _) in zip(records, records[1:]))
        last = {}
        for _, uid, status in records:
            last[uid] = status
        final[len(final)] = last
    assert final[0] == final[1]  # the status each node was left in; BT.CPP also notes controls' RUNNING
    assert same_reply(*pair.both("r", b"stop"))


def test_our_publisher_listens_on_loopback_unless_told_otherwise(pair):
    assert listening(pair.our_port) == listening(pair.our_port + 1) == {"127.0.0.1"}

    assert listening(pair.their_port) - LOOPBACK  # BT.CPP's: every interface
    port = free_ports(2)
    publisher = groot2.Publisher(pair.watch, port, pair.models, host="*")
    try:
        assert listening(port) - LOOPBACK
    finally:
        publisher.close()


def test_msgpack_is_nlohmann_s():
    cases = [(None, "c0"), (True, "c3"), (0, "00"), (127, "7f"), (128, "cc80"), (65535, "cdffff"),
             (70000, "ce00011170"), (2 ** 40, "cf0000010000000000"), (-1, "ff"), (-32, "e0"), (-33, "d0df"),
             (-200, "d1ff38"), (-40000, "d2ffff63c0"), (-2 ** 40, "d3ffffff0000000000"), (2.5, "ca40200000"),
             (0.1, "cb3fb999999999999a"), (float("inf"), "cb7ff0000000000000"), ("hi", "a26869"),
             ("x" * 40, "d928" + "78" * 40), ({"b": 1, "a": None}, "82a161c0a16201")]
    for value, hexed in cases:
        assert groot2.msgpack(value).hex() == hexed, value


def test_a_simulation_shows_each_robot_to_groot2_from_our_runtime(root, palette):
    """``--groot`` with our runtime: robot k on PORT + 2k, on loopback, the execution tree under its ID."""
    from abte_dsl.bt.xml import document, read_tree
    from abte_dsl.world.options import SimulationOptions
    from abte_dsl.world.scenario import read_scenario
    from abte_dsl.world.simulate import simulate

    tiny = read_scenario(root / "scenarios" / "tiny.xml")
    fixed = read_tree(root / "trees" / "greedy.xml", palette).main_tree
    trees = {r.id: document(fixed, "ExecutionBehaviors") for r in tiny.robots}
    port = free_ports(4)
    context = zmq.Context()

    def watch() -> tuple:
        """Once both robots' publishers listen: where they listen, and R4-1's full tree."""
        deadline = time.monotonic() + 20
        while not (listening(port) and listening(port + 2)) and time.monotonic() < deadline:
            time.sleep(0.01)
        where = listening(port) | listening(port + 1) | listening(port + 2) | listening(port + 3)
        sock = context.socket(zmq.REQ)
        sock.setsockopt(zmq.RCVTIMEO, 30000)
        sock.setsockopt(zmq.LINGER, 0)
        sock.connect(f"tcp://127.0.0.1:{port + 2}")
        sock.send(struct.pack("<BBI", 2, ord("T"), 1))
        reply = sock.recv_multipart()
        sock.close()
        return where, reply

    with ThreadPoolExecutor(1) as pool:
        looking = pool.submit(watch)
        result = simulate(tiny, trees, palette=palette, options=SimulationOptions(groot_port=port, tick_delay=0.2))
        where, reply = looking.result(120)
    context.term()
    assert result.metrics == simulate(tiny, trees, palette=palette).metrics
    assert etree.fromstring(reply[1]).find("BehaviorTree").get("ID") == "ExecutionBehaviors"
    assert where == {"127.0.0.1"}
