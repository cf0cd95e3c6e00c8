"""The team: one ``abte robot`` process per robot, waited for with a deadline, their parts gathered.

:func:`fork` runs the robots on this machine, each in a process forked from the team's (``abte team``:
the project is read once, and nothing is imported twice); :func:`start` runs ``abte robot`` command lines
(:func:`commands`, the same lines as for starting robots elsewhere); :func:`reap` waits for either kind
until a deadline, then kills what is left, and is
what every path out goes through, so no process outlives the team. :func:`gather` turns the robots'
parts into the :class:`~abte_dsl.pipeline.RunResult` that ``abte run`` writes: the auctioneer's
allocation (extended by any re-auction), each robot's evolved tree, and the world put back together from
each robot's copy (its own tasks' states, its own pose and energy; the metrics are computed from them by
:func:`~abte_dsl.world.simulate.metrics`, as in one process).
"""

from __future__ import annotations

import gc
import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from .. import atomic
from ..bt import xml as btxml
from ..command.allocation import round_from_json
from ..command.auction import Allocation, Assignment
from ..command.layer import task_specs
from ..command.netbus import check_address
from ..errors import AbteError, Position
from ..ge.evolution import GenerationStats
from ..methods import Method
from ..pipeline import Evolved, Project, RunResult
from ..world.rescue import TaskState, world_for
from ..world.scenario import Scenario
from ..world.simulate import RobotOutcome, SimulationResult, metrics
from .robot import record_from_json

KILLED = "killed"  # the stop of a robot whose process died: what it did is known only from its heartbeats
ABSENT = "absent"  # the stop of a robot the auctioneer never heard from


# ---------------------------------------------------------------------------------------------- addresses

def free_addresses(robots: Sequence[str]) -> dict[str, str]:
    """A free loopback port per robot (the OS picks each; held open until all are picked, so they differ)."""
    held = []
    try:
        for _ in robots:
            sock = socket.socket()
            sock.bind(("127.0.0.1", 0))
            held.append(sock)
        return {r: f"tcp://127.0.0.1:{s.getsockname()[1]}" for r, s in zip(robots, held)}
    finally:
        for sock in held:
            sock.close()


def read_hosts(path: str | Path, scenario: Scenario, remote: bool = False) -> dict[str, str]:
    """A hosts file: ``ROBOT tcp://HOST:PORT`` per line (``#`` comments), one line for every robot."""
    team, out = [r.id for r in scenario.robots], {}
    for n, line in enumerate(Path(path).read_text().splitlines(), 1):
        words = line.split("#", 1)[0].split()
        if not words:
            continue
        where = Position(str(path), n, 1)
        if len(words) != 2 or words[0] not in team or words[0] in out:
            raise AbteError("expected 'ROBOT tcp://HOST:PORT', one line per robot of the team", where,
                            f"the team is {' '.join(team)}")
        try:
            out[words[0]] = check_address(words[1], remote)
        except AbteError as err:
            raise AbteError(err.message, where, err.hint) from None
    missing = [r for r in team if r not in out]
    if missing:
        raise AbteError(f"no address for {' '.join(missing)}", Position(str(path)), "give every robot a line")
    return {r: out[r] for r in team}


def write_hosts(path: Path, addresses: Mapping[str, str]) -> None:
    atomic.write_text(path, "".join(f"{r} {a}\n" for r, a in addresses.items()))


# ---------------------------------------------------------------------------------------------- processes

def commands(scenario_path: str, hosts: Path, parts: Path, robots: Sequence[str], options: Sequence[str] = (),
             extra: Mapping[str, Sequence[str]] | None = None, plugins: Sequence[str] = ()) -> dict[str, list[str]]:
    """The ``abte robot`` command line of each robot; ``plugins`` are the modules ``--plugin`` loads."""
    extra, loading = extra or {}, [arg for module in plugins for arg in ("--plugin", module)]
    return {r: [sys.executable, "-m", "abte_dsl", *loading, "robot", scenario_path, "--id", r, "--hosts", str(hosts),
                "--part", str(parts), *options, *extra.get(r, ())] for r in robots}


def start(lines: Mapping[str, list[str]], parts: Path) -> dict[str, subprocess.Popen]:
    """Start every robot; each one's stdout and stderr go to ``parts/<id>.out``."""
    procs = {}
    try:
        for robot, line in lines.items():
            with open(parts / f"{robot}.out", "wb") as out:
                procs[robot] = subprocess.Popen(line, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    except BaseException:
        reap(procs, 0.0)
        raise
    return procs


class Forked:
    """A robot's process forked from this one, with :class:`subprocess.Popen`'s ``pid``, ``poll``,
    ``wait`` and ``kill`` (an exit status is negative for the signal that ended the process)."""

    def __init__(self, pid: int):
        self.pid, self.returncode = pid, None

    def poll(self) -> int | None:
        if self.returncode is None:
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        end = math.inf if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if time.monotonic() >= end:
                raise subprocess.TimeoutExpired(str(self.pid), timeout)
            time.sleep(0.01)
        return self.returncode

    def kill(self) -> None:
        if self.poll() is None:
            os.kill(self.pid, signal.SIGKILL)


def fork(robots: Sequence[str], run: Callable[[str], None], parts: Path) -> dict[str, Forked]:
    """``run(robot)`` for every robot, each in a process forked from this one (what it has read and
    imported is shared, nothing starts twice), its stdout and stderr in ``parts/<id>.out``. A child ends
    with 0, 2 after an :class:`AbteError` (its message printed) or 1 after any other exception."""
    sys.stdout.flush()
    sys.stderr.flush()
    gc.freeze()  # what the parent made stays shared: the children's collections never touch it
    procs = {}
    try:
        for robot in robots:
            pid = os.fork()
            if pid == 0:
                _child(run, robot, parts / f"{robot}.out")
            procs[robot] = Forked(pid)
    except BaseException:
        reap(procs, 0.0)
        raise
    finally:
        gc.unfreeze()
    return procs


def _child(run: Callable[[str], None], robot: str, out: Path) -> None:
    """The forked child's whole life: never returns, never runs the parent's exit handlers."""
    code = 1
    try:
        stream = open(out, "w", buffering=1)
        os.dup2(stream.fileno(), 1)
        os.dup2(stream.fileno(), 2)
        sys.stdout = sys.stderr = stream
        run(robot)
        code = 0
    except AbteError as err:
        print(err, file=sys.stderr)
        code = 2
    except BaseException:  # noqa: BLE001 - the child reports any failure and exits
        traceback.print_exc()
    finally:
        try:
            sys.stderr.flush()
        finally:
            os._exit(code)


def reap(procs: Mapping[str, subprocess.Popen | Forked], timeout: float) -> dict[str, int]:
    """Wait for every process until ``timeout`` seconds from now, kill the ones still running, reap all;
    each robot's exit status (negative: the signal that ended it)."""
    end = time.monotonic() + timeout
    for proc in procs.values():
        try:
            proc.wait(max(0.0, end - time.monotonic()))
        except subprocess.TimeoutExpired:
            pass
    for proc in procs.values():
        if proc.poll() is None:
            proc.kill()
    return {robot: proc.wait() for robot, proc in procs.items()}


# ---------------------------------------------------------------------------------------------- gathering

def read_parts(parts: Path, scenario: Scenario) -> dict[str, dict]:
    """Each robot's ``<id>.json`` that exists (a killed robot wrote none)."""
    found = {}
    for robot in scenario.robots:
        path = parts / f"{robot.id}.json"
        if path.exists():
            found[robot.id] = json.loads(path.read_text())
    return found


def gather(scenario: Scenario, project: Project, parts: Path, records: Mapping[str, dict]) -> RunResult:
    """The run ``abte run`` would write, from the robots' parts: A1's allocation (the auctioneer's, or as a
    bidder heard it, or nothing when the auctioneer died before appointing), then every re-auction's."""
    chief = next((r for r in records.values() if r["allocation"]), None)
    heard = next((r["appointed"] for r in records.values() if r["appointed"]), None)
    again = sorted(reauctions(scenario, records).items(), key=lambda kv: int(kv[0][1:]))
    if chief is None and heard is None and not again:
        raise AbteError("no robot reported the allocation", hint="the auctioneer's process failed: see its log")
    first = allocation_from_json(scenario, chief["allocation"]) if chief else appointed(scenario, heard or {})
    allocation = everyone(scenario, first)
    for _, more in again:
        allocation = allocation.extended(more)
    evolved = {rid: evolved_from_json(rid, r["evolved"]) for rid, r in records.items() if r["evolved"]}
    trees = {rid: btxml.read_tree(parts / f"{rid}.xml", project.palette) for rid in evolved}
    return RunResult(scenario, Method.ABTE, allocation, evolved, trees, world_from(scenario, records))


def reauctions(scenario: Scenario, records: Mapping[str, dict]) -> dict[str, Allocation]:
    """Per re-auction id, what each robot won in it (team order)."""
    specs, won = {t.id: t for t in task_specs(scenario)}, {}
    for robot in scenario.robots:
        for auction, ids in records.get(robot.id, {}).get("taken", {}).items():
            won.setdefault(auction, []).append(Assignment(robot.id, robot.type.name, tuple(specs[t] for t in ids)))
    return {a: Allocation(scenario.auction.order, tuple(assignments)) for a, assignments in won.items()}


def allocation_from_json(scenario: Scenario, obj: dict) -> Allocation:
    """:meth:`Allocation.to_json` read back, its tasks and robots taken from the scenario."""
    specs = {t.id: t for t in task_specs(scenario)}
    assignments = tuple(Assignment(a["robot"]["id"], a["robot"]["type"], tuple(specs[t["id"]] for t in a["tasks"]))
                        for a in obj["allocation"])
    rounds = tuple(round_from_json(r, specs[r["task"]]) for r in obj.get("rounds", ()))
    return Allocation(obj["order"], assignments, tuple(specs[t["id"]] for t in obj["unallocated"]), rounds)


def appointed(scenario: Scenario, heard: dict) -> Allocation:
    """The allocation as a bidder heard it in the appointment (the auctioneer died: no bids are known);
    with nothing heard, no task allocated."""
    specs = {t.id: t for t in task_specs(scenario)}
    plan = heard.get("assignments", {})
    assignments = tuple(Assignment(r.id, r.type.name, tuple(specs[t] for t in plan.get(r.id, ())))
                        for r in scenario.robots)
    return Allocation(scenario.auction.order, assignments, tuple(specs[t] for t in heard.get("unallocated", ())))


def everyone(scenario: Scenario, allocation: Allocation) -> Allocation:
    """``allocation`` with a row for every robot of the team, in team order, so that a re-auction won by a
    robot absent from A1 extends it too. A1 without absent robots is left as it is."""
    rows = {a.robot: a for a in allocation.assignments}
    if [r.id for r in scenario.robots] == list(rows):
        return allocation
    assignments = tuple(rows.get(r.id, Assignment(r.id, r.type.name, ())) for r in scenario.robots)
    return Allocation(allocation.order, assignments, allocation.unallocated, allocation.rounds)


def evolved_from_json(robot: str, obj: dict) -> Evolved:
    return Evolved(robot, obj["phenotype"], obj["fitness"], tuple(GenerationStats(**g) for g in obj["history"]))


def world_from(scenario: Scenario, records: Mapping[str, dict]) -> SimulationResult:
    """The team's world from each robot's copy: its pose, energy and clock, its tasks' states."""
    world = world_for(scenario)
    absent = {r for record in records.values() for r in record["absent"]}
    outcomes = []
    for agent in world.agents:
        record = records.get(agent.robot.id)
        outcome = RobotOutcome(**record["outcome"]) if record else RobotOutcome(
            agent.robot.id, agent.x, agent.y, agent.energy, 0.0, 0.0, 0, 0,
            ABSENT if agent.robot.id in absent else KILLED)
        agent.x, agent.y, agent.energy, agent.clock, agent.distance = (
            outcome.x, outcome.y, outcome.energy, outcome.clock, outcome.distance)
        outcomes.append(outcome)
        for task, state in (record or {}).get("task_states", {}).items():
            world.state[world.task_index[task]] = TaskState[state.upper()]
    for record in records.values():  # what a dead robot announced before it died
        for died in record["deaths"].values():
            for task, state in died["finished"].items():
                world.state[world.task_index[task]] = TaskState[state.upper()]
    team = [r.id for r in scenario.robots]
    trace = sorted((record_from_json(row) for r in records.values() for row in r["trace"]),
                   key=lambda rec: (rec.time, team.index(rec.robot)))
    return SimulationResult(metrics(world), tuple(outcomes),
                            tuple((t.id, s.name.lower()) for t, s in zip(world.tasks, world.state)), tuple(trace))
