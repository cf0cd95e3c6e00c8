"""BehaviorTree.CPP's own tutorials, t01 to t14 (``examples/`` of BT.CPP 4.8.2): their XML as BT.CPP ships
it (``data/tutorials``), their C++ nodes and ``main()`` written in Python, run on the real BT.CPP
(``behaviortreepy``) and on ``abte_dsl.behaviortree``: both print the same, and what the tutorial says
it prints.

Python callbacks have no ports in ``behaviortreepy``; :mod:`ported` keeps them on the Python side. What
the bindings do not offer is done another way, the same on both sides: scripting enums (t09) are set on
the root blackboard as the doubles BT.CPP's scripts make of them; the ``TreeObserver`` (t10) counts the
``.btlog``'s transitions as it counts them; nodes that wait (t04, t05, t06, t11) wait on a clock that
the tutorial's loop moves, so the run does not depend on the machine's load.
"""

from __future__ import annotations

import importlib
import json
import re
import struct
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
from conftest import free_ports, groot2_client
from lxml import etree
from ported import BidirectionalPort, InputPort, OutputPort, Ported, Registry

from abte_dsl.runtime.btlog import read_btlog

API = ["behaviortreepy", "abte_dsl.behaviortree"]
XML = Path(__file__).parent / "data" / "tutorials"


def xml(name: str) -> str:
    return (XML / f"{name}.xml").read_text()


class Clock:
    """Milliseconds, moved by the tutorial's loop and the nodes' sleeps."""

    def __init__(self):
        self.now = 0

    def sleep(self, ms: int) -> None:
        self.now += ms


# ---------------------------------------------------------------------------------------------- sample nodes

class Printing(Ported):
    """A node that prints (into ``out``)."""

    def __init__(self, name, attrs, registry, out):
        super().__init__(name, attrs, registry)
        self.out = out


class SaySomething(Printing):
    ports = {"message": InputPort()}

    def tick(self):
        message = self.get_input("message")
        if message is None:
            raise RuntimeError("missing required input [message]")
        self.out.append(f"Robot says: {message}")
        return "SUCCESS"


@dataclass
class Pose2D:
    x: float
    y: float
    theta: float


def pose(text: str) -> Pose2D:
    parts = text.split(";")
    if len(parts) != 3:
        raise RuntimeError("invalid input)")
    return Pose2D(*map(float, parts))


class MoveBase(Printing):
    """``MoveBaseAction``: done 220 ms after it starts; each ``onRunning`` takes 10 ms."""

    ports = {"goal": InputPort(convert=pose)}
    stateful = True

    def __init__(self, name, attrs, registry, out, clock):
        super().__init__(name, attrs, registry, out)
        self.clock = clock

    def on_start(self):
        goal = self.get_input("goal")
        if goal is None:
            raise RuntimeError("missing required input [goal]")
        self.out.append(f"[ MoveBase: SEND REQUEST ]. goal: x={goal.x:.1f} y={goal.y:.1f} theta={goal.theta:.1f}")
        self.done = self.clock.now + 220
        return "RUNNING"

    def on_running(self):
        self.clock.sleep(10)
        if self.clock.now >= self.done:
            self.out.append("[ MoveBase: FINISHED ]")
            return "SUCCESS"
        return "RUNNING"

    def on_halted(self):
        self.out.append("[ MoveBase: ABORTED ]")


class CrossDoor:
    """``crossdoor_nodes``: a locked door, picked at the fifth attempt; each action's time on the clock."""

    def __init__(self, out, clock):
        self.out, self.clock = out, clock
        self.reset()

    def reset(self):
        self.door_open, self.door_locked, self.pick_attempts = False, True, 0

    def register(self, bt, factory):
        def node(name, fn, ms):
            def call(_node):
                self.clock.sleep(ms)
                result = fn()
                self.out.append(f"{name}: {result}")
                return getattr(bt.NodeStatus, result)
            return call

        def status(ok):
            return "SUCCESS" if ok else "FAILURE"

        factory.register_simple_condition("IsDoorClosed", node("IsDoorClosed", lambda: status(not self.door_open), 200))
        factory.register_simple_action("PassThroughDoor", node("PassThroughDoor", lambda: status(self.door_open), 500))
        factory.register_simple_action("OpenDoor", node("OpenDoor", self.open_door, 500))
        factory.register_simple_action("PickLock", node("PickLock", self.pick_lock, 500))
        factory.register_simple_condition("SmashDoor", node("SmashDoor", self.smash_door, 0))

    def open_door(self):
        if self.door_locked:
            return "FAILURE"
        self.door_open = True
        return "SUCCESS"

    def pick_lock(self):
        self.pick_attempts += 1
        if self.pick_attempts - 1 > 3:
            self.door_locked, self.door_open = False, True
        return "SUCCESS" if self.door_open else "FAILURE"

    def smash_door(self):
        self.door_locked, self.door_open = False, True
        return "SUCCESS"


# ---------------------------------------------------------------------------------------------- the tutorials

def t01(bt, out):
    factory = bt.BehaviorTreeFactory()
    factory.register_simple_condition("CheckBattery", lambda node: out.append("[ Battery: OK ]") or bt.NodeStatus.SUCCESS)
    factory.register_simple_action("OpenGripper", lambda node: out.append("GripperInterface::open")
                                   or bt.NodeStatus.SUCCESS)
    factory.register_simple_action("CloseGripper", lambda node: out.append("GripperInterface::close")
                                   or bt.NodeStatus.SUCCESS)
    factory.register_simple_action("ApproachObject", lambda node: out.append(f"ApproachObject: {node.name()}")
                                   or bt.NodeStatus.SUCCESS)
    tree = factory.create_tree_from_text(xml("t01"))
    tree.tick_while_running()


class ThinkWhatToSay(Ported):
    ports = {"text": OutputPort()}

    def tick(self):
        self.set_output("text", "The answer is 42")
        return "SUCCESS"


def t02(bt, out):
    factory, nodes = bt.BehaviorTreeFactory(), Registry(bt)
    nodes.register(factory, "SaySomething", SaySomething, out)
    nodes.register(factory, "ThinkWhatToSay", ThinkWhatToSay)
    nodes.register(factory, "SaySomething2", SaySomething, out)  # registerSimpleAction with a port
    tree = factory.create_tree_from_text(nodes.prepare(xml("t02")))
    tree.tick_while_running()


@dataclass
class Position2D:
    x: float
    y: float


def position(out):
    def convert(text: str) -> Position2D:
        out.append(f'Converting string: "{text}"')
        parts = text.split(";")
        if len(parts) != 2:
            raise RuntimeError("invalid input)")
        return Position2D(float(parts[0]), float(parts[1]))
    return convert


class CalculateGoal(Ported):
    ports = {"goal": OutputPort()}

    def tick(self):
        self.set_output("goal", Position2D(1.1, 2.3))
        return "SUCCESS"


class PrintTarget(Printing):
    ports = {"target": InputPort()}

    def __init__(self, name, attrs, registry, out):
        super().__init__(name, attrs, registry, out)
        self.ports = {"target": InputPort(convert=position(out))}

    def tick(self):
        goal = self.get_input("target")
        if goal is None:
            raise RuntimeError("error reading port [target]")
        self.out.append(f"Target positions: [ {goal.x:.1f}, {goal.y:.1f} ]")
        return "SUCCESS"


def t03(bt, out):
    factory, nodes = bt.BehaviorTreeFactory(), Registry(bt)
    nodes.register(factory, "CalculateGoal", CalculateGoal)
    nodes.register(factory, "PrintTarget", PrintTarget, out)
    tree = factory.create_tree_from_text(nodes.prepare(xml("t03")))
    nodes.declare(tree, xml("t03"))
    tree.tick_while_running()


def t04(bt, out):
    clock, nodes, factory = Clock(), Registry(bt), bt.BehaviorTreeFactory()
    factory.register_simple_condition("BatteryOK", lambda node: out.append("[ Battery: OK ]") or bt.NodeStatus.SUCCESS)
    nodes.register(factory, "MoveBase", MoveBase, out, clock)
    nodes.register(factory, "SaySomething", SaySomething, out)
    for name in ("t04_sequence", "t04_reactive"):
        out.append("------------ BUILDING A NEW TREE ------------")
        tree = factory.create_tree_from_text(nodes.prepare(xml(name)))
        status = bt.NodeStatus.IDLE
        while status != bt.NodeStatus.SUCCESS:
            out.append("--- ticking")
            status = tree.tick_once()
            out.append(f"--- status: {status.name}")
            if status == bt.NodeStatus.RUNNING:
                clock.sleep(100)


def t05(bt, out):
    factory = bt.BehaviorTreeFactory()
    CrossDoor(out, Clock()).register(bt, factory)
    factory.register_behavior_tree_from_text(xml("t05"))
    tree = factory.create_tree("MainTree")
    out.append(f"root: {tree.root_node().name()} {tree.root_node().full_path()}")
    out.append(str(tree.tick_while_running()))


def t06(bt, out):
    clock, nodes, factory = Clock(), Registry(bt), bt.BehaviorTreeFactory()
    nodes.register(factory, "SaySomething", SaySomething, out)
    nodes.register(factory, "MoveBase", MoveBase, out, clock)
    factory.register_behavior_tree_from_text(nodes.prepare(xml("t06")))
    tree = factory.create_tree("MainTree")
    nodes.declare(tree, xml("t06"), "MainTree")
    out.append(str(tree.tick_while_running(0)))
    board = tree.root_blackboard()
    out += [f"{key}: {board.get_string(key)}" for key in sorted(board.get_keys())]


def t07(bt, out):
    factory, nodes = bt.BehaviorTreeFactory(), Registry(bt)
    nodes.register(factory, "SaySomething", SaySomething, out)
    for name in ("t07_subA", "t07_subB", "t07_main"):
        factory.register_behavior_tree_from_text(nodes.prepare(xml(name)))
    out.append("Registered BehaviorTrees:")
    out += [f" - {name}" for name in factory.registered_behavior_trees()]
    out.append("----- MainTree tick ----")
    main_tree = factory.create_tree("MainTree")
    main_tree.tick_while_running()
    out.append("----- SubA tick ----")
    sub_a = factory.create_tree("SubA")
    sub_a.tick_while_running()


class ActionA(Printing):
    def __init__(self, name, attrs, registry, out, arg_int, arg_str, nc):
        super().__init__(name, attrs, registry, out)
        self.arg_int, self.arg_str, self.nc = arg_int, arg_str, nc

    def tick(self):
        self.out.append(f"{self.name()}: {self.arg_int} / {self.arg_str} / {self.nc['value']}")
        return "SUCCESS"


class ActionB(Ported):
    out: list = []

    def initialize(self, arg_int, arg_str):
        self.arg_int, self.arg_str = arg_int, arg_str

    def tick(self):
        self.out.append(f"{self.name()}: {self.arg_int} / {self.arg_str}")
        return "SUCCESS"


def t08(bt, out):
    factory, nodes = bt.BehaviorTreeFactory(), Registry(bt)
    nodes.register(factory, "Action_A", ActionA, out, 42, "hello world", {"value": 88})
    nodes.register(factory, "Action_B", ActionB)
    tree = factory.create_tree_from_text(nodes.prepare(xml("t08")))
    for node in nodes.of_type(ActionB):  # tree.applyVisitor
        node.out = out
        node.initialize(69, "interesting_value")
    tree.tick_while_running()


def t09(bt, out):
    factory, nodes = bt.BehaviorTreeFactory(), Registry(bt)
    nodes.register(factory, "SaySomething", SaySomething, out)
    board = bt.Blackboard.create()
    for name, value in {"RED": 1, "BLUE": 2, "GREEN": 3, "THE_ANSWER": 42}.items():  # registerScriptingEnum(s)
        board.set_double(name, value)
    tree = factory.create_tree_from_text(nodes.prepare(xml("t09")), board)
    tree.tick_while_running()


def observe(bt, tree, factory, run, path) -> list[str]:
    """``TreeObserver``'s statistics, from the ``.btlog`` of ``run()``: per uid (in order), the node's path and
    its transitions (to any status but IDLE), successes and failures."""
    logger = bt.FileLogger(tree, str(path))
    run()
    time.sleep(0.03)
    logger.flush()
    del logger
    replay = read_btlog(path.read_bytes())
    counts: dict[int, list[int]] = {}
    for t in replay.transitions:
        if t.status:
            stats = counts.setdefault(t.uid, [0, 0, 0])
            stats[0] += 1
            stats[1] += t.status == 2
            stats[2] += t.status == 3
    paths = full_paths(replay.xml)
    return [f"[{paths[uid]}] \tT/S/F:  {'/'.join(map(str, counts.get(uid, [0, 0, 0])))}" for uid in sorted(paths)]


def full_paths(text: str) -> dict[int, str]:
    """Each node's ``fullPath()``, from the tree XML BT.CPP writes (its names, uids and SubTrees' paths)."""
    paths = {}
    for tree in etree.fromstring(text).iter("BehaviorTree"):
        prefix = tree.get("_fullpath") + "/" if tree.get("_fullpath") else ""
        for elem in tree.iter():
            if elem is tree or not isinstance(elem.tag, str):
                continue
            uid = int(elem.get("_uid"))
            if elem.tag == "SubTree":
                paths[uid] = elem.get("_fullpath")
            else:
                name = elem.get("name")
                paths[uid] = prefix + name + (f"::{uid}" if name == elem.tag else "")
    return paths


def t10(bt, out, tmp_path):
    factory = bt.BehaviorTreeFactory()
    factory.register_behavior_tree_from_text(xml("t10"))
    tree = factory.create_tree("MainTree")
    out.append("----------------")
    out += observe(bt, tree, factory, tree.tick_while_running, tmp_path / f"{bt.__name__}.btlog")


class UpdatePosition(Ported):
    ports = {"pos": OutputPort()}

    def __init__(self, name, attrs, registry):
        super().__init__(name, attrs, registry)
        self.pos = Position2D(0.0, 0.0)

    def tick(self):
        self.pos = Position2D(self.pos.x + 0.2, self.pos.y + 0.1)
        self.set_output("pos", self.pos)
        return "SUCCESS"


def t11(bt, out, tmp_path):
    factory, nodes, clock = bt.BehaviorTreeFactory(), Registry(bt), Clock()
    cross_door = CrossDoor(out, clock)
    cross_door.register(bt, factory)
    nodes.register(factory, "UpdatePosition", UpdatePosition)
    factory.register_behavior_tree_from_text(nodes.prepare(xml("t11")))
    tree = factory.create_tree("MainTree")
    port = free_ports(2)
    publisher = bt.Groot2Publisher(tree, port)
    with groot2_client(port) as (ask, _):
        sent = ask("T")[1].decode()
        for _ in range(2):  # the tutorial's loop, twice
            out.append("Start")
            cross_door.reset()
            out.extend(observe(bt, tree, factory, tree.tick_while_running, tmp_path / f"{bt.__name__}.btlog"))
            head, statuses = ask("S")
            out.append(" ".join(f"{uid}:{s}" for uid, s in struct.iter_unpack("<HB", statuses)))
        blackboards = ask("B", b"MainTree;DoorClosed::7")[1]
    del publisher
    out.append(re.sub(r'name="UpdatePosition#\d+"', 'name="UpdatePosition#"', sent.split("<TreeNodesModel>")[0]))
    out.append(blackboards.hex())


@dataclass(frozen=True)
class Point2D:
    x: int
    y: int

    def __str__(self) -> str:
        return f"{self.x},{self.y}"


def point(text: str) -> Point2D:
    if text.startswith("json:"):
        found = json.loads(text[5:])
        return Point2D(found["x"], found["y"])
    parts = text.split(",")
    if len(parts) != 2:
        raise RuntimeError("invalid input)")
    return Point2D(int(parts[0]), int(parts[1]))


class NodeWithDefaultPoints(Ported):
    ports = {"input": InputPort(convert=point), "pointA": InputPort(Point2D(1, 2), point),
             "pointB": InputPort("{point}", point), "pointC": InputPort("5,6", point),
             "pointD": InputPort("{=}", point), "pointE": InputPort('json:{"x":9,"y":10}', point)}

    def tick(self):
        expected = {"pointA": Point2D(1, 2), "pointB": Point2D(3, 4), "pointC": Point2D(5, 6), "pointD": Point2D(7, 8),
                    "pointE": Point2D(9, 10), "input": Point2D(-1, -2)}
        for name, value in expected.items():
            if self.get_input(name) != value:
                raise RuntimeError(f"failed {name}")
        return "SUCCESS"


def t12(bt, out):
    factory, nodes = bt.BehaviorTreeFactory(), Registry(bt)
    nodes.register(factory, "NodeWithDefaultPoints", NodeWithDefaultPoints)
    tree = factory.create_tree_from_text(nodes.prepare(xml("t12")))
    for key, value in (("point", Point2D(3, 4)), ("pointD", Point2D(7, 8))):  # blackboard->set<Point2D>
        tree.root_blackboard().set_string(key, str(value))
        nodes.objects[key] = (str(value), value)
    out.append(f"Result: {tree.tick_once().name}")


class PushIntoVector(Printing):
    ports = {"vector": BidirectionalPort(), "value": InputPort(convert=int)}

    def tick(self):
        number = self.get_input("value")
        vector, assign = self.locked("vector")
        if vector is None:
            assign([number])
            self.out.append(f"We created a new vector, containing value [{number}]")
        else:
            vector.append(number)
            self.out.append(f"Value [{number}] pushed into the vector. New size: {len(vector)}")
        return "SUCCESS"


def t13(bt, out):
    factory, nodes = bt.BehaviorTreeFactory(), Registry(bt)
    nodes.register(factory, "PushIntoVector", PushIntoVector, out)
    tree = factory.create_tree_from_text(nodes.prepare(xml("t13")))
    tree.tick_while_running()


def t14(bt, out, capfd):
    factory = bt.BehaviorTreeFactory()
    factory.register_behavior_tree_from_text(xml("t14_subtree"))
    factory.register_behavior_tree_from_text(xml("t14_maintree"))
    tree = factory.create_tree("MainTree")
    logger = bt.StdCoutLogger(tree)
    out.append(str(tree.tick_while_running()))
    logger.flush()
    out += [line.split("]: ", 1)[1] for line in capfd.readouterr().out.splitlines()]
    board = tree.root_blackboard()
    out += [f"{key}: {board.get_string(key)}" for key in sorted(board.get_keys())]


# ---------------------------------------------------------------------------------------------- running them

EXPECTED = {  # what the tutorials' sources say they print
    "t01": ["[ Battery: OK ]", "GripperInterface::open", "ApproachObject: approach_object", "GripperInterface::close"],
    "t02": ["Robot says: hello", "Robot says: this works too", "Robot says: The answer is 42"],
    "t03": ["Target positions: [ 1.1, 2.3 ]", 'Converting string: "-1;3"', "Target positions: [ -1.0, 3.0 ]"],
    "t07": ["Registered BehaviorTrees:", " - MainTree", " - SubA", " - SubB", "----- MainTree tick ----",
            "Robot says: starting MainTree", "Robot says: Executing SubA", "Robot says: Executing SubB",
            "----- SubA tick ----", "Robot says: Executing SubA"],
    "t08": ["Action_A: 42 / hello world / 88", "Action_B: 69 / interesting_value"],
    "t09": ["Robot says: 42.000000", "Robot says: 3.140000", "Robot says: hello world", "Robot says: 1.000000"],
    "t12": ["Result: SUCCESS"],
    "t13": ["We created a new vector, containing value [3]", "Value [5] pushed into the vector. New size: 2",
            "Value [7] pushed into the vector. New size: 3"],
}
TUTORIALS = {name: fn for name, fn in globals().items() if re.fullmatch(r"t\d\d", name)}


def run(name: str, api: str, request) -> list[str]:
    bt, out = importlib.import_module(api), []
    fn = TUTORIALS[name]
    extra = [request.getfixturevalue(arg) for arg in fn.__code__.co_varnames[2:fn.__code__.co_argcount]]
    fn(bt, out, *extra)
    return out


@pytest.mark.parametrize("name", sorted(TUTORIALS))
def test_each_tutorial_prints_on_our_runtime_what_it_prints_on_btcpp(name, request):
    ours, theirs = (run(name, api, request) for api in reversed(API))
    assert ours == theirs
    assert theirs[:len(EXPECTED.get(name, []))] == EXPECTED.get(name, [])


def test_the_tutorials_are_all_here():
    assert sorted(TUTORIALS) == [f"t{k:02d}" for k in range(1, 15)]
    assert sorted(p.stem[:3] for p in XML.glob("t*.xml")) == sorted(
        ["t01", "t02", "t03", "t04", "t04", "t05", "t06", "t07", "t07", "t07", "t08", "t09", "t10", "t11", "t12", "t13",
         "t14", "t14"])
