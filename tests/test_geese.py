"""GEESE: per-robot populations evolved online, genomes exchanged only between robots that meet, a genetic
step when the trigger holds, random injection for a tree that never works, one seed one run."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest
from test_btxml import load_in_btcpp
from test_pipeline import run_cli

from abte_dsl.geese import Flock, run_geese
from abte_dsl.ge.grammar import read_grammar
from abte_dsl.world.events import Kind
from abte_dsl.world.options import SimulationOptions
from abte_dsl.world.rescue import World
from abte_dsl.world.scenario import GeeseConfig, read_scenario

SMALL = GeeseConfig(population=6, step_after=3, inject_after=2)


@pytest.fixture(scope="module")
def grammar(root):
    return read_grammar(root / "grammars" / "disaster_rescue.bnf")


@pytest.fixture(scope="module")
def paper(root):
    return read_scenario(root / "scenarios" / "paper_tasks.xml", tasks=24, groups=2)


def flock_in_world(scenario, grammar, palette, config=SMALL):
    world = World(scenario.world, scenario.robots, scenario.tasks, claiming=True)
    flock = Flock([r.id for r in scenario.robots], grammar, palette, config)
    for agent in world.agents:  # the start: every robot adopts its first tree
        flock(agent)
    return world, flock


def place(agent, x, y):
    agent.x, agent.y = x, y


def test_genomes_are_exchanged_only_between_robots_that_meet(paper, grammar, palette):
    world, flock = flock_in_world(paper, grammar, palette)
    a, b, c, *rest = world.agents
    for k, agent in enumerate(world.agents):
        place(agent, 0, 10 * k + 30)  # 10 apart: only neighbours would meet at radius 10, so spread them more
    place(a, 0, 0), place(b, 90, 90), place(c, 93, 95)  # b and c 8 apart (Manhattan); a far from both
    for k, agent in enumerate(rest):
        place(agent, 40 + 11 * k, 0)
    flock(b)
    geese = flock.geese
    assert set(geese[b.robot.id].storage) == {c.robot.id} and set(geese[c.robot.id].storage) == {b.robot.id}
    assert geese[b.robot.id].storage[c.robot.id] == geese[c.robot.id].current.genome
    assert not geese[a.robot.id].storage and flock.exchanges == 2
    flock(a)
    assert not geese[a.robot.id].storage and flock.exchanges == 2


def test_a_genetic_step_follows_the_trigger(paper, grammar, palette):
    config = replace(SMALL, inject_after=10_000)  # no injection: only the storage, time and progress trigger
    world, flock = flock_in_world(paper, grammar, palette, config)
    a, b, *rest = world.agents
    for k, agent in enumerate(rest):
        place(agent, 5 + 12 * k, 99)
    place(a, 30, 30), place(b, 30, 31)
    goose = flock.geese[a.robot.id]
    results = [flock(a) for _ in range(config.step_after - 1)]
    assert len(goose.storage) >= flock.quorum and goose.since == config.step_after - 1
    assert all(r is None for r in results) and goose.steps == 0  # not yet: one tick short
    tree, events = flock(a)  # the threshold is reached, nothing was done: a step, a new tree adopted
    assert goose.steps == 1 and not goose.storage and goose.since == 0
    (event,) = events
    assert event.kind is Kind.ADOPT and event.cause == "step" and event.tree == goose.current.phenotype
    assert tree is not None and [h.cause for h in goose.history] == ["start", "step"]


def test_progress_with_the_current_tree_holds_the_step_back(paper, grammar, palette):
    world, flock = flock_in_world(paper, grammar, palette, replace(SMALL, inject_after=10_000))
    a, b, *_ = world.agents
    place(b, a.x, a.y)
    goose = flock.geese[a.robot.id]
    for t in range(3 * SMALL.step_after):
        a.current = t % len(world.tasks)  # a new task taken every tick: the tree works
        assert flock(a) is None
    assert goose.steps == 0 and goose.task_fitness > 0


def test_a_robot_whose_tree_never_works_gets_random_injections(paper, grammar, palette):
    world, flock = flock_in_world(paper, grammar, palette, replace(SMALL, step_after=10_000))
    alone = world.agents[0]
    for k, other in enumerate(world.agents[1:]):
        place(other, 99, 10 * k)  # nobody to meet: no storage
    goose = flock.geese[alone.robot.id]
    causes = [r[1][0].cause for r in (flock(alone) for _ in range(4 * SMALL.inject_after)) if r is not None]
    assert causes == ["injection"] * 4 and goose.injections == 4 and goose.steps == 4  # every inject_after ticks
    assert not goose.storage and len(goose.history) == 5


def test_geese_runs_online_and_one_seed_gives_one_run(paper, grammar, palette):
    first = run_geese(paper, grammar, palette=palette)
    again = run_geese(paper, grammar, palette=palette)
    assert first.simulation == again.simulation and first.counts == again.counts and first.files == again.files
    adoptions = [e for e in first.simulation.events() if e.kind is Kind.ADOPT]
    assert len(adoptions) == first.counts["adoptions"] > len(paper.robots)  # trees change during the run
    assert first.counts["exchanges"] > 0 and first.counts["genetic_steps"] > 0
    other = run_geese(replace(paper, evolution=replace(paper.evolution, seed=2)), grammar, palette=palette)
    assert other.files != first.files
    quiet = run_geese(paper, grammar, palette=palette, options=SimulationOptions(trace=False))
    assert quiet.simulation.metrics == first.simulation.metrics and quiet.counts == first.counts


def test_the_geese_element_sets_the_settings(tmp_path, root):
    text = (root / "scenarios" / "tiny.xml").read_text()
    path = tmp_path / "tiny.xml"
    grammar = (root / "grammars" / "abte_template.bnf").as_posix()
    text = text.replace('grammar="../grammars/abte_template.bnf"', f'grammar="{grammar}"')
    path.write_text(text.replace("</scenario>", '  <geese population="10" meeting_radius="4" beta="0.5"/>\n</scenario>'))
    config = read_scenario(path).geese
    assert (config.population, config.meeting_radius, config.beta, config.codon_size) == (10, 4, 0.5, 2000)


def test_abte_run_geese_writes_each_robots_history_and_counts(tmp_path, root, palette):
    out = tmp_path / "geese"
    run_cli("run", str(root / "scenarios" / "paper_tasks.xml"), "--tasks", "24", "--groups", "2",
            "--method", "geese", "--out", str(out), "--no-images")
    metrics = json.loads((out / "metrics.json").read_text())
    counts = metrics["geese"]
    assert {"exchanges", "genetic_steps", "injections", "adoptions"} <= set(counts)
    rows = sum(len((out / "robots" / f"{r['id']}.history.csv").read_text().splitlines()) - 1 for r in metrics["robots"])
    assert rows == counts["adoptions"]
    trace = (out / "trace.csv").read_text()
    assert trace.count(",adopt,") == counts["adoptions"]
    load_in_btcpp((out / "robots" / "R1-1.xml").read_text(), palette)
