"""End to end on scenarios/tiny.xml: every output file exists and is valid, and one seed reproduces the run
byte for byte, serial or with two worker processes."""

from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from click.testing import CliRunner
from test_btxml import load_in_btcpp

from abte_dsl.bt import xml as btxml
from abte_dsl.cli import main

ROOT = Path(__file__).resolve().parent.parent
TINY = ROOT / "scenarios" / "tiny.xml"
SPEC_KEYS = {"energy_mean_pct", "energy_std_pct", "dissipation_pct", "coverage_pct", "tasks_accomplished",
             "tasks_total"}


def run_cli(*args: str):
    result = CliRunner().invoke(main, list(args))
    assert result.exit_code == 0, result.stderr + str(result.exception)
    return result


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "out"
    run_cli("run", str(TINY), "--out", str(out), "--seed", "3")
    return out


def test_every_output_exists_and_is_valid(serial, palette):
    robots = ["R1-1", "R4-1"]
    for robot in robots:
        xml = (serial / "robots" / f"{robot}.xml").read_text()
        doc = btxml.parse_tree(xml, palette=palette)
        assert {"Command", "ExecutionBehaviors"} <= set(doc.all_trees()) and "<TreeNodesModel>" in xml
        factory, tree = load_in_btcpp(xml, palette)
        tree.tick_once()
    metrics = json.loads((serial / "metrics.json").read_text())
    assert SPEC_KEYS <= set(metrics) and metrics["tasks_total"] == 4
    allocation = json.loads((serial / "allocation.json").read_text())
    assert [a["robot"]["id"] for a in allocation["allocation"]] == robots
    assert all({"id", "type", "x", "y"} <= set(t) for a in allocation["allocation"] for t in a["tasks"])
    assert (serial / "trace.csv").read_text().startswith("time,robot,node,status,event,kind,")
    assert (serial / "evolution.csv").read_text().startswith("robot,generation,best,")
    report = (serial / "report.html").read_text()
    assert "<svg" in report and all(h in report for h in ("<h2 id='results'>Results</h2>", "<h2 id='world'>World</h2>",
                                                          "<h2>Robots</h2>"))  # map: svg
    assert not list(serial.parent.glob(".*partial*"))


@pytest.mark.requires("dot")
def test_every_robot_is_drawn(serial):
    for robot in ["R1-1", "R4-1"]:
        assert ET.parse(serial / "robots" / f"{robot}.svg").getroot().tag.endswith("svg")
        png = (serial / "robots" / f"{robot}.png").read_bytes()
        assert png[:4] == b"\x89PNG" and int.from_bytes(png[16:20], "big") > 100
    assert (serial / "report.html").read_text().count("<svg") >= 3  # the map and both trees


def test_same_seed_same_bytes_with_two_workers(serial, tmp_path):
    out = tmp_path / "parallel"
    run_cli("run", str(TINY), "--out", str(out), "--seed", "3", "--workers", "2", "--no-images")
    for name in ("robots/R1-1.xml", "robots/R4-1.xml", "metrics.json", "allocation.json", "trace.csv"):
        assert (out / name).read_bytes() == (serial / name).read_bytes(), name
    assert without_seconds(out / "evolution.csv") == without_seconds(serial / "evolution.csv")


def test_same_seed_same_bytes_on_a_dask_cluster(serial, tmp_path):
    """The robots' evolutions on a real two-process LocalCluster, made by ``--scheduler local:2`` and
    reached at its address by ``--scheduler ADDR``: every file is the local run's, but for wall times."""
    from dask.distributed import LocalCluster

    local = tmp_path / "local"
    run_cli("run", str(TINY), "--out", str(local), "--seed", "3", "--scheduler", "local:2", "--no-images")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = tmp_path / "remote"
        run_cli("run", str(TINY), "--out", str(remote), "--seed", "3", "--scheduler", cluster.scheduler_address,
                "--no-images")
    for out in (local, remote):
        for name in ("robots/R1-1.xml", "robots/R4-1.xml", "metrics.json", "allocation.json", "trace.csv"):
            assert (out / name).read_bytes() == (serial / name).read_bytes(), name
        assert without_seconds(out / "evolution.csv") == without_seconds(serial / "evolution.csv")


@pytest.mark.parametrize("scheduler, message", [
    ("local:0", "--scheduler: 'local:0' is not a local cluster"),
    ("local:two", "--scheduler: 'local:two' is not a local cluster"),
    ("tcp://127.0.0.1:0x", "--scheduler: 'tcp://127.0.0.1:0x' is not a Dask scheduler address")])
def test_a_bad_scheduler_is_refused_before_any_work(tmp_path, scheduler, message):
    result = CliRunner().invoke(main, ["run", str(TINY), "--out", str(tmp_path / "out"), "--scheduler", scheduler])
    assert result.exit_code == 2 and message in result.stderr and not (tmp_path / "out").exists()


def without_seconds(path: Path) -> list[list[str]]:
    """evolution.csv without its wall-time column, the one value that differs between runs."""
    import csv
    rows = list(csv.reader(path.open()))
    drop = rows[0].index("seconds")
    return [row[:drop] + row[drop + 1:] for row in rows]


def test_json_metrics_on_stdout_in_a_real_process(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "abte_dsl", "run", str(TINY), "--out", str(tmp_path / "o"),
                           "--json", "--no-images"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert SPEC_KEYS <= set(json.loads(proc.stdout))


def test_a_failed_run_leaves_the_previous_output(serial, tmp_path):
    out = tmp_path / "keep"
    run_cli("run", str(TINY), "--out", str(out), "--no-images")
    before = (out / "metrics.json").read_bytes()
    bad = CliRunner().invoke(main, ["run", str(ROOT / "tests" / "bad" / "scenario_zero_energy.xml"), "--out", str(out)])
    assert bad.exit_code == 2 and (out / "metrics.json").read_bytes() == before


def test_auction_and_evolve_commands(tmp_path):
    table = run_cli("auction", str(TINY))
    assert "R1-1" in table.stdout and "priority" in table.stdout
    data = json.loads(run_cli("auction", str(TINY), "--json", "--order", "listed").stdout)
    assert data["order"] == "listed" and {a["robot"]["id"] for a in data["allocation"]} == {"R1-1", "R4-1"}
    evolved = run_cli("evolve", str(TINY), "--robot", "R1-1", "-o", str(tmp_path / "sub.xml"),
                      "--stats", str(tmp_path / "stats.csv"))
    assert "fitness" in evolved.stderr and (tmp_path / "stats.csv").read_text().startswith("generation,")
    spliced = run_cli("splice", str(ROOT / "trees" / "command.xml"), str(tmp_path / "sub.xml"))
    assert "<SubTree ID=\"ExecutionBehaviors\"/>" in spliced.stdout


def test_simulating_the_written_trees_gives_the_run_metrics(serial):
    result = run_cli("simulate", str(TINY), "--trees", str(serial / "robots"), "--allocation",
                     str(serial / "allocation.json"), "--json")
    again = json.loads(result.stdout)["metrics"]
    written = json.loads((serial / "metrics.json").read_text())
    assert again == {k: written[k] for k in again}


def test_without_graphviz_the_run_writes_dot_sources(tmp_path, monkeypatch):
    # Hides `dot` from PATH to stand for a machine without graphviz; the rest of the run is real.
    import shutil as sh
    python_dir = str(Path(sys.executable).parent)
    monkeypatch.setenv("PATH", python_dir)
    assert sh.which("dot") is None
    result = CliRunner().invoke(main, ["run", str(TINY), "--out", str(tmp_path / "o")])
    assert result.exit_code == 0 and "apt-get install graphviz" in result.stderr
    assert (tmp_path / "o" / "robots" / "R1-1.dot").read_text().startswith("digraph")
    assert not list((tmp_path / "o" / "robots").glob("*.svg"))


def test_abte_run_in_the_real_btcpp_gives_the_same_metrics(tmp_path):
    options = ["--no-images", "--json"]
    ours = json.loads(run_cli("run", str(TINY), "--out", str(tmp_path / "ours"), *options).stdout)
    btcpp = json.loads(run_cli("run", str(TINY), "--out", str(tmp_path / "b"), "--runtime", "btcpp", *options).stdout)
    assert {k: btcpp[k] for k in SPEC_KEYS | {"robots"}} == {k: ours[k] for k in SPEC_KEYS | {"robots"}}


def test_the_evolved_paper_world_runs_the_same_in_btcpp():
    from abte_dsl import pipeline
    from abte_dsl.bt.splice import SLOT
    from abte_dsl.world.options import Runtime, SimulationOptions
    from abte_dsl.world.scenario import read_scenario
    from abte_dsl.world.simulate import simulate

    project = pipeline.read_project((str(ROOT / "trees" / "nodes.xml"),), str(ROOT / "trees" / "command.xml"))
    scenario = read_scenario(ROOT / "scenarios" / "disaster_rescue.xml", groups=1)
    ours = pipeline.run(scenario, project, pipeline.RunOptions(workers=2))
    trees = {rid: doc.tree(SLOT) for rid, doc in ours.trees.items()}
    btcpp = simulate(scenario, trees, ours.allocation.plan(), palette=project.palette,
                      options=SimulationOptions(Runtime.BTCPP))
    assert btcpp.metrics == ours.simulation.metrics and btcpp.robots == ours.simulation.robots
    assert ours.simulation.metrics.tasks_accomplished > 0


@pytest.mark.parametrize("method", ["greedy", "team-ge"])
def test_baselines_write_the_same_outputs(method, tmp_path, palette):
    out = tmp_path / method
    run_cli("run", str(TINY), "--out", str(out), "--method", method, "--no-images")
    for robot in ("R1-1", "R4-1"):
        load_in_btcpp((out / "robots" / f"{robot}.xml").read_text(), palette)
    assert SPEC_KEYS <= set(json.loads((out / "metrics.json").read_text()))
    allocation = json.loads((out / "allocation.json").read_text())
    executed = [t["id"] for a in allocation["allocation"] for t in a["tasks"]]
    assert allocation["order"] == "claimed" and len(executed) == len(set(executed))
    rows = (out / "evolution.csv").read_text().splitlines()
    assert (len(rows) > 1) == (method == "team-ge") and all(r.startswith("team,") for r in rows[1:])


def test_an_interrupted_run_says_so_and_writes_nothing(tmp_path, monkeypatch):
    # Stands in for Ctrl-C during the write: the drawing step raises KeyboardInterrupt.
    from abte_dsl import report

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(report, "draw", interrupted)
    out = tmp_path / "o"
    result = CliRunner().invoke(main, ["run", str(TINY), "--out", str(out)])
    assert result.exit_code == 130 and "interrupted: nothing was written" in result.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_run_warns_of_a_walled_in_task_once_as_check_does(tmp_path):
    # T2 at (16, 16) is walled in by four obstacles: check warns of it, and run says the same before it runs.
    walls = "".join(f'<obstacle x_min="{a}" x_max="{b}" y_min="{c}" y_max="{d}"/>'
                    for a, b, c, d in ((15, 17, 15, 15), (15, 17, 17, 17), (15, 15, 16, 16), (17, 17, 16, 16)))
    text = TINY.read_text().replace("../grammars/", f"{ROOT}/grammars/").replace("</world>", walls + "</world>")
    (tmp_path / "s.xml").write_text(text)
    (tmp_path / "trees").symlink_to(ROOT / "trees")
    checked = CliRunner().invoke(main, ["check", str(tmp_path / "s.xml")])
    warning = next(line for line in checked.stderr.splitlines() if "walled in" in line)
    assert checked.exit_code == 0 and warning.startswith(f"{tmp_path / 's.xml'}:28:5: warning: task 'T2'")
    ran = run_cli("run", str(tmp_path / "s.xml"), "--out", str(tmp_path / "out"), "--no-images", "--json")
    assert ran.stderr.splitlines()[0] == warning and ran.stderr.count("walled in") == 1  # once, before the run
    metrics = json.loads(ran.stdout)
    assert metrics["tasks_accomplished"] < metrics["tasks_total"]


# ------------------------------------------------------------------------------------------ the options

@pytest.fixture(scope="module")
def tiny_project():
    from abte_dsl import pipeline
    from abte_dsl.world.scenario import read_scenario

    trees = ROOT / "trees"
    project = pipeline.read_project((str(trees / "nodes.xml"),), str(trees / "command.xml"), str(trees / "greedy.xml"))
    return read_scenario(TINY), project


@pytest.mark.parametrize("method", ["abte", "greedy", "geese"])
def test_the_simulation_options_reach_every_method(tiny_project, method):
    """One record goes from RunOptions to simulate as it is: no trace asked, none recorded."""
    from abte_dsl.pipeline import RunOptions, run
    from abte_dsl.world.options import SimulationOptions

    scenario, project = tiny_project
    quiet = run(scenario, project, RunOptions(method, simulation=SimulationOptions(trace=False)))
    traced = run(scenario, project, RunOptions(method))
    assert quiet.method == method and quiet.simulation.trace == () and traced.simulation.trace
    assert quiet.simulation.metrics == traced.simulation.metrics


def test_an_unknown_method_is_refused_before_any_work(tmp_path):
    """A method that is neither built in nor a plugin's: the run stops before the auction, with a hint
    (RunOptions cannot tell: a plugin's method is known once the scenario's plugins are)."""
    import abte_dsl as abte

    scenario = abte.read_scenario(ROOT / "scenarios" / "tiny.xml")
    project = abte.read_project((str(ROOT / "trees" / "nodes.xml"),), str(ROOT / "trees" / "command.xml"))
    with pytest.raises(abte.AbteError, match=r"unknown method 'abtee' \(did you mean 'abte'\?\)"):
        abte.run(scenario, project, abte.RunOptions(method="abtee"))


@pytest.mark.parametrize("make, message", [
    (lambda o: o.RunOptions(order="random"), "unknown auction order 'random' (one of priority, listed, global, insertion)"),
    (lambda o: o.RunOptions(workers=0), "0 workers (evolve robots in 1 process or more)"),
    (lambda o: o.SimulationOptions(runtime="btcp"), "unknown runtime 'btcp' (did you mean 'btcpp'?)"),
    (lambda o: o.SimulationOptions(tick_delay=-1), "tick delay -1 is negative (pause 0 seconds or more)"),
])
def test_bad_options_are_refused_when_made(make, message):
    import abte_dsl
    from abte_dsl.errors import AbteError

    with pytest.raises(AbteError) as err:
        make(abte_dsl)
    assert message in str(err.value)


def test_options_take_the_vocabulary_as_plain_strings():
    from abte_dsl import Method, Order, RunOptions, Runtime, SimulationOptions

    assert RunOptions("greedy", order="listed") == RunOptions(Method.GREEDY, order=Order.LISTED)
    assert RunOptions("geese").method is Method.GEESE and SimulationOptions("btcpp").runtime is Runtime.BTCPP
