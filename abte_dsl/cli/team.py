"""The commands that run a real team: ``abte robot`` (one robot, one process) and ``abte team`` (all of them).

A robot's endpoints come from ``--hosts FILE`` (``ROBOT tcp://HOST:PORT`` per line) or from ``--bus`` (its
own) with ``--peer ROBOT=ADDRESS`` for each other robot; they must be loopback unless ``--remote``.
"""

from __future__ import annotations

import logging
import shutil
import sys
import time
from pathlib import Path

import rich_click as click

from ..errors import AbteError
from .project import Finite, Whole, command_option, load_project, palette_option, plugin_modules, scenario_options
from .runs import runtime_options, simulation_options
from .terminal import summary_table

# (option, help) of every option ``abte team`` hands on to its robots as it was given
NET_OPTIONS = [
    (("--drop",), dict(type=Finite(0, 1), default=0.0, help="Lose each packet sent with this probability.")),
    (("--duplicate",), dict(type=Finite(0, 1), default=0.0, help="Send each packet twice with this probability.")),
    (("--corrupt",), dict(type=Finite(0, 1), default=0.0, help="Change one byte of each packet with this probability.")),
    (("--fault-seed",), dict(type=Whole(), default=0, help="Seed of the random faults.")),
    (("--join-timeout",), dict(type=Finite(0), default=20.0, help="Seconds the auctioneer waits for the team.")),
    (("--deadline",), dict(type=Finite(0.1), default=2.0, help="A robot not heard for this many seconds is dead.")),
    (("--timeout",), dict(type=Finite(1), default=600.0, help="Seconds a robot may run in all.")),
    (("--pace",), dict(type=Finite(0), default=0.0, help="Wall seconds per simulated second of the mission.")),
    (("--seed",), dict(type=Whole(), help="GE seed (default: the scenario's).")),
]


def net_options(command):
    for names, kwargs in reversed(NET_OPTIONS):
        command = click.option(*names, **kwargs)(command)
    command = click.option("--remote", is_flag=True, help="Allow endpoints beyond loopback.")(command)
    return click.option("--hosts", "hosts_path", type=click.Path(dir_okay=False, exists=True),
                        help="Every robot's endpoint: 'ROBOT tcp://HOST:PORT' per line.")(command)


def settings_from(runtime, groot_port, tick_delay, **net):
    from ..command.faults import Faults
    from ..team.robot import RobotSettings

    return RobotSettings(join_timeout=net["join_timeout"], deadline=net["deadline"], timeout=net["timeout"],
                         faults=Faults(net["drop"], net["duplicate"], net["fault_seed"]), corrupt=net["corrupt"],
                         pace=net["pace"], remote=net["remote"],
                         simulation=simulation_options(runtime, groot_port, tick_delay))


@click.command("robot")
@click.argument("scenario_path", metavar="SCENARIO", type=click.Path(dir_okay=False))
@click.option("--id", "robot_id", required=True, help="Which robot of the team this process is.")
@click.option("--bus", "address", help="This robot's endpoint, tcp://HOST:PORT (or take it from --hosts).")
@click.option("--peer", "peers", multiple=True, metavar="ROBOT=ADDRESS", help="Another robot's endpoint.")
@click.option("--part", "part_dir", default=".", show_default=True, type=click.Path(file_okay=False),
              help="Folder for <id>.xml (final tree), <id>.json (what it did) and <id>.log.")
@net_options
@runtime_options
@command_option
@scenario_options
@palette_option
def robot_command(scenario_path, robot_id, address, peers, part_dir, hosts_path, remote, runtime, groot_port,
                  tick_delay, command_path, palettes, tasks, groups, energy, seed, **net) -> None:
    """One robot of the team as a process: handshake over the bus, evolve, splice, mission, re-auctions."""
    from ..command.netbus import NetBus
    from ..pipeline import with_seed
    from ..team.launch import read_hosts
    from ..team.robot import Robot

    scenario, project = load_project(scenario_path, command_path, palettes, tasks=tasks, groups=groups, energy=energy)
    scenario = with_seed(scenario, seed)
    scenario.robot(robot_id)
    addresses = read_hosts(hosts_path, scenario, remote) if hosts_path else {}
    addresses |= dict(parse_peer(p) for p in peers) | ({robot_id: address} if address else {})
    missing = [r.id for r in scenario.robots if r.id not in addresses]
    if missing:
        raise AbteError(f"no bus address for {' '.join(missing)}", hint="pass --hosts FILE, or --bus and --peer")
    part = Path(part_dir)
    part.mkdir(parents=True, exist_ok=True)
    settings = settings_from(runtime, groot_port, tick_delay, remote=remote, **net)
    with logged(part / f"{robot_id}.log"), NetBus(robot_id, {r.id: addresses[r.id] for r in scenario.robots},
                                                  settings.faults, corrupt=settings.corrupt,
                                                  deadline=settings.deadline, remote=remote) as bus:
        robot = Robot(scenario, project, robot_id, bus, settings)
        robot.run()
        robot.write(part)
    click.echo(f"{robot_id}: tasks {' '.join(robot.tasks) or '-'} -> {part}/{robot_id}.json", err=True)


def parse_peer(text: str) -> tuple[str, str]:
    robot, sep, address = text.partition("=")
    if not sep or not robot:
        raise AbteError(f"--peer {text}", hint="write ROBOT=tcp://HOST:PORT")
    return robot, address


class logged:
    """The package's log at INFO into ``path`` while the block runs."""

    def __init__(self, path: Path):
        self.handler = logging.FileHandler(path, mode="w")
        self.handler.setFormatter(logging.Formatter("%(created).3f %(name)s %(levelname)s %(message)s"))

    def __enter__(self):
        root = logging.getLogger("abte_dsl")
        root.addHandler(self.handler)
        self.level, root.level = root.level, logging.INFO
        return self

    def __exit__(self, *exc):
        root = logging.getLogger("abte_dsl")
        root.removeHandler(self.handler)
        root.setLevel(self.level)
        self.handler.close()


@click.command("team")
@click.argument("scenario_path", metavar="SCENARIO", type=click.Path(dir_okay=False))
@click.option("--bus", "bus_kind", type=click.Choice(["zmq"]), default="zmq", show_default=True,
              help="The link between the robot processes.")
@click.option("--out", "out_dir", default="out", show_default=True, type=click.Path(file_okay=False),
              help="Output folder, as abte run writes it, plus team.log and robots/<id>.log.")
@click.option("--print", "print_only", is_flag=True, help="Print each robot's command instead of starting it.")
@click.option("--no-images", is_flag=True, help="Skip the SVG/PNG drawings (no graphviz needed).")
@click.option("--json", "as_json", is_flag=True, help="Print the metrics as JSON instead of the summary.")
@net_options
@runtime_options
@command_option
@scenario_options
@palette_option
def team_command(scenario_path, bus_kind, out_dir, print_only, no_images, as_json, hosts_path, remote, runtime,
                 groot_port, tick_delay, command_path, palettes, **given) -> None:
    """Run the team, one process per robot, over the network bus: same allocation and metrics as abte run."""
    import json

    from rich.console import Console

    from ..pipeline import with_seed
    from ..report import metrics_json
    from ..team.launch import free_addresses, read_hosts, write_hosts

    overrides = {k: given.pop(k) for k in ("tasks", "groups", "energy")}
    scenario, project = load_project(scenario_path, command_path, palettes, **overrides)
    scenario = with_seed(scenario, given["seed"])
    team = [r.id for r in scenario.robots]
    addresses = read_hosts(hosts_path, scenario, remote) if hosts_path else free_addresses(team)
    options = pass_on(given, overrides, command_path, palettes, runtime, tick_delay, remote)
    ports = {r: ["--groot", str(groot_port + 2 * k)] for k, r in enumerate(team)} if groot_port else {}
    out = Path(out_dir)
    if print_only:
        out.mkdir(parents=True, exist_ok=True)
        write_hosts(out / "hosts", addresses)
        print_commands(scenario_path, out / "hosts", team, options, ports)
        return
    parts = out.parent / f".{out.name}.team-{time.time_ns()}"
    parts.mkdir(parents=True)
    try:
        write_hosts(parts / "hosts", addresses)
        result, log_lines = run_parts(scenario, project, scenario_path, parts, team, options, ports,
                                      given["timeout"])
        write_outputs(result, out, parts, project, log_lines, not no_images)
    finally:
        shutil.rmtree(parts, ignore_errors=True)
    if as_json:
        click.echo(json.dumps(metrics_json(result), indent=2))
        return
    Console(width=160).print(summary_table(result, out_dir))


def pass_on(given: dict, overrides: dict, command_path, palettes, runtime, tick_delay, remote) -> list[str]:
    """The robots' command-line options, from the team's (each robot's own ``--groot`` port aside)."""
    line = []
    for key, value in [*given.items(), *overrides.items(), ("command", command_path), ("runtime", runtime),
                       ("tick-delay", tick_delay or None)]:
        if value is not None:
            line += [f"--{key.replace('_', '-')}", str(value)]
    for path in palettes:
        line += ["--palette", path]
    return line + (["--remote"] if remote else [])


def print_commands(scenario_path, hosts: Path, team, options, ports) -> None:
    import shlex

    from ..team.launch import commands

    click.echo(f"# hosts file: {hosts} (copy it to every machine; start each robot on its host)", err=True)
    for line in commands(scenario_path, hosts, Path("."), team, options, ports, plugin_modules()).values():
        click.echo(shlex.join(["abte", *line[3:]]))


def run_parts(scenario, project, scenario_path, parts: Path, team, options, ports, timeout: float):
    """Start every robot, reap them all (at the robots' own deadline and a grace period), gather the parts."""
    from ..team.launch import commands, gather, read_parts, reap, start

    began = time.monotonic()
    procs = start(commands(scenario_path, parts / "hosts", parts, team, options, ports, plugin_modules()), parts)
    try:
        codes = reap(procs, timeout + 30.0)
    finally:
        reap(procs, 0.0)
    records = read_parts(parts, scenario)
    log_lines = team_log(procs, codes, records, time.monotonic() - began)
    failed = [r for r, code in codes.items() if code > 0]
    if failed:
        last = (parts / f"{failed[0]}.out").read_text().strip().splitlines()[-1:] or ["no output"]
        raise AbteError(f"robot {' '.join(failed)} failed", hint=f"{failed[0]} said: {last[0]}")
    return gather(scenario, project, parts, records), log_lines


def team_log(procs, codes, records, seconds: float) -> list[str]:
    """What happened, robot by robot: started, how it ended, who it found absent or dead."""
    lines = [f"{len(procs)} robot processes, {seconds:.2f} s"]
    for robot, proc in procs.items():
        code = codes[robot]
        how = "exited 0" if code == 0 else (f"killed by signal {-code}" if code < 0 else f"exited {code}")
        lines.append(f"{robot}: pid {proc.pid}, {how}")
    for robot, record in records.items():
        if record["absent"]:
            lines.append(f"{robot}: absent from auction A1: {' '.join(record['absent'])}")
        for dead, what in record["deaths"].items():
            lines.append(f"{robot}: found {dead} dead; it had finished {' '.join(what['finished']) or 'nothing'}; "
                         f"re-auctioned {' '.join(what['left']) or 'nothing'}")
        for auction, won in record["taken"].items():
            lines.append(f"{robot}: won {' '.join(won)} in {auction}")
    return lines


def write_outputs(result, out: Path, parts: Path, project, log_lines, images: bool) -> None:
    """``abte run``'s folder, then the team's log and each robot's log beside it."""
    from .. import atomic
    from ..report import write_run

    if images and shutil.which("dot") is None:
        click.echo("graphviz's `dot` is not installed: writing robots/<id>.dot instead of .svg/.png", err=True)
    write_run(result, out, project.command, project.palette, images=images)
    atomic.write_text(out / "team.log", "\n".join(log_lines) + "\n")
    for robot in result.scenario.robots:
        if (parts / f"{robot.id}.log").exists():
            shutil.copyfile(parts / f"{robot.id}.log", out / "robots" / f"{robot.id}.log")
    for line in log_lines:
        click.echo(line, err=True)
    sys.stderr.flush()
