"""The simulation run by the real BehaviorTree.CPP: the same metrics, outcomes and leaf trace as our
runtime, the trees published to Groot2 (asked for as Groot2 asks, over ZMQ), and the CLI switches.

Only the Groot2 tests bind ports (BT.CPP's publisher binds all interfaces), each on a free one.
"""

from __future__ import annotations

import csv
import json
import random
import re
import shlex
import socket
import struct
import time
from concurrent.futures import ThreadPoolExecutor

import pytest
import zmq
from click.testing import CliRunner
from lxml import etree

from abte_dsl.bt.xml import document, node_xml, parse_fragment, parse_tree, read_tree, write_tree
from abte_dsl.cli import main
from abte_dsl.command.auction import auction
from abte_dsl.command.layer import task_specs, team_states
from abte_dsl.errors import AbteError
from abte_dsl.ge import grammar, mapping
from abte_dsl.runtime import btcpp
from abte_dsl.world.options import Runtime, SimulationOptions
from abte_dsl.world.rescue import World, leaves
from abte_dsl.world.scenario import read_scenario
from abte_dsl.world.simulate import simulate
from conftest import free_ports

BTCPP = SimulationOptions(Runtime.BTCPP)

FULLTREE, STATUS = ord("T"), ord("S")
PROTOCOL = 2


@pytest.fixture(scope="module")
def fixed(root, palette):
    return read_tree(root / "trees" / "examples" / "fixed_execution.xml", palette).main_tree


@pytest.fixture(scope="module")
def tiny(root):
    return read_scenario(root / "scenarios" / "tiny.xml")


@pytest.fixture(scope="module", params=["tiny", "disaster_rescue"])
def scenario(request, root):
    return read_scenario(root / "scenarios" / f"{request.param}.xml")


def auctioned(scenario) -> dict[str, tuple[str, ...]]:
    return auction(team_states(scenario), task_specs(scenario), scenario.auction.order).plan()


def leaf_records(trace, palette) -> tuple:
    """The records both runtimes write: the world's leaves' ticks and the robots' stops."""
    return tuple(r for r in trace if r.node == "" or palette[r.node].kind in ("Action", "Condition"))


def assert_same_run(ours, theirs, palette) -> None:
    assert theirs.metrics == ours.metrics
    assert theirs.robots == ours.robots
    assert theirs.tasks == ours.tasks
    assert theirs.trace == leaf_records(ours.trace, palette)


# ------------------------------------------------------------------------------------- same results

@pytest.mark.parametrize("claiming", [False, True], ids=["auction", "claiming"])
def test_btcpp_runs_the_fixed_tree_as_ours_does(scenario, fixed, palette, claiming):
    plan = None if claiming else auctioned(scenario)
    trees = {r.id: fixed for r in scenario.robots}
    ours = simulate(scenario, trees, plan, palette=palette)
    theirs = simulate(scenario, trees, plan, palette=palette, options=BTCPP)
    assert_same_run(ours, theirs, palette)
    assert ours.metrics.tasks_accomplished > 0 and len(theirs.trace) > len(scenario.robots)


WRAPPED = [
    "<ReactiveSequence><CheckState/>{}</ReactiveSequence>",
    "<RetryUntilSuccessful num_attempts=\"3\">{}</RetryUntilSuccessful>",
    "<Repeat num_cycles=\"2\">{}</Repeat>",
    "<ReactiveFallback><Inverter><CheckState/></Inverter>{}</ReactiveFallback>",
    "<Parallel success_count=\"1\" failure_count=\"1\">{}<AlwaysFailure/></Parallel>",
]


@pytest.mark.parametrize("wrapper", WRAPPED, ids=lambda w: w[1:w.index(">")].split()[0])
def test_btcpp_agrees_under_other_controls_and_decorators(tiny, fixed, palette, wrapper):
    tree = parse_fragment(wrapper.format(node_xml(fixed)), palette)
    trees = {r.id: tree for r in tiny.robots}
    plan = auctioned(tiny)
    assert_same_run(simulate(tiny, trees, plan, palette=palette),
                    simulate(tiny, trees, plan, palette=palette, options=BTCPP), palette)


def test_btcpp_runs_a_document_with_subtrees(tiny, fixed, palette):
    """A main tree calling the execution layer as a SubTree, as the spliced final trees do."""
    doc = parse_tree(f"""<root BTCPP_format="4" main_tree_to_execute="Main">
      <BehaviorTree ID="Main"><Sequence><CheckState/><SubTree ID="ExecutionBehaviors"/></Sequence></BehaviorTree>
      <BehaviorTree ID="ExecutionBehaviors">{node_xml(fixed)}</BehaviorTree></root>""", palette=palette)
    trees = {r.id: doc for r in tiny.robots}
    plan = auctioned(tiny)
    assert_same_run(simulate(tiny, trees, plan, palette=palette),
                    simulate(tiny, trees, plan, palette=palette, options=BTCPP), palette)


def test_btcpp_agrees_on_sampled_phenotypes(root, palette):
    """Grammar phenotypes (as GE makes them), one per robot, on the 12-robot scenario."""
    scenario = read_scenario(root / "scenarios" / "disaster_rescue.xml")
    g = grammar.read_grammar(root / "grammars" / "disaster_rescue.bnf")
    phenotypes = mapping.sample(g, 3 * len(scenario.robots), random.Random(3), mapping.Limits(17, 7))
    plan = auctioned(scenario)
    for start in range(0, len(phenotypes), len(scenario.robots)):
        trees = {r.id: parse_fragment(p, palette) for r, p in zip(scenario.robots, phenotypes[start:])}
        ours = simulate(scenario, trees, plan, palette=palette)
        assert_same_run(ours, simulate(scenario, trees, plan, palette=palette, options=BTCPP), palette)


def test_untraced_btcpp_run_gives_the_same_metrics(tiny, fixed, palette):
    trees = {r.id: fixed for r in tiny.robots}
    theirs = simulate(tiny, trees, palette=palette, options=SimulationOptions(Runtime.BTCPP, trace=False))
    assert theirs.trace == ()
    assert theirs.metrics == simulate(tiny, trees, palette=palette, options=SimulationOptions(trace=False)).metrics


@pytest.mark.parametrize("kwargs, message", [
    ({"runtime": "btcp"}, "unknown runtime 'btcp' (did you mean 'btcpp'?)"),
    ({"runtime": "btcpp", "groot_port": 65533}, "Groot2 port 65533 leaves no room for 2 robots"),
])
def test_bad_runtime_choices(tiny, fixed, palette, kwargs, message):
    with pytest.raises(AbteError) as err:
        simulate(tiny, {r.id: fixed for r in tiny.robots}, palette=palette, options=SimulationOptions(**kwargs))
    assert message in str(err.value)


# ------------------------------------------------------------------------------------------- Groot2

@pytest.fixture()
def ask():
    """``ask(port, kind)``: one Groot2 request, the reply's (header fields, payload); never hangs."""
    context = zmq.Context()
    ids = iter(range(1, 1000))

    def request(port: int, kind: int) -> tuple[tuple, bytes]:
        sock = context.socket(zmq.REQ)
        sock.setsockopt(zmq.RCVTIMEO, 3000)
        sock.setsockopt(zmq.SNDTIMEO, 1000)
        sock.setsockopt(zmq.LINGER, 0)
        try:
            sock.connect(f"tcp://127.0.0.1:{port}")
            request_id = next(ids)
            sock.send(struct.pack("<BBI", PROTOCOL, kind, request_id))
            head, payload = sock.recv_multipart()
        finally:
            sock.close()
        protocol, reply_kind, reply_id, uuid = struct.unpack("<BBI16s", head)
        assert (protocol, reply_kind, reply_id) == (PROTOCOL, kind, request_id)
        return (protocol, reply_kind, reply_id, uuid), payload

    yield request
    context.term()


def published_tags(xml: bytes) -> list[str]:
    """The node tags of the tree Groot2 received, in document order."""
    main = etree.fromstring(xml).find("BehaviorTree")
    return [e.tag for e in main.iter() if isinstance(e.tag, str)][1:]


def statuses(payload: bytes) -> dict[int, int]:
    """STATUS reply: (uid u16, status u8) per node; 10 + s means IDLE again after status s."""
    return {uid: status for uid, status in struct.iter_unpack("<HB", payload)}


def one_robot(scenario, tree, palette) -> btcpp.BtcppTree:
    world = World(scenario.world, scenario.robots, scenario.tasks, claiming=True)
    return btcpp.load(tree, leaves(world, scenario.robots[0].id), palette)


def test_groot2_gets_the_tree_and_its_statuses(tiny, fixed, palette, ask):
    tree = one_robot(tiny, fixed, palette)
    port = free_ports(2)
    with btcpp.groot2(tree, port):
        (_, _, _, uuid), xml = ask(port, FULLTREE)
        assert published_tags(xml) == [n.tag for n in fixed.walk()]
        (_, _, _, again), before = ask(port, STATUS)
        assert again == uuid and set(statuses(before).values()) == {0}
        tree.tick_once()
        after = statuses(ask(port, STATUS)[1])
    uids = {int(e.get("_uid")) for e in etree.fromstring(xml).iter() if e.get("_uid")}
    assert set(after) == uids and any(s != 0 for s in after.values())


def test_groot2_busy_port_is_a_clear_error(tiny, fixed, palette):
    tree = one_robot(tiny, fixed, palette)
    port = free_ports(2)
    with socket.socket() as busy:
        busy.bind(("", port))
        busy.listen()
        with pytest.raises(AbteError, match=f"cannot publish to Groot2 on port {port}"):
            with btcpp.groot2(tree, port):
                pass


def test_simulation_publishes_every_robot_while_it_runs(tiny, fixed, palette, ask):
    """Robot k on PORT + 2k while the (slowed) run goes on, its nodes' statuses moving; afterwards the
    ports are free again."""
    trees = {r.id: fixed for r in tiny.robots}
    port = free_ports(4)
    with ThreadPoolExecutor(1) as pool:
        running = pool.submit(simulate, tiny, trees, palette=palette,
                              options=SimulationOptions(Runtime.BTCPP, groot_port=port, tick_delay=0.3))
        for k in range(len(tiny.robots)):
            assert published_tags(ask(port + 2 * k, FULLTREE)[1]) == [n.tag for n in fixed.walk()]
        assert ticked_soon(ask, port)
        result = running.result(timeout=20)
    assert result.metrics == simulate(tiny, trees, palette=palette).metrics
    again = simulate(tiny, trees, palette=palette, options=SimulationOptions(Runtime.BTCPP, groot_port=port))
    assert again.metrics == result.metrics


def ticked_soon(ask, port: int, within: float = 3.0) -> bool:
    """Whether a STATUS reply shows a ticked node within ``within`` seconds."""
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        if any(statuses(ask(port, STATUS)[1]).values()):
            return True
        time.sleep(0.02)
    return False


# ---------------------------------------------------------------------------------------------- CLI

@pytest.fixture(scope="module")
def cli_inputs(root, tmp_path_factory, tiny, fixed, palette):
    """tiny.xml's robots all running the fixed tree (as ExecutionBehaviors, the tree of the final
    trees that runs in the world), and the auction's allocation as JSON."""
    folder = tmp_path_factory.mktemp("trees")
    for robot in tiny.robots:
        write_tree(document(fixed, "ExecutionBehaviors"), folder / f"{robot.id}.xml", palette)
    allocation = auction(team_states(tiny), task_specs(tiny), tiny.auction.order)
    plan = folder / "allocation.json"
    plan.write_text(json.dumps(allocation.to_json()), encoding="utf-8")
    return [str(root / "scenarios" / "tiny.xml"), "--trees", str(folder), "--allocation", str(plan)]


def test_cli_runtimes_agree(cli_inputs, tmp_path, palette):
    runner = CliRunner()
    ours = runner.invoke(main, ["simulate", *cli_inputs, "--json", "--trace", str(tmp_path / "ours.csv")])
    theirs = runner.invoke(main, ["simulate", *cli_inputs, "--json", "--runtime", "btcpp",
                                  "--trace", str(tmp_path / "btcpp.csv")])
    assert ours.exit_code == 0 and theirs.exit_code == 0, (ours.output, theirs.output)
    assert json.loads(theirs.stdout) == json.loads(ours.stdout)
    rows = {name: list(csv.DictReader((tmp_path / f"{name}.csv").read_text().splitlines()))
            for name in ("ours", "btcpp")}
    leaf_rows = [r for r in rows["ours"] if r["node"] == "" or palette[r["node"]].kind in ("Action", "Condition")]
    assert rows["btcpp"] == leaf_rows and len(leaf_rows) < len(rows["ours"])


def test_cli_groot_names_the_ports(cli_inputs):
    port = free_ports(4)
    result = CliRunner().invoke(main, ["simulate", *cli_inputs, "--groot", str(port)])
    assert result.exit_code == 0, result.output
    assert f"Groot2: R1-1 on port {port}\nGroot2: R4-1 on port {port + 2}\n" in result.stderr
    assert "every network interface" not in result.stderr  # our runtime's publisher: loopback


def test_cli_groot_with_btcpp_says_it_listens_everywhere(cli_inputs):
    port = free_ports(4)
    result = CliRunner().invoke(main, ["simulate", *cli_inputs, "--runtime", "btcpp", "--groot", str(port)])
    assert result.exit_code == 0, result.output
    assert "--groot with --runtime btcpp: BT.CPP's publisher listens on every network interface" in result.stderr


def doc_commands(root) -> list[tuple[list[str], list[str]]]:
    """The ``abte simulate`` commands of docs/interop.md's BT.CPP section, each with the output lines
    its ``# `` comments promise."""
    text = (root / "docs" / "interop.md").read_text(encoding="utf-8")
    section = text.split("## Run in BT.CPP and watch in Groot2")[1].split("\n## ")[0]
    found = []
    for block in re.findall(r"```sh\n(.*?)```", section, re.S):
        lines = block.replace("\\\n", " ").splitlines()
        for i, line in enumerate(lines):
            if line.startswith("abte simulate"):
                shown = [c[2:] for c in lines[i + 1:] if c.startswith("# ")]
                found.append((shlex.split(line)[1:], shown))
    return found


def test_interop_doc_commands_run(root, cli_inputs):
    """Each documented command, with out/ standing for a folder of the fixed tree, a free port for
    1667 and no tick delay."""
    trees, plan = cli_inputs[2], cli_inputs[4]
    port = free_ports(4)
    commands = doc_commands(root)
    assert len(commands) == 2 and commands[1][1]
    for args, shown in commands:
        args = [a.replace("out/robots", trees).replace("out/allocation.json", plan).replace("1667", str(port))
                for a in args]
        args = [str(root / a) if a.startswith("scenarios/") else a for a in args]
        if "--tick-delay" in args:
            args[args.index("--tick-delay") + 1] = "0"
        result = CliRunner().invoke(main, args)
        assert result.exit_code == 0, result.output
        expected = [line.replace("1667", str(port)).replace("1669", str(port + 2)) for line in shown]
        assert all(line in result.stderr.splitlines() for line in expected)


def test_abte_run_publishes_the_final_trees_to_groot2(root, tmp_path, ask):
    """``abte run --groot PORT`` runs the evolved trees in BT.CPP and Groot2 can attach while it runs."""
    from click.testing import CliRunner

    from abte_dsl.cli import main

    port = free_ports(4)
    args = ["run", str(root / "scenarios" / "tiny.xml"), "--out", str(tmp_path / "o"), "--no-images", "--json",
            "--groot", str(port), "--tick-delay", "0.3"]
    with ThreadPoolExecutor(1) as pool:
        running = pool.submit(CliRunner().invoke, main, args)
        deadline = time.monotonic() + 30
        while True:  # the GE runs first; the publisher appears with the simulation
            try:
                tags = published_tags(ask(port, FULLTREE)[1])
                break
            except Exception:
                assert time.monotonic() < deadline and not running.done()
                time.sleep(0.1)
        result = running.result(timeout=60)
    assert result.exit_code == 0, result.stderr
    assert "GetTasks" in tags and "Groot2" not in result.stdout
