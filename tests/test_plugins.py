"""Plugins: leaves, world elements, fitness terms and methods from outside the package, found the ways a
user installs them, and run by every stage: the scenario reader, both runtimes, the GE's fitness (fast
path included), the pipeline and the command line. ``tests/plugins/abte_beacons.py`` is a plugin made
for these tests; ``examples/charging`` is the shipped example."""

from __future__ import annotations

import json
import os
import pickle
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
from click.testing import CliRunner

import abte_dsl as abte
from abte_dsl.cli import main
from abte_dsl.plugins import ENTRY_POINTS, PluginError, installed_plugins

ROOT = Path(__file__).resolve().parent.parent
PLUGINS = ROOT / "tests" / "plugins"
CHARGING = ROOT / "examples" / "charging"
BEACONS = PLUGINS / "beacons.xml"


@pytest.fixture
def beacons(monkeypatch):
    """The test plugin, importable as ``abte_beacons``."""
    monkeypatch.syspath_prepend(str(PLUGINS))
    return abte.load_plugin("abte_beacons")


@pytest.fixture
def charging(monkeypatch):
    monkeypatch.syspath_prepend(str(CHARGING))
    return abte.load_plugin("abte_charging")


def env_with(*folders: Path) -> dict:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(map(str, folders))}


# ------------------------------------------------------------------------------------------ the records

@pytest.mark.parametrize("make, message", [
    (lambda: abte.Action("Sequence", lambda r, w: None), "leaf 'Sequence' is a BT.CPP built-in"),
    (lambda: abte.Action("Go Now", lambda r, w: None), "leaf name 'Go Now' contains forbidden character(s) space"),
    (lambda: abte.Action("Go", lambda r, w: None, ports=(abte.Port("out", "output"),)),
     "port 'out' of leaf 'Go' is an output port"),
    (lambda: abte.Action("Go", lambda r, w: None, on_halted=print), "leaf 'Go' has on_halted but no on_running"),
    (lambda: abte.Condition("Near", lambda r, w: None, on_running=print), "condition 'Near' has on_running"),
    (lambda: abte.Plugin("Charging"), "plugin name 'Charging' is not a lowercase word"),
    (lambda: abte.Plugin("x", leaves=("Charge",)), "plugin 'x' lists 'Charge' among its leafs"),
    (lambda: abte.Baseline("a b", print), "method name 'a b' is not a lowercase word"),
    (lambda: abte.Element("2x", print, ""), "element tag '2x' is not an XML name"),
])
def test_bad_records_are_refused_when_made(make, message):
    with pytest.raises(abte.AbteError) as err:
        make()
    assert message in str(err.value)


def test_two_plugins_that_define_one_leaf_are_refused():
    leaf = abte.Action("Charge", lambda robot, world: abte.Status.SUCCESS)
    with pytest.raises(PluginError, match="leaf 'Charge' is defined by two plugins: 'one' and 'two'"):
        abte.Plugins((abte.Plugin("one", leaves=(leaf,)), abte.Plugin("two", leaves=(leaf,))))


def test_a_plugin_leaf_may_not_replace_a_world_leaf():
    plugin = abte.Plugin("sly", leaves=(abte.Action("GetTasks", lambda robot, world: abte.Status.SUCCESS),))
    scenario = abte.read_scenario(ROOT / "scenarios" / "tiny.xml", plugins=abte.Plugins((plugin,)))
    with pytest.raises(PluginError, match="leaf 'GetTasks' of plugin 'sly' is a Disaster Rescue leaf"):
        abte.simulate(scenario, {})


# ------------------------------------------------------------------------------------------ finding them

def test_a_plugin_is_loaded_by_module_or_attribute(beacons):
    assert beacons.name == "beacons" and beacons.source == "abte_beacons:plugin"
    assert abte.load_plugin("abte_beacons:plugin") == beacons


@pytest.mark.parametrize("reference, message", [
    ("no_such_module", "cannot import plugin module 'no_such_module': No module named 'no_such_module'"),
    ("abte_beacons:nothing", "'abte_beacons' has no Plugin named 'nothing'"),
    ("abte_beacons:LIT", "'abte_beacons' has no Plugin named 'LIT'"),
    ("broken_plugin", "plugin module 'broken_plugin' failed to import: ZeroDivisionError: division by zero"),
])
def test_a_plugin_that_cannot_be_loaded_says_why(beacons, tmp_path, monkeypatch, reference, message):
    (tmp_path / "broken_plugin.py").write_text("1 / 0\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(PluginError) as err:
        abte.load_plugin(reference, abte.Position("--plugin"))
    assert str(err.value).startswith(f"--plugin: {message}")


def installed_package(folder: Path, value: str, name: str = "beacons") -> None:
    """What ``pip install`` leaves for a plugin package: a dist-info folder with its entry point."""
    info = folder / "abte_beacons_pkg-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: abte-beacons-pkg\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(f"[{ENTRY_POINTS}]\n{name} = {value}\n")


def test_installed_plugins_are_found_through_their_entry_points(beacons, tmp_path, monkeypatch):
    installed_package(tmp_path, "abte_beacons:plugin")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert [p.name for p in installed_plugins()] == ["beacons"]
    assert abte.Plugins.installed(environ={}).names() == ("beacons",)


def test_no_entry_point_of_the_group_costs_no_metadata_import(tmp_path, monkeypatch):
    """The quick look that spares a command importlib.metadata sees exactly what it would find."""
    from abte_dsl.plugins import _declared

    other = tmp_path / "other-1.0.dist-info"
    other.mkdir()
    (other / "entry_points.txt").write_text("[console_scripts]\nother = other:main\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert not _declared() and installed_plugins() == ()
    (other / "entry_points.txt").write_text(f"[{ENTRY_POINTS}]\nbeacons = abte_beacons:plugin\n")
    assert _declared()


def test_an_entry_point_must_be_named_as_its_plugin(beacons, tmp_path, monkeypatch):
    installed_package(tmp_path, "abte_beacons:plugin", name="lights")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(PluginError, match="the entry point names plugin 'lights' but loads plugin 'beacons'"):
        installed_plugins()


def test_the_environment_and_the_command_line_add_plugins(beacons, charging):
    both = abte.Plugins.installed(["abte_charging"], environ={"ABTE_PLUGINS": "abte_beacons, abte_charging"})
    assert both.names() == ("beacons", "charging")  # a module named twice loads once
    with pytest.raises(PluginError, match="^ABTE_PLUGINS: cannot import plugin module 'nowhere'"):
        abte.Plugins.installed(environ={"ABTE_PLUGINS": "nowhere"})


def test_a_loaded_plugin_pickles_as_its_reference(beacons):
    """A worker process imports the plugin again instead of receiving its functions."""
    data = pickle.dumps(beacons)
    assert b"abte_beacons:plugin" in data and b"read_beacon" not in data
    assert pickle.loads(data) == beacons
    scenario = abte.read_scenario(BEACONS, plugins=abte.Plugins((beacons,)))
    assert pickle.loads(pickle.dumps(scenario)) == scenario


# ------------------------------------------------------------------------------------------ scenarios

def test_a_scenario_reads_its_plugins_elements_and_terms(beacons):
    scenario = abte.read_scenario(BEACONS, plugins=abte.Plugins((beacons,)))
    assert scenario.plugins.names() == ("beacons",)
    assert [type(b).__name__ for b in scenario.records("beacon")] == ["Beacon", "Beacon"]
    assert [(b.x, b.y) for b in scenario.records("beacon")] == [(2, 10), (16, 16)]
    assert scenario.fitness.terms == (("unlit", 100.0),)


def test_a_scenario_finds_the_installed_plugin_it_names(beacons, tmp_path, monkeypatch):
    installed_package(tmp_path, "abte_beacons:plugin")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert abte.read_scenario(BEACONS).plugins.names() == ("beacons",)


def bad_scenario(tmp_path: Path, old: str, new: str) -> Path:
    text = BEACONS.read_text()
    assert old in text
    path = tmp_path / "s.xml"
    path.write_text(text.replace(old, new).replace("../../grammars", str(ROOT / "grammars")))
    return path


@pytest.mark.parametrize("old, new, message", [
    ('plugins="beacons"', 'plugins="beakons"', "s.xml:4:37: plugin 'beakons' is not installed (did you mean "
                                                "'beacons'? pip install the plugin's package, or name its module "
                                                "with --plugin MODULE)"),
    ('plugins="beacons"', "", "s.xml:8:5: <beacon>: unexpected element (no element of the format or of the "
                              "scenario's plugins; a plugin's element needs the plugin named: <scenario "
                              'plugins="…">)'),
    ('<beacon x="2" y="10"/>', '<beacon x="2" y="10" z="1"/>', "s.xml:8:26: <beacon> has no attribute 'z' "
                                                              "(its attributes are x, y)"),
    ('<beacon x="2" y="10"/>', '<beacon x="9" y="10"/>', "s.xml:8:5: beacon at (9, 10) lies inside the obstacle "
                                                        "x 8..10, y 6..14"),
    ('<term name="unlit"', '<term name="unlt"', "s.xml:36:11: unknown fitness term 'unlt' (did you mean 'unlit'?)"),
])
def test_bad_plugin_input_in_a_scenario_is_reported_where_it_stands(beacons, tmp_path, old, new, message):
    with pytest.raises(abte.AbteError) as err:
        abte.read_scenario(bad_scenario(tmp_path, old, new), plugins=abte.Plugins((beacons,)))
    assert str(err.value).startswith(str(tmp_path / message))


def test_a_term_of_a_plugin_the_scenario_does_not_name_is_refused_with_a_hint(beacons, tmp_path):
    tiny = (ROOT / "scenarios" / "tiny.xml").read_text().replace("../grammars", str(ROOT / "grammars"))
    path = tmp_path / "t.xml"
    path.write_text(tiny.replace('unfinished_penalty="10000"/>', 'unfinished_penalty="10000"><term name="unlit" '
                                 'weight="1"/></fitness>'))
    with pytest.raises(abte.AbteError, match=r"unknown fitness term 'unlit' \(name its plugin: <scenario "
                                             r'plugins="beacons">\)'):
        abte.read_scenario(path, plugins=abte.Plugins((beacons,)))


def test_a_plugin_reader_that_fails_is_reported_at_its_element(beacons, tmp_path, monkeypatch):
    broken = abte.Plugin("beacons", elements=(abte.Element("beacon", lambda elem, reader: 1 / 0,
                                                           beacons.elements[0].schema),), terms=beacons.terms)
    with pytest.raises(abte.AbteError, match=r"s.xml:8:5: plugin 'beacons' cannot read <beacon>: ZeroDivisionError"):
        abte.read_scenario(bad_scenario(tmp_path, "x", "x"), plugins=abte.Plugins((broken,)))


@pytest.mark.parametrize("schema, message", [
    ("<xs:element name='beacon'", "the schema of <beacon> is not XML"),
    ("<xs:element name='other'/>", 'the schema of <beacon> declares no <xs:element name="beacon">'),
    ("<xs:element name='beacon' type='xs:nothing'/>", "the schema of plugin 'beacons' is not a valid XSD"),
])
def test_a_broken_plugin_schema_is_the_plugin_s_error(beacons, tmp_path, schema, message):
    broken = abte.Plugin("beacons", elements=(abte.Element("beacon", print, schema),))
    with pytest.raises(PluginError, match=message):
        abte.read_scenario(BEACONS, plugins=abte.Plugins((broken,)))


# ------------------------------------------------------------------------------------------ the world

def beacon_world(beacons):
    scenario = abte.read_scenario(BEACONS, plugins=abte.Plugins((beacons,)))
    palette = abte.BUILTINS | abte.read_palette(ROOT / "trees" / "nodes.xml") | scenario.plugins.models()
    return scenario, palette


LIGHT_THEN_WORK = ("<Fallback><Sequence><Inverter><BeaconLit/></Inverter><LightBeacon/></Sequence>"
                   "<Sequence><GetTasks/><Fallback><MoveToTask/><AvoidObstacle/></Fallback>"
                   "<ExecuteSearch/></Sequence></Fallback>")


def test_a_plugin_s_leaves_run_alike_in_both_runtimes(beacons):
    scenario, palette = beacon_world(beacons)
    tree = abte.parse_fragment(LIGHT_THEN_WORK, palette)
    plan = {"R4-1": ["T2"]}
    ours = abte.simulate(scenario, {"R4-1": tree}, plan, palette=palette)
    theirs = abte.simulate(scenario, {"R4-1": tree}, plan, palette=palette,
                           options=abte.SimulationOptions(abte.Runtime.BTCPP))
    assert ours.metrics == theirs.metrics and ours.robots == theirs.robots
    kinds = [e.kind.value for e in ours.events()]
    assert kinds[:2] == ["lit", "select"] and "accomplish" in kinds
    assert [e for e in ours.events() if e.kind.value == "lit"] == [e for e in theirs.events() if e.kind.value == "lit"]


def test_the_fitness_fast_path_sees_a_tick_that_only_changed_an_element_state(beacons):
    """Lighting the beacon changes nothing of the robot: only the state's mark tells the GE's fast path
    (a fused program whose unchanging ticks are fast-forwarded) that the next tick differs. It scores
    what the queued event loop of a traced simulation does, and a state whose mark hides the change
    makes the fast path stop early, which shows the mark is what it relies on."""
    scenario, palette = beacon_world(beacons)
    fitness = abte.Fitness(scenario, "R4-1", ["T2"], palette=palette)
    fast = fitness.evaluate_phenotype(LIGHT_THEN_WORK)
    sim = abte.simulate(scenario, {"R4-1": abte.parse_fragment(LIGHT_THEN_WORK, palette)}, {"R4-1": ["T2"]},
                        palette=palette)
    robot = next(r for r in sim.robots if r.id == "R4-1")
    assert (fast.finished, fast.distance, fast.time) == (1, robot.distance, robot.clock) and fast.finished == 1

    class Hidden(type(fitness._world.states["beacon"])):
        def mark(self):
            return None

    blind = abte.Plugin("beacons", leaves=beacons.leaves,
                        elements=(abte.Element("beacon", beacons.elements[0].read, beacons.elements[0].schema,
                                               state=Hidden),), terms=beacons.terms)
    hidden = abte.read_scenario(BEACONS, plugins=abte.Plugins((blind,)))
    assert abte.Fitness(hidden, "R4-1", ["T2"], palette=palette).evaluate_phenotype(LIGHT_THEN_WORK).finished == 0


def test_a_term_weighs_into_the_fitness(beacons):
    scenario, palette = beacon_world(beacons)
    with_term = abte.Fitness(scenario, "R4-1", ["T2"], palette=palette)
    plain = abte.Fitness(scenario, "R4-1", ["T2"], palette=palette, config=replace(scenario.fitness, terms=()))
    # the start's beacon is lit, the one at T2 is not: one unlit beacon, weight 100
    assert with_term(LIGHT_THEN_WORK) == pytest.approx(plain(LIGHT_THEN_WORK) + 100)
    assert with_term.evaluate_phenotype(LIGHT_THEN_WORK).fitness == pytest.approx(with_term(LIGHT_THEN_WORK))


def test_a_stateful_leaf_with_ports_runs_alike_in_both_runtimes(beacons):
    scenario, palette = beacon_world(beacons)
    tree = abte.parse_fragment('<Sequence><Wait until="4"/><Stamp word="done" times="3" loud="true"/>'
                               '<Stamp/></Sequence>', palette)
    runs = [abte.simulate(scenario, {"R1-1": tree}, {"R1-1": ["T1"]}, palette=palette,
                          options=abte.SimulationOptions(runtime, trace=True)) for runtime in abte.Runtime]
    stamps = [[(e.time, e.cause) for e in run.events() if e.kind.value == "stamp"] for run in runs]
    assert stamps[0] == stamps[1] and stamps[0][:2] == [(4.0, "done x3!"), (4.0, "hello x1")]
    assert runs[0].robots == runs[1].robots


@pytest.mark.parametrize("node, message", [
    ('<Stamp times="{n}"/>', "port 'times' of <Stamp> names the blackboard entry {n} (a world leaf's ports take "
                             "literal values)"),
    ('<Stamp times="many"/>', "port 'times' of <Stamp>: can't convert string [many] to integer"),
])
def test_bad_port_values_of_a_plugin_leaf_are_refused_at_load(beacons, node, message):
    scenario, palette = beacon_world(beacons)
    for runtime in abte.Runtime:
        with pytest.raises(abte.AbteError) as err:
            abte.simulate(scenario, {"R1-1": abte.parse_fragment(node, palette)}, {"R1-1": ["T1"]}, palette=palette,
                          options=abte.SimulationOptions(runtime))
        assert message in str(err.value)


def test_every_tree_file_written_lists_the_plugins_leaves(beacons):
    """Groot2 offers a plugin's leaves: the TreeNodesModel names them even where no tree uses them, and
    the file still loads in BT.CPP."""
    from test_btxml import load_in_btcpp

    _, palette = beacon_world(beacons)
    text = abte.to_xml(abte.parse_tree('<root BTCPP_format="4"><BehaviorTree ID="T"><GetTasks/></BehaviorTree>'
                                       "</root>", palette=palette), palette)
    for leaf in ('<Action ID="LightBeacon">', '<Condition ID="BeaconLit">', '<Action ID="Stamp">',
                 '<input_port name="times" type="int" default="1"/>'):
        assert leaf in text
    load_in_btcpp(text, palette)


# ------------------------------------------------------------------------------------------ the command line

def invoke(*args, env=None):
    return CliRunner().invoke(main, [str(a) for a in args], env=env)


def test_the_command_line_knows_a_plugin_s_leaves_only_when_it_is_loaded(beacons, tmp_path):
    tree = tmp_path / "t.xml"
    tree.write_text('<root BTCPP_format="4"><BehaviorTree ID="T"><Sequence><BeaconLit/><LightBeacon/></Sequence>'
                    "</BehaviorTree></root>")
    bare = invoke("check", tree)
    assert bare.exit_code == 2 and "unknown node <BeaconLit>" in bare.output
    assert invoke("--plugin", "abte_beacons", "check", tree).exit_code == 0
    assert invoke("check", tree, env={"ABTE_PLUGINS": "abte_beacons"}).exit_code == 0
    formatted = invoke("--plugin", "abte_beacons", "fmt", tree)
    assert '<Action ID="Wait">' in formatted.output and formatted.exit_code == 0


def test_a_plugin_that_cannot_be_loaded_is_a_clear_error_on_the_command_line(tmp_path):
    result = invoke("--plugin", "no_such_plugin", "check", ROOT / "scenarios" / "tiny.xml")
    assert result.exit_code == 2
    assert result.output.startswith("--plugin: cannot import plugin module 'no_such_plugin'")
    assert "Traceback" not in result.output


def test_methods_of_a_plugin_run_from_the_command_line(beacons, tmp_path):
    bad = invoke("--plugin", "abte_beacons", "run", BEACONS, "--method", "idel", "--out", tmp_path / "o")
    assert bad.exit_code == 2 and "unknown method 'idel' (did you mean idle?)" in bad.output
    ran = invoke("--plugin", "abte_beacons", "run", BEACONS, "--method", "idle", "--no-images", "--json",
                 "--out", tmp_path / "o")
    assert ran.exit_code == 0, ran.output
    assert json.loads(ran.output[ran.output.index("{"):])["tasks_accomplished"] == 0
    sweep = invoke("--plugin", "abte_beacons", "experiment", "coverage-vs-tasks", "--scenario", BEACONS,
                   "--methods", "idle", "--tasks-range", "4", "--out", tmp_path / "x")
    assert sweep.exit_code == 0, sweep.output
    assert "idle,4,3,1," in (tmp_path / "x" / "results.csv").read_text()  # the figure's 3 groups


# ------------------------------------------------------------------------------------------ the example

def charging_run(out: Path, *options: str, env: dict | None = None, plugin: bool = True) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", "abte_dsl", *(["--plugin", "abte_charging"] if plugin else []), "run",
               str(CHARGING / "scenarios" / "charging.xml"), "--no-images", "--json", "--out", str(out), *options]
    return subprocess.run(command, capture_output=True, text=True, env=env or env_with(CHARGING), cwd=ROOT,
                          timeout=600)


def test_the_charging_example_runs_alike_in_both_runtimes(tmp_path):
    """The shipped example, unchanged abte_dsl: its scenario runs with its method in our runtime and in
    BT.CPP with the same metrics; the robots charge, and their files list the plugin's leaves."""
    runs = {runtime: charging_run(tmp_path / runtime, "--method", "abte-charging", "--runtime", runtime,
                                  "--workers", "2") for runtime in ("ours", "btcpp")}
    for run in runs.values():
        assert run.returncode == 0, run.stderr
    metrics = {runtime: json.loads(run.stdout) for runtime, run in runs.items()}
    assert metrics["ours"] == metrics["btcpp"]
    assert metrics["ours"]["tasks_accomplished"] == metrics["ours"]["tasks_total"] == 40
    trace = (tmp_path / "ours" / "trace.csv").read_text()
    assert ',Charge,SUCCESS,"charges to 6000 at (' in trace and ",charge," in trace
    for robot in (tmp_path / "ours" / "robots").glob("*.xml"):
        text = robot.read_text()
        assert '<Action ID="Charge">' in text and '<Condition ID="BatteryLow">' in text


def test_the_charging_example_installs_with_pip_and_is_found_by_its_entry_point(tmp_path):
    """pip installs the example package (no network: no build isolation, no dependencies); with it on
    the path, abte finds the plugin through its entry point, no --plugin given."""
    import shutil

    source, target = tmp_path / "charging", tmp_path / "site"  # a copy: pip leaves build files beside the source
    shutil.copytree(CHARGING, source)
    pip = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation",
                          "--target", str(target), str(source)], capture_output=True, text=True, timeout=300,
                         cwd=tmp_path)
    if pip.returncode != 0 and "setuptools" in pip.stderr:
        pytest.skip(f"no setuptools to build the example with: {pip.stderr.strip()[-200:]}")
    assert pip.returncode == 0, pip.stderr
    assert (target / "abte_charging" / "charger.xsd").is_file()
    run = charging_run(tmp_path / "o", "--groups", "1", "--tasks", "8", env=env_with(target), plugin=False)
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["tasks_total"] == 8


def test_the_charging_scenario_needs_its_plugin(tmp_path):
    run = charging_run(tmp_path / "o", plugin=False, env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"})
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert "charging.xml:6:38: plugin 'charging' is not installed" in run.stderr
    assert not (tmp_path / "o").exists()


def test_the_charging_example_checks_with_its_plugin(charging):
    result = invoke("--plugin", "abte_charging", "check", CHARGING / "scenarios" / "charging.xml",
                    CHARGING / "grammars" / "charging.bnf")
    assert result.exit_code == 0, result.output
    sample = invoke("--plugin", "abte_charging", "grammar", "check", CHARGING / "grammars" / "charging.bnf",
                    "--samples", "50")
    assert sample.exit_code == 0, sample.output


def test_the_example_uses_the_public_api_only():
    """Everything the example plugin takes from abte_dsl is a name of ``abte_dsl.__all__``."""
    used = set()
    for module in (CHARGING / "abte_charging").glob("*.py"):
        source = module.read_text()
        assert not re.search(r"abte_dsl\.\w", source), module.name
        used |= set(re.findall(r"\babte\.(\w+)", source))
        used |= {n.strip() for line in re.findall(r"^from abte_dsl import (.*)$", source, re.M) for n in line.split(",")}
    assert used and used <= set(abte.__all__), used - set(abte.__all__)


def test_a_team_s_robots_load_the_plugins_of_its_command_line(beacons, tmp_path):
    result = invoke("--plugin", "abte_beacons", "team", BEACONS, "--print", "--out", tmp_path / "t")
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert len(lines) == 2 and all(line.startswith("abte --plugin abte_beacons robot ") for line in lines)
