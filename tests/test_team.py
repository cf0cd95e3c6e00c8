"""A real team: one process per robot over the ZeroMQ bus on 127.0.0.1, every process reaped."""

from __future__ import annotations

import dataclasses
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
MAX_LOG_BYTES = 16 * 1024  # what a robot's log may grow to, under any attack or fault (under 1 KB without one)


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
    lines = commands(TINY, tmp_path / "hosts", tmp_path, team, ["--deadline", "2", "--timeout", "60",
                                                                 *mission(tmp_path)], {"R1-1": ["--pace", "0.5"]})
    procs = start(lines, tmp_path)
    try:
        wait_for(tmp_path / "R1-1.log", "accomplished", procs)
        time.sleep(1.0)  # the heartbeat announcing it is on the wire (a robot killed sooner may lose it); the
        # next task is some 5 s away at this pace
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


# ------------------------------------------------------------------- robots paused, auctioneers killed

QUARTET = str(ROOT / "tests" / "data" / "quartet.xml")
EXECUTED = ("accomplished", "timed_out")


def run_team(tmp_path, scenario, options=(), extra=None, meanwhile=lambda procs: None):
    """Every robot of ``scenario`` as a process (``extra``: per-robot options); their exit codes and parts."""
    team = [r.id for r in read_scenario(scenario).robots]
    write_hosts(tmp_path / "hosts", free_addresses(team))
    lines = commands(scenario, tmp_path / "hosts", tmp_path, team,
                     ["--timeout", "60", *mission(tmp_path, scenario), *options], extra)
    procs = start(lines, tmp_path)
    try:
        meanwhile(procs)
        codes = reap(procs, 90.0)
    finally:
        reap(procs, 0.0)
    assert_small_logs(tmp_path, team)
    return codes, read_parts(tmp_path, read_scenario(scenario))


def assert_small_logs(folder: Path, robots) -> None:
    """Every robot's log below :data:`MAX_LOG_BYTES`, whatever was done to the team."""
    sizes = {robot: (folder / f"{robot}.log").stat().st_size for robot in robots if (folder / f"{robot}.log").exists()}
    assert sizes and all(size < MAX_LOG_BYTES for size in sizes.values()), sizes


def every_task_once(scenario_path, tmp_path, records):
    """What is compared when a robot is killed or paused: the gathered allocation holds every task once
    (a robot's, or unaffordable), and every allocated task was executed by exactly one robot (a dead
    one counts with what it announced). The gathered run."""
    scenario = read_scenario(scenario_path)
    project = read_project((str(ROOT / "trees" / "nodes.xml"),), str(ROOT / "trees" / "command.xml"))
    result = gather(scenario, project, tmp_path, records)
    allocated = [t.id for a in result.allocation.assignments for t in a.tasks]
    unsold = [t.id for t in result.allocation.unallocated]
    assert sorted(allocated + unsold) == sorted(t.id for t in scenario.tasks), result.allocation.plan()
    done_by: dict[str, set[str]] = {}
    for robot, record in records.items():
        for task, state in record["task_states"].items():
            if state in EXECUTED:
                done_by.setdefault(task, set()).add(robot)
        for dead, what in record["deaths"].items():
            if dead not in records or records[dead]["buried"]:
                for task in what["finished"]:
                    done_by.setdefault(task, set()).add(dead)
    assert {t: by for t, by in done_by.items() if len(by) > 1} == {}  # none done twice
    assert set(done_by) == set(allocated)  # none lost
    states = dict(result.simulation.tasks)
    assert all(states[t] in EXECUTED for t in allocated)
    return result


def test_a_robot_paused_past_the_deadline_finds_its_tasks_taken_over_and_does_not_redo_them(tmp_path):
    def pause(procs):
        wait_for(tmp_path / "R1-1.log", "accomplished", procs)
        os.kill(procs["R1-1"].pid, signal.SIGSTOP)
        time.sleep(5.0)  # R4-1 finds it dead after 2 s (a deadline a loaded machine does not reach by itself)
        os.kill(procs["R1-1"].pid, signal.SIGCONT)

    codes, records = run_team(tmp_path, TINY, ["--deadline", "2"], {"R1-1": ["--pace", "0.5"]}, pause)
    assert codes == {"R1-1": 0, "R4-1": 0}, (tmp_path / "R1-1.out").read_text()
    paused, taker = records["R1-1"], records["R4-1"]
    assert paused["buried"] and paused["abandoned"] and taker["deaths"]["R1-1"]["left"] == paused["abandoned"]
    assert taker["taken"] == {"A2": paused["abandoned"]} and taker["sold"]["A2"] == {"R4-1": paused["abandoned"]}
    result = every_task_once(TINY, tmp_path, records)
    stop = {r.id: r.stop for r in result.simulation.robots}
    assert stop == {"R1-1": "failed", "R4-1": "done"}  # R1-1 stopped where its last announced task left it


def test_a_pause_shorter_than_the_deadline_changes_nothing(tmp_path):
    def pause(procs):
        wait_for(tmp_path / "R1-1.log", "accomplished", procs)
        os.kill(procs["R1-1"].pid, signal.SIGSTOP)
        time.sleep(0.3)
        os.kill(procs["R1-1"].pid, signal.SIGCONT)

    codes, records = run_team(tmp_path, TINY, ["--deadline", "3"], {"R1-1": ["--pace", "0.3"]}, pause)
    assert codes == {"R1-1": 0, "R4-1": 0}
    assert not any(r["buried"] or r["deaths"] or r["taken"] for r in records.values())
    run = CliRunner().invoke(main, ["run", TINY, "--out", str(tmp_path / "run"), "--no-images", "--json"])
    result = every_task_once(TINY, tmp_path, records)
    assert dataclasses.asdict(result.simulation.metrics) == {k: v for k, v in json.loads(run.stdout).items()
                                                             if k in dataclasses.asdict(result.simulation.metrics)}


@pytest.mark.parametrize("point", ["joined", "instruction", "appointment", "mission"])
def test_an_auctioneer_killed_at_any_point_is_replaced_by_the_next_robot(tmp_path, point):
    from abte_dsl.command.auction import auction
    from abte_dsl.command.layer import task_specs, team_states

    codes, records = run_team(tmp_path, QUARTET, ["--deadline", "2", "--join-timeout", "15"],
                              {"R1-1": ["--crash-at", point]})
    assert codes == {"R1-1": -signal.SIGKILL, "R2-1": 0, "R3-1": 0, "R4-1": 0}, (tmp_path / "R2-1.out").read_text()
    assert set(records) == {"R2-1", "R3-1", "R4-1"} and "A2" in records["R2-1"]["sold"]  # R2-1 took over
    result = every_task_once(QUARTET, tmp_path, records)
    if point in ("joined", "instruction"):  # nothing was appointed: A2 is A1 without R1-1
        scenario = read_scenario(QUARTET)
        expected = auction(team_states(scenario)[1:], task_specs(scenario), scenario.auction.order).plan()
        assert {r: ts for r, ts in result.allocation.plan().items() if ts} == {r: ts for r, ts in expected.items() if ts}


# ---------------------------------------------------------------------------------- a hostile process

ATTACKS = ["appointment", "bid", "auction", "heartbeats", "flood", "replay"]


@pytest.fixture(scope="module")
def abte_run(tmp_path_factory):
    """``abte run`` of tiny.xml: its folder and its JSON."""
    out = tmp_path_factory.mktemp("run") / "run"
    result = CliRunner().invoke(main, ["run", TINY, "--out", str(out), "--no-images", "--json"])
    return out, json.loads(result.stdout)


@pytest.mark.parametrize("attack", ATTACKS)
def test_an_attack_leaves_the_team_s_results_those_of_abte_run(tmp_path, attack, abte_run):
    import subprocess
    import sys

    robots = [r.id for r in read_scenario(TINY).robots]
    write_hosts(tmp_path / "hosts", free_addresses(robots))
    keys = mission(tmp_path)[1]
    attacker = subprocess.Popen([sys.executable, str(ROOT / "tests" / "attacker.py"), attack,
                                 str(tmp_path / "hosts"), keys], stdout=subprocess.DEVNULL,
                                stderr=open(tmp_path / "attacker.err", "wb"))
    try:
        time.sleep(1.0)  # at the door before the robots
        pace = "0.7" if attack == "flood" else "0.3"  # the flood goes on for the whole run, 8 s or more
        team = CliRunner().invoke(main, ["team", TINY, "--hosts", str(tmp_path / "hosts"), "--keys", keys,
                                         "--out", str(tmp_path / "team"), "--no-images", "--json",
                                         "--timeout", "60", "--pace", pace])
    finally:
        alive = attacker.poll() is None
        attacker.terminate()
        attacker.wait(10)
    assert alive, (tmp_path / "attacker.err").read_text()
    assert team.exit_code == 0, team.output
    run_folder, run_json = abte_run
    assert json.loads(team.stdout) == run_json
    for name in ("allocation.json", "metrics.json"):
        assert (tmp_path / "team" / name).read_text() == (run_folder / name).read_text(), name
    trace = lambda folder: sorted((folder / "trace.csv").read_text().splitlines())
    assert trace(tmp_path / "team") == trace(run_folder)  # every task executed once, by its robot, as in the run
    assert_small_logs(tmp_path / "team" / "robots", robots)
    told = (tmp_path / "team" / "team.log").read_text()
    attacked = [r for r in robots if r != "R4-1"] if attack == "replay" else robots  # R4-1 of old is the attacker
    reason = "replayed" if attack == "replay" else "connections without a team key"
    assert all(f"{robot}: refused" in told for robot in attacked) and reason in told, told


@pytest.mark.parametrize("command", [["team", TINY], ["robot", TINY, "--id", "R1-1"]])
def test_btcpp_s_publisher_which_binds_every_interface_needs_remote(tmp_path, command):
    write_hosts(tmp_path / "hosts", free_addresses([r.id for r in read_scenario(TINY).robots]))
    where = ["--out" if command[0] == "team" else "--part", str(tmp_path / "o"), "--hosts", str(tmp_path / "hosts")]
    keys = mission(tmp_path) if command[0] == "robot" else mission(tmp_path)[:2]  # a team makes its own epoch
    result = CliRunner().invoke(main, [*command, "--runtime", "btcpp", "--groot", "7001", *where, *keys])
    assert result.exit_code == 2 and "--groot: with --runtime btcpp, BT.CPP's Groot2 publisher listens on every " \
        "network interface (give --remote" in result.output, result.output
    assert not (tmp_path / "o").exists()


def test_the_command_line_offers_every_crash_point():
    from abte_dsl.cli.team import CRASH_POINTS as offered
    from abte_dsl.team.roles import CRASH_POINTS

    assert offered == CRASH_POINTS


def test_without_remote_a_team_listens_on_loopback_alone_groot2_included(tmp_path):
    """What ``ss -ltn`` shows while a team runs with ``--groot`` (read from /proc/net/tcp and tcp6, every
    few ms, in this process): every bus endpoint and every Groot2 port, all on 127.0.0.1."""
    import threading

    from conftest import free_ports
    from ports import listening

    robots = [r.id for r in read_scenario(TINY).robots]
    write_hosts(tmp_path / "hosts", free_addresses(robots))
    bus = {int(line.rsplit(":", 1)[1]) for line in (tmp_path / "hosts").read_text().split()[1::2]}
    groot = free_ports(4)
    watched, seen, done = bus | set(range(groot, groot + 4)), set(), threading.Event()

    def watch() -> None:
        while not done.is_set():
            seen.update((host, port) for port in watched for host in listening(port))
            time.sleep(0.005)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        team = CliRunner().invoke(main, ["team", TINY, "--hosts", str(tmp_path / "hosts"), "--out", str(tmp_path / "t"),
                                         "--no-images", "--json", "--timeout", "60", "--groot", str(groot),
                                         "--tick-delay", "0.3"])
    finally:
        done.set()
        watcher.join(5)
    assert team.exit_code == 0, team.output
    assert {host for host, _ in seen} == {"127.0.0.1"}, seen
    assert {port for _, port in seen} == watched, seen
