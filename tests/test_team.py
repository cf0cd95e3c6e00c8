"""A real team: one process per robot over the ZeroMQ bus on 127.0.0.1, every process reaped."""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

pytest.importorskip("zmq")

from abte_dsl.cli import main  # noqa: E402
from abte_dsl.pipeline import read_project  # noqa: E402
from abte_dsl.team.launch import commands, free_addresses, gather, read_parts, reap, start, write_hosts  # noqa: E402
from abte_dsl.world.scenario import read_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
TINY = str(ROOT / "scenarios" / "tiny.xml")


def mission(folder: Path, scenario=TINY) -> list[str]:
    """The options every robot of one mission takes: the team's keys (made in ``folder/keys`` once) and
    the mission's epoch."""
    from abte_dsl.command.keys import make_keys
    from abte_dsl.command.wire import new_epoch

    if not (folder / "keys").exists():
        make_keys(folder / "keys", [r.id for r in read_scenario(scenario).robots])
    return ["--keys", str(folder / "keys"), "--epoch", new_epoch().hex()]


def test_a_team_of_processes_allocates_and_measures_as_abte_run(tmp_path):
    runner = CliRunner()
    team = runner.invoke(main, ["team", TINY, "--out", str(tmp_path / "team"), "--no-images", "--json",
                                "--timeout", "60"])
    assert team.exit_code == 0, team.output
    run = runner.invoke(main, ["run", TINY, "--out", str(tmp_path / "run"), "--no-images", "--json"])
    assert json.loads(team.stdout) == json.loads(run.stdout)
    for name in ("allocation.json", "metrics.json", "robots/R1-1.xml", "robots/R4-1.xml"):
        assert (tmp_path / "team" / name).read_text() == (tmp_path / "run" / name).read_text(), name
    trace = lambda folder: sorted((tmp_path / folder / "trace.csv").read_text().splitlines())
    assert trace("team") == trace("run")  # the same records; merged by time, not in one world's tick order
    assert "R1-1: pid" in (tmp_path / "team" / "team.log").read_text()
    assert not list(tmp_path.glob(".team.team-*"))


def wait_for(path: Path, text: str, procs, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while not (path.exists() and text in path.read_text()):
        assert time.monotonic() < end, f"{path.name} never said {text!r}"
        assert all(p.poll() is None for p in procs.values()), "a robot ended early"
        time.sleep(0.05)


def test_a_robot_killed_mid_mission_has_its_tasks_reauctioned_and_done_once(tmp_path):
    scenario = read_scenario(TINY)
    team = [r.id for r in scenario.robots]
    write_hosts(tmp_path / "hosts", free_addresses(team))
    # R1-1 carries its mission out slowly (0.5 s per simulated second), so it can die in the middle of it
    lines = commands(TINY, tmp_path / "hosts", tmp_path, team, ["--deadline", "1", "--timeout", "60",
                                                                 *mission(tmp_path)], {"R1-1": ["--pace", "0.5"]})
    procs = start(lines, tmp_path)
    try:
        wait_for(tmp_path / "R1-1.log", "accomplished", procs)
        time.sleep(0.2)  # the heartbeat announcing it is on the wire (a robot killed sooner may lose it)
        os.kill(procs["R1-1"].pid, signal.SIGKILL)
        codes = reap(procs, 60.0)
    finally:
        reap(procs, 0.0)
    assert codes == {"R1-1": -signal.SIGKILL, "R4-1": 0}, (tmp_path / "R4-1.out").read_text()
    records = read_parts(tmp_path, scenario)
    assert set(records) == {"R4-1"}
    survivor = records["R4-1"]
    died = survivor["deaths"]["R1-1"]
    assert died["finished"] and died["left"], died  # killed after one task and before the last
    assert survivor["taken"] == {"A2": died["left"]}
    done_by_survivor = {t for t, s in survivor["task_states"].items() if s in ("accomplished", "timed_out")}
    assert set(died["left"]) <= done_by_survivor
    assert not done_by_survivor & set(died["finished"])  # nothing done twice
    assert done_by_survivor | set(died["finished"]) == {t.id for t in scenario.tasks}  # nothing lost
    result = gather(scenario, read_project((str(ROOT / "trees" / "nodes.xml"),), str(ROOT / "trees" / "command.xml")),
                    tmp_path, records)
    assert result.simulation.metrics.tasks_accomplished + result.simulation.metrics.tasks_timed_out == 4
    assert dict(result.simulation.tasks) == {t: s for t, s in {**survivor["task_states"], **died["finished"]}.items()}
    assert {r.id: r.stop for r in result.simulation.robots}["R1-1"] == "killed"


def run_alone(tmp_path, robot: str, options=()) -> dict:
    """One robot of tiny.xml by itself; its part."""
    scenario = read_scenario(TINY)
    if not (tmp_path / "hosts").exists():
        write_hosts(tmp_path / "hosts", free_addresses([r.id for r in scenario.robots]))
    lines = commands(TINY, tmp_path / "hosts", tmp_path, [robot],
                     ["--join-timeout", "1", "--deadline", "0.5", "--timeout", "60", *mission(tmp_path), *options])
    procs = start(lines, tmp_path)
    try:
        assert reap(procs, 60.0) == {robot: 0}, (tmp_path / f"{robot}.out").read_text()
    finally:
        reap(procs, 0.0)
    return read_parts(tmp_path, scenario)[robot]


def test_a_robot_that_never_starts_is_absent_and_one_that_starts_late_gets_nothing(tmp_path):
    chief = run_alone(tmp_path, "R1-1")
    assert chief["absent"] == ["R4-1"]
    assert [a["robot"]["id"] for a in chief["allocation"]["allocation"]] == ["R1-1"]  # sold to who was there
    assert set(chief["tasks"]) | {t["id"] for t in chief["allocation"]["unallocated"]} == {"T1", "T2", "T3", "T4"}
    late = run_alone(tmp_path, "R4-1")  # after the auction: no task list comes, it ends with nothing
    assert late["tasks"] == [] and late["allocation"] is None
    scenario = read_scenario(TINY)
    project = read_project((str(ROOT / "trees" / "nodes.xml"),), str(ROOT / "trees" / "command.xml"))
    result = gather(scenario, project, tmp_path, {"R1-1": chief})
    assert {r.id: r.stop for r in result.simulation.robots}["R4-1"] == "absent"


def test_an_address_off_this_machine_needs_remote(tmp_path):
    (tmp_path / "hosts").write_text("R1-1 tcp://10.1.2.3:5601\nR4-1 tcp://127.0.0.1:5602\n")
    result = CliRunner().invoke(main, ["robot", TINY, "--id", "R1-1", "--hosts", str(tmp_path / "hosts"),
                                       "--part", str(tmp_path)])
    assert result.exit_code == 2
    assert f"{tmp_path / 'hosts'}:1:1: bus address tcp://10.1.2.3:5601 is not on this machine" in result.output
    (tmp_path / "hosts").write_text("R1-1 tcp://127.0.0.1:5601\n")
    result = CliRunner().invoke(main, ["team", TINY, "--hosts", str(tmp_path / "hosts")])
    assert result.exit_code == 2 and "no address for R4-1" in result.output


def test_a_robot_without_its_key_or_the_mission_s_epoch_is_refused(tmp_path):
    write_hosts(tmp_path / "hosts", free_addresses(["R1-1", "R4-1"]))
    base = ["robot", TINY, "--id", "R1-1", "--hosts", str(tmp_path / "hosts"), "--part", str(tmp_path)]
    keys = mission(tmp_path)[:2]
    cases = [([], "--keys: no team keys (a robot talks only to its team: abte team keys DIR SCENARIO makes"),
             ([*keys, "--epoch", "12ab"], "--epoch: an epoch is 32 hex digits"),
             (keys, "--epoch: no mission epoch (every robot of one mission takes the same epoch"),
             ([*keys, "--epoch", "0" * 32], f"{tmp_path / 'keys' / 'R1-1.key_secret'}: secret key is readable by "
                                           "other users (mode 0644) (chmod 600")]
    for extra, message in cases:
        if extra == cases[-1][0]:
            (tmp_path / "keys" / "R1-1.key_secret").chmod(0o644)
        result = CliRunner().invoke(main, [*base, *extra])
        assert result.exit_code == 2 and message in result.output, (extra, result.output)
        assert "Traceback" not in result.output


def test_team_keys_makes_private_keys_for_robots_started_by_hand(tmp_path):
    import stat

    result = CliRunner().invoke(main, ["team", "keys", str(tmp_path / "k"), TINY])
    assert result.exit_code == 0, result.output
    assert "2 key pairs in" in result.stderr
    assert {stat.S_IMODE(p.stat().st_mode) for p in (tmp_path / "k").iterdir()} == {0o600}
    assert stat.S_IMODE((tmp_path / "k").stat().st_mode) == 0o700
    again = CliRunner().invoke(main, ["team", "keys", str(tmp_path / "k"), TINY])
    assert again.exit_code == 2 and "a key already exists here" in again.output
    printed = CliRunner().invoke(main, ["team", TINY, "--print", "--out", str(tmp_path / "o"), "--keys",
                                        str(tmp_path / "k")])
    assert printed.exit_code == 0, printed.output
    lines = printed.stdout.splitlines()
    epochs = {line.split("--epoch ")[1].split()[0] for line in lines}
    assert len(lines) == 2 and len(epochs) == 1 and all(f"--keys {tmp_path / 'k'}" in line for line in lines)
    assert "secret" not in printed.stdout  # the commands name the folder, never a key
