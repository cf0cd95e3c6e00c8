"""Dynamic Disaster Rescue (the package's own plugin ``dynamic``): hidden victims revealed and auctioned
mid-mission, collapses that block routes, unreliable execution, and the fitness in K futures — each
seeded and deterministic, the GE's fast path equal to the general one, both runtimes alike."""

from __future__ import annotations

import random
import statistics
from dataclasses import replace
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import abte_dsl as abte
from abte_dsl.ge.mapping import sample
from abte_dsl.ge.search import random_search
from abte_dsl.world.rescue import world_tasks

ROOT = Path(__file__).resolve().parent.parent
TINY = ROOT / "tests" / "plugins" / "dynamic_tiny.xml"
MOVE = "<Fallback><MoveToTask/><AvoidObstacle/></Fallback>"


@pytest.fixture(scope="module")
def world():
    scenario = abte.read_scenario(TINY)
    palette = abte.BUILTINS | abte.read_palette(ROOT / "trees" / "nodes.xml") | scenario.plugins.models()
    return scenario, palette


def run(world, xml: str, robot="R4-1", tasks=("T4",), **options):
    scenario, palette = world
    return abte.simulate(scenario, {robot: abte.parse_fragment(xml, palette)}, {robot: list(tasks)}, palette=palette,
                         options=abte.SimulationOptions(**options))


def events(result, kind: str) -> list:
    return [e for e in result.events() if e.kind.value == kind]


def test_a_scenario_names_the_built_in_plugin_and_hides_its_victims(world):
    scenario, _ = world
    assert scenario.plugins.names() == ("dynamic",)
    assert [(t.id, t.type.name, t.x, t.y) for t in world_tasks(scenario)[4:]] == [
        ("V1", "Excavation", 5, 3), ("V2", "Communication", 7, 15)]
    again = abte.read_scenario(TINY)
    assert world_tasks(again) == world_tasks(scenario)  # drawn with the element's seed


def test_a_victim_is_hidden_until_a_robot_senses_it(world):
    quiet = run(world, f"<Sequence><GetTasks/>{MOVE}<ExecuteTransportation/></Sequence>")
    assert dict(quiet.tasks)["V1"] == "hidden" and events(quiet, "found") == []
    sensed = run(world, f"<Sequence><GetTasks/>{MOVE}<Scan/></Sequence>")
    assert [e.task for e in events(sensed, "found")] == ["V1"] and dict(sensed.tasks)["V1"] == "idle"
    assert dict(sensed.tasks)["V2"] == "hidden"  # 11 away, beyond the radius of 6
    assert quiet.metrics.coverage_pct == 0.0 or quiet.metrics.tasks_total == 6  # victims count as tasks


def test_executing_a_search_task_senses_around_it(world):
    scenario, palette = world
    near = replace(scenario, tasks=(replace(scenario.task("T2"), x=6, y=12),))
    tree = abte.parse_fragment(f"<Sequence><GetTasks/>{MOVE}<ExecuteSearch/></Sequence>", palette)
    result = abte.simulate(near, {"R4-1": tree}, {"R4-1": ["T2"]}, palette=palette)
    done = [e for e in result.events() if e.kind in (abte.Kind.ACCOMPLISH, abte.Kind.LATE)]
    assert done and [e.task for e in events(result, "found")] == ["V2"]


def test_a_collapse_blocks_a_route_that_was_free(world):
    result = run(world, f"<Sequence><GetTasks/>{MOVE}</Sequence>")
    blocked = events(result, "blocked")
    assert blocked and (blocked[0].x, blocked[0].y) == (3, 8)  # before the collapse across x = 3
    assert events(result, "detour")[0].steps == 6  # around it, where the free route took 4
    scenario, palette = world
    plain = replace(scenario, elements=tuple((tag, r) for tag, r in scenario.elements if tag != "collapse"))
    free = abte.simulate(plain, {"R4-1": abte.parse_fragment(f"<Sequence><GetTasks/>{MOVE}</Sequence>", palette)},
                         {"R4-1": ["T4"]}, palette=palette)
    assert events(free, "blocked") == [] and events(free, "arrive")[0].steps == 7


def test_a_robot_a_collapse_comes_down_on_walks_out():
    terrain = abte.World(abte.read_scenario(ROOT / "scenarios" / "tiny.xml").world, (), ()).terrain
    free = terrain.path_length(3, 6, 3, 4)
    terrain.block(2, 4, 5, 7)
    assert free == 2 and terrain.path_length(3, 6, 3, 4) > 0  # out through a free neighbour
    assert terrain.path_length(0, 0, 3, 6) == -1  # a target under the rubble is lost
    terrain.restore()
    assert terrain.path_length(3, 6, 3, 4) == free and terrain.added == ()


def test_generated_collapses_are_drawn_for_each_future_and_the_same_again(world):
    scenario, _ = world
    drawn = abte.read_scenario(ROOT / "scenarios" / "dynamic_rescue.xml", plugins=charging())

    def plan(future):
        w = abte.World(drawn.world, drawn.robots, drawn.tasks, plugins=drawn.plugins, elements=dict(drawn.elements),
                       future=future)
        return [(c.x_min, c.y_min, round(c.at, 6)) for c in w.states["collapses"].planned()]

    assert plan("a") == plan("a") and plan("a") != plan("b") and len(plan("a")) == 4
    tasks = {(t.x, t.y) for t in drawn.tasks}
    for x, y, _ in plan("a"):
        assert not any((x + dx, y + dy) in tasks for dx in range(6) for dy in range(6))


def charging() -> abte.Plugins:
    import sys

    sys.path.insert(0, str(ROOT / "examples" / "charging"))
    try:
        return abte.Plugins((abte.load_plugin("abte_charging"),))
    finally:
        sys.path.remove(str(ROOT / "examples" / "charging"))


def test_an_execution_fails_as_often_as_its_capability_says(world):
    """Capability 5 fails one attempt in two (failure 0.5, reference 5); a failed attempt spends its time
    and energy, and the task stays pending, so a retry may succeed."""
    attempts = fails = 0
    for future in range(200):
        result = run(world, f"<Sequence><GetTasks/>{MOVE}<ExecuteTransportation/></Sequence>", future=future,
                     trace=True)
        fails += len(events(result, "fail"))
        attempts += len(events(result, "fail")) + len(events(result, "accomplish"))
    assert 0.4 < fails / attempts < 0.6
    failed = next(f for f in range(50) if events(run(world, f"<Sequence><GetTasks/>{MOVE}<ExecuteTransportation/>"
                                                        "</Sequence>", future=f), "fail"))
    once = run(world, f"<Sequence><GetTasks/>{MOVE}<ExecuteTransportation/></Sequence>", future=failed)
    first = events(once, "fail")[0]
    assert first.time == pytest.approx(events(once, "detour")[0].time + 10 / 5)  # the attempt's time spent
    retried = run(world, f'<Sequence><GetTasks/>{MOVE}<RetryUntilSuccessful num_attempts="9">'
                         "<ExecuteTransportation/></RetryUntilSuccessful></Sequence>", future=failed)
    assert dict(retried.tasks)["T4"] == "accomplished" and events(retried, "fail")


def test_the_same_future_gives_the_same_run_in_both_runtimes(world):
    xml = (f'<Sequence><GetTasks/>{MOVE}<Scan/><RetryUntilSuccessful num_attempts="3"><ExecuteTransportation/>'
           "</RetryUntilSuccessful></Sequence>")
    ours = [run(world, xml, future=f) for f in (1, 1, 2)]
    assert ours[0] == ours[1]
    theirs = run(world, xml, future=1, runtime=abte.Runtime.BTCPP)
    assert theirs.metrics == ours[0].metrics and theirs.robots == ours[0].robots


def test_the_fitness_is_the_mean_over_its_futures(world):
    scenario, palette = world
    xml = f"<Sequence><GetTasks/>{MOVE}<Scan/><ExecuteTransportation/></Sequence>"
    fitness = abte.Fitness(scenario, "R4-1", ["T4"], palette=palette)
    assert fitness.futures == ("1:R4-1:0", "1:R4-1:1", "1:R4-1:2")
    one = [abte.Fitness(scenario, "R4-1", ["T4"], palette=palette) for _ in fitness.futures]
    for f, future in zip(one, fitness.futures):
        f.futures = (future,)
    assert fitness(xml) == pytest.approx(statistics.mean(f(xml) for f in one))
    assert fitness.evaluate_phenotype(xml).fitness == pytest.approx(fitness(xml))
    found = abte.Fitness(scenario, "R4-1", ["T4"], palette=palette, config=replace(scenario.fitness, terms=()))
    assert fitness(xml) == pytest.approx(found(xml) - 5000)  # V1 found in every future: the term's reward


class Watched(abte.Fitness):
    """The real fitness, which notes the futures of each tree it scores."""

    def __call__(self, phenotype: str) -> float:
        self.calls.append((phenotype, self.futures))
        return super().__call__(phenotype)


def test_each_generation_scores_its_trees_and_its_elite_in_futures_of_its_own(world):
    scenario, palette = with_charging(world)
    fitness = Watched(scenario, "R4-1", ["T4"], palette=palette)
    fitness.calls = []
    config = replace(scenario.evolution, population=8, generations=3, seed=2)
    run = abte.evolve(DYNAMIC, fitness, config)
    by_generation = {}
    for phenotype, futures in fitness.calls:
        by_generation.setdefault(futures, []).append(phenotype)
    assert list(by_generation) == [("1:R4-1:0", "1:R4-1:1", "1:R4-1:2")] + [
        tuple(f"1:R4-1:{g}:{k}" for k in range(3)) for g in (1, 2, 3)]
    assert [len(trees) for trees in by_generation.values()] == [8, 8, 8, 8]  # each generation scores 8, its elite too
    assert [h.evaluations for h in run.history] == [8, 8, 8, 8]
    generations = list(by_generation.items())
    for (futures, trees), (_, after) in zip(generations, generations[1:]):
        values = fitness_of(fitness, trees, futures)
        assert any(tree in after for value, tree in zip(values, trees) if value == min(values))  # the elite, again
    assert run.best.fitness == pytest.approx(fitness(run.best.phenotype))  # the last generation's futures


def with_charging(world):
    """The tiny dynamic world with the example's chargers' leaves, which the dynamic grammar has."""
    scenario, palette = world
    plugins = scenario.plugins | charging()
    return replace(scenario, plugins=plugins), palette | plugins.models()


def fitness_of(fitness: abte.Fitness, trees: list[str], futures: tuple[str, ...]) -> list[float]:
    fitness.futures, kept = futures, fitness.futures
    values = [abte.Fitness.__call__(fitness, tree) for tree in trees]
    fitness.futures = kept
    return values


def test_a_world_of_one_future_keeps_it_and_random_search_keeps_the_first(world):
    scenario, palette = with_charging(world)
    once = replace(scenario, evolution=replace(scenario.evolution, futures=1))
    fitness = Watched(once, "R4-1", ["T4"], palette=palette)
    fitness.calls = []
    abte.evolve(DYNAMIC, fitness, replace(once.evolution, population=6, generations=2))
    assert not fitness.redraws and {futures for _, futures in fitness.calls} == {("1:R4-1:0",)}
    fitness = Watched(scenario, "R4-1", ["T4"], palette=palette)
    fitness.calls = []
    random_search(DYNAMIC, fitness, replace(scenario.evolution, population=6, generations=2))
    assert fitness.redraws and {futures for _, futures in fitness.calls} == {("1:R4-1:0", "1:R4-1:1", "1:R4-1:2")}


DYNAMIC = abte.read_grammar(ROOT / "grammars" / "dynamic_rescue.bnf")


@settings(max_examples=60)
@given(st.integers(0, 10**6))
def test_the_fast_path_scores_a_dynamic_tree_as_the_general_path(world, seed):
    """Fused (retries included) and fast-forwarded, against compiled node by node and every tick ticked."""
    scenario, palette = world
    plugins = scenario.plugins | charging()
    both = replace(scenario, plugins=plugins)
    palette = palette | plugins.models()
    (phenotype,) = sample(DYNAMIC, 1, random.Random(seed))
    fast = abte.Fitness(both, "R4-1", ["T4"], palette=palette)
    slow = abte.Fitness(both, "R4-1", ["T4"], palette=palette)
    assert fast(phenotype) == pytest.approx(slow.evaluate(abte.parse_fragment(phenotype, palette)).fitness)


def test_a_revealed_victim_is_auctioned_mid_mission_and_done(tmp_path):
    scenario = abte.read_scenario(TINY)
    project = abte.read_project((str(ROOT / "trees" / "nodes.xml"),), str(ROOT / "trees" / "command.xml"))
    project = replace(project, palette=project.palette | scenario.plugins.models())
    tree = abte.parse_fragment(f"<Sequence><GetTasks/>{MOVE}<ForceSuccess><Scan/></ForceSuccess><ReachLocation/>"
                               "<Fallback>"
                               + "".join(f"<Sequence><Is{t}/><Execute{t}/></Sequence>" for t in
                                         ("Excavation", "Communication", "Transportation", "Search"))
                               + "</Fallback></Sequence>", project.palette)
    from abte_dsl.command.layer import Reauction

    auction = Reauction(scenario, project.command, project.palette, evolve=None)
    plan = {"R1-1": ["T1", "T3", "T2"], "R4-1": ["T4"]}
    result = abte.simulate(scenario, {r: tree for r in plan}, plan, palette=project.palette, discover=auction.discover)
    awards = events(result, "award")
    assert [e.task for e in events(result, "found")] == [e.task for e in awards] == ["V1"]
    assert dict(result.tasks)["V1"] in ("accomplished", "timed_out")
    assert auction.results and auction.results[0][1].allocation.tasks_of(awards[0].robot)


def test_robots_that_claim_take_a_revealed_victim_without_an_auction(world):
    scenario, palette = world
    tree = abte.parse_fragment(f"<Sequence><GetTasks/>{MOVE}<ForceSuccess><Scan/></ForceSuccess><Fallback>"
                               + "".join(f"<Execute{t}/>" for t in ("Excavation", "Communication", "Transportation",
                                                                    "Search")) + "</Fallback></Sequence>", palette)
    result = abte.simulate(scenario, {r.id: tree for r in scenario.robots}, None, palette=palette)
    assert events(result, "found") and not events(result, "award")
    assert any(dict(result.tasks)[e.task] != "hidden" for e in events(result, "found"))
