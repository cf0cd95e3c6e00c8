"""Scenario files: the shipped ones load, overrides apply, generators keep their promises, and every
check of the semantic pass reports its position (the table is tests/bad/scenario_*.xml)."""

from __future__ import annotations

import csv
import dataclasses
import re
from collections import Counter
from pathlib import Path

import pytest

from abte_dsl.errors import AbteError
from abte_dsl.world.scenario import check_file, read_scenario

SHIPPED = ["disaster_rescue.xml", "paper_tasks.xml", "limited_energy.xml", "tiny.xml"]
BAD = sorted((Path(__file__).parent / "bad").glob("scenario_*.xml"))
EXPECT = re.compile(r"<!--\s*expect:\s*(.*?)\s*-->")


@pytest.fixture(scope="module")
def scenarios(root):
    return {name: read_scenario(root / "scenarios" / name) for name in SHIPPED}


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenarios_pass_check(root, palette, name):
    assert check_file(root / "scenarios" / name, palette) == []


def test_paper_defaults(scenarios):
    s = scenarios["disaster_rescue.xml"]
    assert (len(s.robots), len(s.tasks), s.groups) == (12, 60, 3)
    assert {r.type.energy for r in s.robots} == {20000}
    assert s.world.start == (50, 50) and len(s.world.obstacles) == 3
    assert scenarios["limited_energy.xml"].robots[0].type.energy == 10000
    assert s.grammar.name == "disaster_rescue.bnf" and s.grammar.is_absolute()
    assert (s.fitness.alpha, s.fitness.beta, s.fitness.gamma) == (0.02, 0.05, 1.0)


def test_the_default_auction_order_is_the_auctions_first():
    """The records name the default order as a string (they do not import the auction); it is Order's."""
    from abte_dsl.command.auction import Order
    from abte_dsl.world.scenario import AuctionConfig

    assert AuctionConfig().order == Order.PRIORITY == tuple(Order)[0]


def test_generated_team_order(scenarios):
    ids = [r.id for r in scenarios["disaster_rescue.xml"].robots]
    assert ids[:6] == ["R1-1", "R2-1", "R3-1", "R4-1", "R1-2", "R2-2"] and ids[-1] == "R4-3"


def test_paper_tasks_are_the_csv_in_order(root, scenarios):
    with open(root / "tests" / "data" / "abte_tasks_120.csv") as f:  # the authors' published list
        rows = [(r["id"], r["type"], int(r["x"]), int(r["y"])) for r in csv.DictReader(f)]
    tasks = scenarios["paper_tasks.xml"].tasks
    assert [(t.id, t.type.name, t.x, t.y) for t in tasks] == rows


def test_generated_tasks_keep_their_promises(scenarios):
    s = scenarios["disaster_rescue.xml"]
    points = [(t.x, t.y) for t in s.tasks]
    assert [t.id for t in s.tasks] == [f"T{i}" for i in range(1, 61)]
    assert len(set(points)) == 60 and all(s.world.free(*p) for p in points)
    assert set(Counter(t.type.name for t in s.tasks).values()) == {15}
    for k in range(4, 61, 4):  # every prefix of a multiple of four has equal shares
        assert set(Counter(t.type.name for t in s.tasks[:k]).values()) == {k // 4}


def test_same_seed_same_tasks_and_overrides(root):
    path = root / "scenarios" / "disaster_rescue.xml"
    a, b = read_scenario(path, tasks=20), read_scenario(path, tasks=20)
    assert a.tasks == b.tasks and len(a.tasks) == 20
    s = read_scenario(path, groups=2, energy=5000)
    assert [r.id for r in s.robots] == ["R1-1", "R2-1", "R3-1", "R4-1", "R1-2", "R2-2", "R3-2", "R4-2"]
    assert {r.type.energy for r in s.robots} == {5000.0}


def test_tasks_override_takes_the_first_of_a_list(root, scenarios):
    s = read_scenario(root / "scenarios" / "paper_tasks.xml", tasks=12)
    assert s.tasks == scenarios["paper_tasks.xml"].tasks[:12]
    with pytest.raises(AbteError, match="more than the 120 tasks listed"):
        read_scenario(root / "scenarios" / "paper_tasks.xml", tasks=121)


def test_groups_override_replaces_an_explicit_team(root):
    s = read_scenario(root / "scenarios" / "tiny.xml", groups=2)
    assert [r.id for r in s.robots] == ["R1-1", "R4-1", "R1-2", "R4-2"]
    assert all((r.x, r.y) == s.world.start for r in s.robots)


@pytest.mark.parametrize("option", [{"tasks": -1}, {"groups": 0}, {"energy": 0}])
def test_bad_overrides_are_input_errors(root, option):
    with pytest.raises(AbteError):
        read_scenario(root / "scenarios" / "disaster_rescue.xml", **option)


def test_records_are_frozen(scenarios):
    with pytest.raises(dataclasses.FrozenInstanceError):
        scenarios["tiny.xml"].tasks[0].x = 3


def test_every_check_has_a_bad_file():
    names = {p.stem.removeprefix("scenario_") for p in BAD}
    assert {"negative_speed", "zero_energy", "zero_workload", "negative_capability", "robot_does_nothing",
            "task_outside_map", "task_in_obstacle", "unknown_task_type", "duplicate_id", "missing_grammar",
            "too_many_tasks", "schema_violation"} <= names


@pytest.mark.parametrize("path", BAD, ids=lambda p: p.name)
def test_bad_scenarios_name_line_and_column(path, palette):
    expected = EXPECT.match(path.read_text().splitlines()[0]).group(1)
    with pytest.raises(AbteError) as err:
        check_file(path, palette)
    assert f"{path}:{expected}" in str(err.value)


def test_schema_allows_the_editor_schema_location(tmp_path, root):
    text = (root / "scenarios" / "tiny.xml").read_text().replace(
        '<scenario format="1"', '<scenario xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
        'xsi:noNamespaceSchemaLocation="scenario.xsd" format="1"')
    text = text.replace("../grammars/", f"{root}/grammars/")
    (tmp_path / "s.xml").write_text(text)
    assert len(read_scenario(tmp_path / "s.xml").tasks) == 4


def test_a_generator_that_barely_fits_does_not_hang(tmp_path, root):
    text = (root / "tests" / "bad" / "scenario_too_many_tasks.xml").read_text()
    (tmp_path / "grammars").mkdir()
    (tmp_path / "grammars" / "disaster_rescue.bnf").write_text("")
    (tmp_path / "a" / "b").mkdir(parents=True)
    path = tmp_path / "a" / "b" / "s.xml"
    path.write_text(text.replace('generate="20000"', 'generate="10105"'))
    assert len({(t.x, t.y) for t in read_scenario(path).tasks}) == 10105


def test_a_task_type_without_leaves_is_a_warning(tmp_path, root, palette):
    text = (root / "scenarios" / "tiny.xml").read_text().replace('"Search"', '"Rescue"')
    (tmp_path / "s.xml").write_text(text.replace("../grammars/", f"{root}/grammars/"))
    warnings = check_file(tmp_path / "s.xml", palette)
    assert warnings == [f"{tmp_path / 's.xml'}: warning: task type 'Rescue' has no <IsRescue> or "
                        "<ExecuteRescue> in the node palette"]


@pytest.mark.parametrize("old, new, message", [
    ('<team>', '<teem>', "<teem>: unexpected element; expected one of <robot_type>, <team>, <robot>"),
    ('format="1"', 'format="2"', "<scenario> format: must be '1', got '2'"),
    ('speed="10"', 'speed="fast"', "<robot_type> speed: 'fast' is not a number"),
    ('order="priority"', 'order="best"', "<auction> order: 'best' is not one of 'priority', 'listed', 'global'"),
    ('<world width="20"', '<world wide="20"', "<world> has no attribute 'wide' (did you mean 'width'?)"),
])
def test_schema_messages_are_readable(tmp_path, root, old, new, message):
    text = (root / "scenarios" / "tiny.xml").read_text().replace("../grammars/", f"{root}/grammars/")
    text = text.replace(old, new, 1).replace("</team>", "</teem>" if new == "<teem>" else "</team>")
    (tmp_path / "s.xml").write_text(text)
    with pytest.raises(AbteError, match=re.escape(message)):
        read_scenario(tmp_path / "s.xml")


def test_evolution_settings_become_the_engines_config(tmp_path):
    from abte_dsl.ge.evolution import EvolutionConfig
    SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
    s = read_scenario(SCENARIOS / "disaster_rescue.xml")
    assert s.evolution == EvolutionConfig(population=100, generations=100, max_tree_depth=7, crossover="variable_onepoint",
                                          crossover_probability=0.75, mutation_probability=0.01, tournament_size=2,
                                          elite=1, seed=s.evolution.seed)
    text = (SCENARIOS / "tiny.xml").read_text().replace("<evolution ", '<evolution crossover="two_point" ')
    (tmp_path / "bad.xml").write_text(text)
    (tmp_path / "g.bnf").write_text(s.grammar.read_text())
    bad = re.sub(r'grammar="[^"]*"', 'grammar="g.bnf"', (tmp_path / "bad.xml").read_text())
    (tmp_path / "bad.xml").write_text(bad)
    with pytest.raises(AbteError, match="unknown crossover 'two_point'") as err:
        read_scenario(tmp_path / "bad.xml")
    assert err.value.pos.line > 1
