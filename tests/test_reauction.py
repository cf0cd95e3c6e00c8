"""A robot that fails during execution: its unfinished tasks are re-auctioned among the live robots by
ticking their command trees again, and the winners evolve new execution trees."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from abte_dsl import pipeline
from abte_dsl.bt import xml as btxml
from abte_dsl.cli import main
from abte_dsl.command.auction import reauction
from abte_dsl.command.layer import current_state, task_specs
from abte_dsl.world.events import Kind
from abte_dsl.world.options import SimulationOptions
from abte_dsl.world.rescue import World
from abte_dsl.world.scenario import read_scenario

ROOT = Path(__file__).resolve().parent.parent
TINY = ROOT / "scenarios" / "tiny.xml"


@pytest.fixture(scope="module")
def project():
    return pipeline.read_project((str(ROOT / "trees" / "nodes.xml"),), str(ROOT / "trees" / "command.xml"),
                                 str(ROOT / "trees" / "greedy.xml"))


@pytest.fixture(scope="module")
def runs(project):
    scenario = read_scenario(TINY)
    healthy = pipeline.run(scenario, project)
    failing = pipeline.run(scenario, project, pipeline.RunOptions(simulation=SimulationOptions(failures=(("R1-1", 0.5),))))
    return scenario, healthy, failing


def test_the_failed_robots_tasks_go_to_the_live_robot(runs):
    scenario, healthy, failing = runs
    first = healthy.allocation.plan()
    assert failing.simulation.robots[0].stop == "failed"
    taken = [e.task for e in failing.simulation.events() if e.robot == "R4-1" and e.kind is Kind.TAKE_OVER]
    assert taken and set(first["R1-1"][1:]) <= set(taken)
    assert failing.allocation.plan()["R4-1"][:len(first["R4-1"])] == first["R4-1"]
    assert set(failing.allocation.plan()["R4-1"]) >= set(first["R1-1"][1:])
    assert failing.simulation.metrics.tasks_accomplished >= 3


def test_the_reauction_runs_over_the_bus_like_the_direct_rule(project):
    scenario = read_scenario(TINY)
    auction_of = {}

    def evolve(rid, tasks):
        auction_of[rid] = tasks
        return btxml.parse_fragment("<Sequence><GetTasks/></Sequence>", project.palette)

    from abte_dsl.command.layer import Reauction
    again = Reauction(scenario, project.command, project.palette, evolve)
    world = World(scenario.world, scenario.robots, scenario.tasks, {"R1-1": ["T1", "T3"], "R4-1": ["T2"]},
                  type_names=[t.name for t in scenario.task_types])
    given = again(world, "R1-1", ("T1", "T3"), ("R4-1",))
    specs = {t.id: t for t in task_specs(scenario)}
    direct = reauction([specs["T1"], specs["T3"]], [current_state(world.agent("R4-1"), scenario)],
                       {"R4-1": (specs["T2"],)})
    (_, result), = again.results
    assert result.allocation.plan() == direct.plan() and result.stats.rejected == {}
    assert given["R4-1"][0] == direct.plan()["R4-1"]
    assert auction_of["R4-1"] == ("T2",) + direct.plan()["R4-1"]


def test_fail_option_on_the_command_line(tmp_path):
    result = CliRunner().invoke(main, ["run", str(TINY), "--out", str(tmp_path / "o"), "--no-images", "--json",
                                       "--fail", "R1-1@0.5"])
    assert result.exit_code == 0, result.stderr
    robots = {r["id"]: r["stop"] for r in json.loads(result.stdout)["robots"]}
    assert robots["R1-1"] == "failed"
    bad = CliRunner().invoke(main, ["run", str(TINY), "--fail", "R1-1@soon"])
    assert bad.exit_code == 2 and "ROBOT@TIME" in bad.stderr
    unknown = CliRunner().invoke(main, ["run", str(TINY), "--fail", "R9-9@1"])
    assert unknown.exit_code == 2
