"""The GE's fast paths against the plain ones they stand for: each must give the same result.

- ``Fitness`` (compact phenotype parser, a :class:`~abte_dsl.runtime.Loader`, a tree reused across
  evaluations, the simulation core's loop for a robot alone with failing ticks fast-forwarded) against
  parsing with lxml, a fresh world, ``runtime.load`` and the core's event queue, on the shipped
  phenotypes and, as a property, on random trees of the shipped grammars in random worlds;
- the loop for a robot alone (:func:`~abte_dsl.world.loop.alone`) against the event queue
  (:func:`~abte_dsl.world.loop.queued`), with claiming and idle robots about;
- the phenotype parser's fast path against the full parser, on good and bad phenotypes;
- a ``Loader`` reused for many trees against ``runtime.load``, for ticks and for error messages;
- ``Tree.reset`` against loading the tree again;
- a fused tree (:mod:`abte_dsl.runtime.fused`) against the compiled one, tick by tick, and what it declines;
- the terrain's free points against ``WorldMap.free``.
"""

from __future__ import annotations

import dataclasses
import random
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from abte_dsl import runtime
from abte_dsl.bt.nodes import BUILTINS, NodeModel
from abte_dsl.bt.palettes import read_palette
from abte_dsl.bt.phenotype import MAX_FLAT_DEPTH, PhenotypeParser, Tokens, flatten, parse_phenotype
from abte_dsl.bt.tree import Node
from abte_dsl.bt.xml import parse_fragment
from abte_dsl.errors import AbteError
from abte_dsl.ge.grammar import read_grammar
from abte_dsl.ge.mapping import sample
from abte_dsl.ge.strategies import phenotypes as grammar_phenotypes
from abte_dsl.runtime import Status
from abte_dsl.runtime.fused import Fuser
from abte_dsl.world.fitness import Fitness
from abte_dsl.world.rescue import TaskState, Terrain, World, leaves
from abte_dsl.world.scenario import Obstacle, Scenario, SimulationConfig, WorldMap, generate_tasks, read_scenario
from abte_dsl.world.loop import alone, queued

ROOT = Path(__file__).resolve().parent.parent

# ------------------------------------------------------------------------------------------ fitness

HAND_WRITTEN = [
    "<Sequence><GetTasks/><MoveToTask/><ExecuteSearch/></Sequence>",
    "<Sequence><GetTasks/><MoveToTask/><ReachLocation/><ExecuteExcavation/></Sequence>",
    "<Sequence><GetTasks/><Fallback><MoveToTask/><Sequence><IsBlocked/><AvoidObstacle/></Sequence></Fallback>"
    "<Fallback><Sequence><IsSearch/><ExecuteSearch/></Sequence><Sequence><IsExcavation/><ExecuteExcavation/>"
    "</Sequence></Fallback></Sequence>",
    "<Fallback><Sequence><GetTasks/><MoveToTask/></Sequence><AvoidObstacle/></Fallback>",
    "<Sequence><CheckState/><GetTasks/></Sequence>",
    "<Sequence><ExecuteSearch/></Sequence>",
    "<Sequence><GetTasks/> <MoveToTask/></Sequence>",  # not compact: the tag parser's path
]


def plain_result(fitness: Fitness, phenotype: str) -> tuple:
    """The fitness the straightforward way: lxml, a new world, ``runtime.load``, the core's event queue."""
    scenario, robot = fitness.scenario, fitness.robot
    node = parse_fragment(phenotype, fitness.palette)
    world = World(scenario.world, (robot,), fitness.tasks, {robot.id: [t.id for t in fitness.tasks]},
                  type_names=[t.name for t in scenario.task_types])
    tree = runtime.load(node, leaves(world, robot.id), fitness.palette)
    ((ticks, _, _),) = queued(world, {robot.id: tree}, fitness.simulation, None, {})
    agent = world.agents[0]
    accomplished = world.state.count(TaskState.ACCOMPLISHED)
    finished = accomplished + world.state.count(TaskState.TIMED_OUT)
    width, depth = node.width(), node.depth()
    config = fitness.config
    in_hand = agent.current >= 0 and agent.pending(agent.current)
    at_it = in_hand and (agent.x, agent.y) == (world.task_x[agent.current], world.task_y[agent.current])
    credit = 2 / 3 if at_it else 1 / 3 if in_hand else 0.0
    value = (config.alpha * agent.distance ** 2 + config.beta * agent.clock + config.gamma * (width ** 2 + depth ** 2)
             + config.unfinished_penalty * (len(world.state) - finished - credit))
    return value, agent.distance, agent.clock, width, depth, node.size(), finished, accomplished, ticks


def fast_result(fitness: Fitness, phenotype: str) -> tuple:
    r = fitness.evaluate_phenotype(phenotype)
    return r.fitness, r.distance, r.time, r.width, r.depth, r.size, r.finished, r.accomplished, r.ticks


@pytest.fixture(scope="module")
def phenotypes(root):
    grammar = read_grammar(root / "grammars" / "disaster_rescue.bnf")
    return HAND_WRITTEN + sample(grammar, 150, random.Random(3))


@pytest.mark.parametrize("scenario, robot, tasks", [
    ("tiny.xml", "R1-1", ["T1", "T2", "T3", "T4"]),
    ("paper_tasks.xml", "R1-1", ["T1", "T2", "T3", "T4", "T5"]),
    ("limited_energy.xml", "R2-1", None),  # too little energy for them all: tasks are given up
])
def test_fitness_equals_the_plain_evaluation(root, palette, phenotypes, scenario, robot, tasks):
    s = read_scenario(root / "scenarios" / scenario)
    tasks = tasks or [t.id for t in s.tasks[:12]]
    fitness = Fitness(s, robot, tasks, palette=palette)
    for phenotype in phenotypes:
        expected = plain_result(fitness, phenotype)
        assert fast_result(fitness, phenotype) == expected, phenotype  # new: parsed and compiled
        assert fast_result(fitness, phenotype) == expected, phenotype  # seen: the same tree reused
        assert fitness(phenotype) == expected[0]


class Counted:
    """A memoryless tree that counts its root ticks."""

    memoryless = True

    def __init__(self, tree: runtime.Tree):
        self.tree, self.ticked = tree, 0

    def tick_once(self) -> Status:
        self.ticked += 1
        return self.tree.tick_once()


@pytest.mark.parametrize("phenotype, stop", [
    ("<Sequence><GetTasks/><IsBlocked/></Sequence>", "failures"),  # fails without changing anything
    ("<Sequence><GetTasks/><CheckState/></Sequence>", "ticks"),  # holds a task, never moves to it
])
def test_a_loop_that_changes_nothing_is_fast_forwarded_to_the_same_stop(root, palette, phenotype, stop):
    """Ticked twice (once to change the world, once to see it unchanged), counted as the stopping rule
    would count them: 50 failures, or 200 ticks with no failure."""
    s = read_scenario(root / "scenarios" / "tiny.xml")
    world = World(s.world, s.robots[:1], s.tasks, {s.robots[0].id: ["T1", "T2"]})
    tree = Counted(runtime.load(parse_fragment(phenotype, palette), leaves(world, s.robots[0].id), palette))
    ticks, failures = alone(world.agents[0], tree, s.simulation)
    assert tree.ticked == 2
    limit = s.simulation.max_root_failures if stop == "failures" else s.simulation.max_ticks
    assert (ticks, failures) == (limit, limit if stop == "failures" else 0)
    fitness = Fitness(s, s.robots[0].id, ["T1", "T2"], palette=palette)
    assert fast_result(fitness, phenotype) == plain_result(fitness, phenotype)


# ------------------------------------------------------------------ random trees in random worlds

PALETTE_FILE = read_palette(ROOT / "trees" / "nodes.xml")
RESCUE = read_scenario(ROOT / "scenarios" / "disaster_rescue.xml", tasks=0, groups=1)
TREES = st.one_of(*(grammar_phenotypes(read_grammar(ROOT / "grammars" / name))
                    for name in ("disaster_rescue.bnf", "abte_template.bnf")))


@st.composite
def worlds(draw):
    """A scenario of the Disaster Rescue types: a small map with up to three obstacles (overlapping,
    at the border, enclosing tasks), up to six tasks, one robot of any type with a random battery and
    up to two more that idle, and random stopping rules."""
    width, height = draw(st.integers(3, 16)), draw(st.integers(3, 16))
    corners = draw(st.lists(st.tuples(st.integers(0, width), st.integers(0, width),
                                      st.integers(0, height), st.integers(0, height)), max_size=3))
    obstacles = tuple(Obstacle(min(a, b), max(a, b), min(c, d), max(c, d)) for a, b, c, d in corners)
    world = WorldMap(width, height, draw(st.sampled_from((1.0, 5.0))), (0, 0), obstacles)
    free = world.free_cells()
    assume(len(free) >= 2)
    rng = draw(st.randoms(use_true_random=False))
    tasks = generate_tasks(RESCUE.task_types, min(draw(st.integers(1, 6)), len(free)), free, rng)
    robots = tuple(dataclasses.replace(rng.choice(RESCUE.robots), id=f"R{k}", x=x, y=y,
                                       type=dataclasses.replace(rng.choice(RESCUE.robot_types),
                                                                energy=draw(st.sampled_from((40.0, 150.0, 2000.0)))))
                   for k, (x, y) in enumerate(rng.choices(free, k=draw(st.integers(1, 3)))))
    simulation = SimulationConfig(draw(st.integers(1, 60)), draw(st.integers(1, 25)),
                                  draw(st.sampled_from((0.0, 0.1, 0.6))))
    return dataclasses.replace(RESCUE, world=world, robots=robots, tasks=tasks, simulation=simulation)


SLOW = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SLOW
@given(worlds(), TREES)
def test_fitness_equals_the_core_on_random_trees_and_worlds(scenario, phenotype):
    robot = scenario.robots[0]
    fitness = Fitness(scenario, robot.id, [t.id for t in scenario.tasks], palette=PALETTE_FILE)
    expected = plain_result(fitness, phenotype)
    assert fast_result(fitness, phenotype) == expected
    assert fast_result(fitness, phenotype) == expected  # the compiled tree again, after a reset


def run_both(scenario: Scenario, phenotype: str, claiming: bool) -> tuple:
    """The first robot's tree run by :func:`alone` and by the event queue, each in a fresh world."""
    node = parse_fragment(phenotype, PALETTE_FILE)
    robot = scenario.robots[0].id
    allocation = None if claiming else {robot: [t.id for t in scenario.tasks]}
    results = []
    for run in (lambda w, t: alone(w.agent(robot), t, scenario.simulation),
                lambda w, t: queued(w, {robot: t}, scenario.simulation, None, {})[0]):
        world = World(scenario.world, scenario.robots, scenario.tasks, allocation, claiming=claiming,
                      type_names=[t.name for t in scenario.task_types])
        counts = run(world, runtime.load(node, leaves(world, robot), PALETTE_FILE))
        results.append((counts[:2], world.agent(robot).snapshot(), [a.snapshot() for a in world.agents]))
    return tuple(results)


@SLOW
@given(worlds(), TREES, st.booleans())
def test_a_robot_alone_runs_as_in_the_event_queue(scenario, phenotype, claiming):
    fast, core = run_both(scenario, phenotype, claiming)
    assert fast == core


# ------------------------------------------------------------------------------------------ parser

TOKENS = ["<Sequence>", "</Sequence>", "<Fallback>", "</Fallback>", "<GetTasks/>", "<MoveToTask/>",
          "<IsBlocked/>", "<Inverter>", "</Inverter>", "<GetTasks>", "</GetTasks>", "<Sequence/>", "<Nope/>",
          " ", "<Parallel>", "</Parallel>", "<MoveToTask />"]


def parse_or_error(parse, text: str):
    try:
        return parse()
    except AbteError as e:
        return str(e)


@given(st.lists(st.sampled_from(TOKENS), min_size=1, max_size=12))
def test_the_phenotype_parser_agrees_with_the_full_one(tokens):
    text = "".join(tokens)
    assert (parse_or_error(lambda: parse_phenotype(text, PALETTE_FILE), text)
            == parse_or_error(lambda: parse_fragment(text, PALETTE_FILE), text))


# ------------------------------------------------------------------------------------------ runtime

SCRIPTS = {"S": Status.SUCCESS, "F": Status.FAILURE, "R": Status.RUNNING}
TAGS = ("Sequence", "Fallback", "SequenceWithMemory", "ReactiveSequence", "ReactiveFallback", "Inverter",
        "ForceSuccess", "ForceFailure", "KeepRunningUntilFailure", "RunOnce", "Repeat", "IfThenElse")


@st.composite
def trees(draw, depth: int = 0) -> Node:
    if depth >= 3 or draw(st.integers(0, 3)) == 0:
        return Node(draw(st.sampled_from(("L0", "L1", "L2", "AlwaysSuccess"))))
    tag = draw(st.sampled_from(TAGS))
    least, most = {"Inverter": (1, 1), "ForceSuccess": (1, 1), "ForceFailure": (1, 1), "RunOnce": (1, 1),
                   "KeepRunningUntilFailure": (1, 1), "Repeat": (1, 1), "IfThenElse": (2, 3)}.get(tag, (1, 3))
    attrs = {"num_cycles": "2"} if tag == "Repeat" else {}
    return Node(tag, attrs, tuple(draw(st.lists(trees(depth + 1), min_size=least, max_size=most))))


class Script:
    """Leaves L0..L2, each cycling through its statuses, logging every call."""

    def __init__(self, codes: list[str]):
        self.codes, self.log, self.calls = codes, [], [0, 0, 0]

    def leaves(self) -> dict:
        return {f"L{i}": (lambda i=i: self._call(i)) for i in range(3)}

    def _call(self, i: int) -> Status:
        self.log.append(i)
        self.calls[i] += 1
        return SCRIPTS[self.codes[i][self.calls[i] % len(self.codes[i])]]


PALETTE = BUILTINS | [NodeModel(f"L{i}", "Action") for i in range(3)]
CODES = st.lists(st.text("SFR", min_size=1, max_size=4), min_size=3, max_size=3)


def ticks(tree: runtime.Tree, n: int) -> list:
    """Each tick's status, up to the error that ends them, if one does."""
    out = []
    try:
        for _ in range(n):
            out.append(tree.tick_once())
    except runtime.TickError as e:
        out.append(str(e))
    return out


@given(st.lists(trees(), min_size=1, max_size=4), CODES)
def test_a_loader_ticks_like_load(many, codes):
    """One loader for several trees (its per-tag records reused) against a fresh ``load`` each."""
    a, b = Script(codes), Script(codes)
    loader = runtime.Loader(a.leaves(), PALETTE)
    for node in many:
        assert ticks(loader.load(node), 5) == ticks(runtime.load(node, b.leaves(), PALETTE), 5)
        assert a.log == b.log


BAD = [Node("Inverter", (), (Node("L0"), Node("L1"))), Node("Sequence"),
       Node("Sequence", {"_skipIf": "(("}, (Node("L0"),)), Node("Inverter", (), (Node("L0", {"_while": "y :="}),)),
       Node("Sequence", (), (Node("L0", (), (Node("L1"),)),)), Node("Sequence", (), (Node("Sleep", {"msec": "soon"}),)),
       Node("Sequence", (), (Node("L9"),))]


@pytest.mark.parametrize("bad", BAD)
def test_a_loader_refuses_what_load_refuses_with_the_same_message(bad):
    script = Script(["S", "S", "S"])
    loader = runtime.Loader(script.leaves(), PALETTE)
    loader.load(Node("Sequence", (), (Node("Inverter", (), (Node("L0"),)), Node("L1"))))  # tags now known
    with pytest.raises(AbteError) as expected:
        runtime.load(bad, script.leaves(), PALETTE)
    with pytest.raises(AbteError) as got:
        loader.load(bad)
    assert str(got.value) == str(expected.value)


def reset_then_tick(node: Node, codes: list[str], before: int, after: int) -> None:
    a, b = Script(codes), Script(codes)
    tree = runtime.load(node, a.leaves(), PALETTE)
    ticks(tree, before)
    tree.reset()
    a.log.clear()
    a.calls = [0, 0, 0]
    assert ticks(tree, after) == ticks(runtime.load(node, b.leaves(), PALETTE), after)
    assert a.log == b.log


@settings(max_examples=300)
@given(trees(), CODES, st.integers(0, 6), st.integers(1, 6))
def test_reset_behaves_like_a_new_load(node, codes, before, after):
    reset_then_tick(node, codes, before, after)


@pytest.mark.parametrize("node", [
    Node("RunOnce", (), (Node("L0"),)),  # completed, so its root is IDLE: it still remembers
    Node("SequenceWithMemory", (), (Node("L0"), Node("L1"))),
    Node("Fallback", (), (Node("L1"), Node("SequenceWithMemory", (), (Node("L0"), Node("L1"))))),
    Node("Sequence", (), (Node("L0"), Node("L2"))),  # memoryless, left RUNNING
])
def test_reset_forgets_what_a_completed_run_remembers(node):
    for before in range(4):
        reset_then_tick(node, ["S", "F", "RS"], before, 4)


FUSABLE = ("Sequence", "Fallback", "Inverter", "ForceSuccess", "ForceFailure")


@st.composite
def fusable_trees(draw, depth: int = 0) -> Node:
    """Trees of the nodes a fused tree holds, with up to six children (the fused Sequence and Fallback
    are written out up to four, a loop beyond)."""
    if depth >= 3 or draw(st.integers(0, 3)) == 0:
        return Node(draw(st.sampled_from(("L0", "L1", "L2", "AlwaysSuccess", "AlwaysFailure"))))
    tag = draw(st.sampled_from((*FUSABLE, "RetryUntilSuccessful")))
    most = 6 if tag in ("Sequence", "Fallback") else 1
    attrs = {"num_attempts": str(draw(st.integers(1, 4)))} if tag == "RetryUntilSuccessful" else {}
    return Node(tag, attrs, tuple(draw(st.lists(fusable_trees(depth + 1), min_size=1, max_size=most))))


@given(fusable_trees(), st.lists(st.text("SF", min_size=1, max_size=4), min_size=3, max_size=3), st.booleans())
def test_a_fused_tree_ticks_like_the_compiled_one(node, codes, open_leaves):
    """With leaves that only succeed or fail: the same status every tick, the same leaf calls in order;
    a leaf written ``<L0></L0>`` is the leaf ``<L0/>``."""
    a, b = Script(codes), Script(codes)
    fused, shape = Fuser(a.leaves(), PALETTE)(btxml_compact(node, open_leaves))
    assert shape == (node.width(), node.depth(), node.size())
    compiled = runtime.load(node, b.leaves(), PALETTE)
    assert [fused.tick_once() for _ in range(6)] == [compiled.tick_once() for _ in range(6)]
    assert a.log == b.log


def btxml_compact(node: Node, open_leaves: bool = False) -> str:
    """The compact form the grammars write: tags back to back (leaves self-closed, or opened and closed)."""
    if not node.children and not open_leaves:
        return f"<{node.tag}/>"
    inner = "".join(btxml_compact(c, open_leaves) for c in node.children)
    attrs = "".join(f' {k}="{v}"' for k, v in node.attrs)
    return f"<{node.tag}{attrs}>{inner}</{node.tag}>"


@given(fusable_trees(), st.booleans())
def test_the_flat_tree_reads_back_as_the_parsed_one(node, open_leaves):
    """The compact fast path (``flatten``, then ``nodes``) gives the tree and shape lxml's parser does."""
    text = btxml_compact(node, open_leaves)
    parsed = parse_fragment(text, PALETTE)
    assert PhenotypeParser(PALETTE).parse(text) == (parsed, (parsed.width(), parsed.depth(), parsed.size()))


def test_pieces_that_are_prefixes_of_one_another_are_told_apart():
    """Tags that begin as another does share the trie's path up to where they part."""
    palette = BUILTINS | [NodeModel(tag, "Action") for tag in ("S", "Sa", "Sab", "Sb")]
    tokens = Tokens(palette)
    codes, ends, shape = flatten("<Sequence><Sab/><S/><Sa/><Sb/></Sequence>", tokens)
    assert [tokens.tags[c] for c in codes] == ["Sequence", "Sab", "S", "Sa", "Sb"]
    assert ends == [5, 2, 3, 4, 5] and shape == (4, 2, 5)
    for text in ("<Sequence><Sac/></Sequence>", "<Sequence><Sa/></Sequence", "<Sequence><Sa/></Sequence>x",
                 "<Sequence><Sa></Sequence>", "<Sequence><Seq/></Sequence>", "<Sequence><S<a/></Sequence>"):
        assert flatten(text, tokens) is None, text


def test_a_tag_beyond_ascii_is_read_by_the_full_parser():
    palette = BUILTINS | [NodeModel("Größe", "Action")]
    text = "<Sequence><Größe/></Sequence>"
    node, shape = PhenotypeParser(palette).parse(text)
    assert node == parse_fragment(text, palette) and shape == (1, 2, 2)


def test_a_tree_as_deep_as_the_flat_bound_is_flattened():
    """:data:`MAX_FLAT_DEPTH` open nodes and a leaf below them: the deepest tree the fast path reads."""
    text = "<Inverter>" * MAX_FLAT_DEPTH + "<L0/>" + "</Inverter>" * MAX_FLAT_DEPTH
    codes, ends, shape = flatten(text, Tokens(PALETTE))
    assert shape == (1, MAX_FLAT_DEPTH + 1, MAX_FLAT_DEPTH + 1) and ends == [MAX_FLAT_DEPTH + 1] * len(codes)
    assert PhenotypeParser(PALETTE).parse(text)[0] == parse_fragment(text, PALETTE)


def test_a_tree_deeper_than_the_flat_bound_goes_to_the_full_parser():
    deep = "<Inverter>" * (MAX_FLAT_DEPTH + 5) + "<L0/>" + "</Inverter>" * (MAX_FLAT_DEPTH + 5)
    assert flatten(deep, Tokens(PALETTE)) is None
    node, shape = PhenotypeParser(PALETTE).parse(deep)
    assert node == parse_fragment(deep, PALETTE) and shape == (1, MAX_FLAT_DEPTH + 6, MAX_FLAT_DEPTH + 6)
    assert Fuser(Script(["S", "S", "S"]).leaves(), PALETTE)(deep) is None


@pytest.mark.parametrize("text", [
    "<Parallel><L0/><L1/></Parallel>",  # not a fused node
    "<SequenceWithMemory><L0/></SequenceWithMemory>",  # has memory
    "<Sequence><L9/></Sequence>",  # a leaf it was not given
    '<Sequence name="x"><L0/></Sequence>',  # an attribute
    "<Sequence> <L0/></Sequence>",  # not compact
    "<Inverter><L0/><L1/></Inverter>",  # two children for one
    "<Sequence></Sequence>",
    "</Sequence>",  # a closing tag with nothing open
    "<Sequence><L0/></Fallback>",  # closed by another tag
    "<L0/><L1/>",  # two roots
    "<Sequence><L0/>",  # never closed
    "<L0></L1>",
    "<Sequence><L0/></Sequence>trailing",  # text after the last tag
    "<Sequence><L0/>></Sequence>",  # an empty piece
    "<Sequence><L0></Sequence>",  # a leaf left open
    '<RetryUntilSuccessful num_attempts="10"><L0/></RetryUntilSuccessful>',  # more attempts than fused
    '<RetryUntilSuccessful num_attempts="-1"><L0/></RetryUntilSuccessful>',  # attempts without end
    "<RetryUntilSuccessful><L0/></RetryUntilSuccessful>",  # no attempts
    '<RetryUntilSuccessful num_attempts="2"><L0/></Sequence>',  # closed by another tag
])
def test_a_fuser_declines_what_it_cannot_fuse(text):
    assert Fuser(Script(["S", "S", "S"]).leaves(), PALETTE)(text) is None


# ------------------------------------------------------------------------------------------ world

def whole_search(world: WorldMap, tx: int, ty: int) -> dict[tuple[int, int], int]:
    """Every free point's path length to (tx, ty), by a breadth-first search of the whole map at once."""
    dist, queue = {(tx, ty): 0}, [(tx, ty)]
    for x, y in queue:
        for step in ((x, y - 1), (x, y + 1), (x - 1, y), (x + 1, y)):
            if step not in dist and 0 <= step[0] <= world.width and 0 <= step[1] <= world.height \
                    and world.free(*step):
                dist[step] = dist[(x, y)] + 1
                queue.append(step)
    return dist


@given(st.integers(0, 12), st.integers(0, 12), st.lists(st.tuples(*[st.integers(0, 12)] * 4), max_size=4),
       st.lists(st.tuples(*[st.integers(0, 12)] * 4), min_size=1, max_size=12))
def test_a_detour_search_run_as_far_as_asked_gives_the_whole_searchs_lengths(width, height, corners, queries):
    """Searches stopped at each query and resumed for the next, in any order, for several targets."""
    obstacles = tuple(Obstacle(min(a, b), max(a, b), min(c, d), max(c, d)) for a, b, c, d in corners)
    world = WorldMap(width, height, 5.0, (0, 0), obstacles)
    terrain = Terrain(world)
    for x, y, tx, ty in queries:
        x, y, tx, ty = min(x, width), min(y, height), min(tx, width), min(ty, height)
        if world.free(tx, ty):
            assert terrain.path_length(x, y, tx, ty) == whole_search(world, tx, ty).get((x, y), -1)


@given(st.integers(0, 12), st.integers(0, 12),
       st.lists(st.tuples(*[st.integers(-3, 15)] * 4), max_size=4))
def test_terrain_free_points_are_the_maps(width, height, corners):
    obstacles = tuple(Obstacle(min(a, b), max(a, b), min(c, d), max(c, d)) for a, b, c, d in corners)
    world = WorldMap(width, height, 5.0, (0, 0), obstacles)
    expected = bytearray(world.free(x, y) for y in range(height + 1) for x in range(width + 1))
    assert Terrain(world).free == expected
