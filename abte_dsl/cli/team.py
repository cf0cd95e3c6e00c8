"""The commands that run a real team: ``abte robot`` (one robot, one process), ``abte team`` (all of them)
and ``abte team keys`` (the team's keys, for robots started by hand).

A robot's endpoints come from ``--hosts FILE`` (``ROBOT tcp://HOST:PORT`` per line) or from ``--bus`` (its
own) with ``--peer ROBOT=ADDRESS`` for each other robot; they must be loopback unless ``--remote``. Every
robot needs ``--keys DIR`` (its secret key and the team's public keys) and the mission's ``--epoch``:
``abte team`` makes both for the robots it starts, and prints them with ``--print``.
"""

from __future__ import annotations

import dataclasses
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

CRASH_POINTS = ("joined", "instruction", "appointment", "mission")  # abte_dsl.team.roles's, without importing it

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
    """A robot's settings from its options; Groot2 on loopback unless ``--remote``, and BT.CPP's publisher,
    which binds every interface, only with ``--remote``."""
    from ..command.faults import Faults
    from ..errors import Position
    from ..team.robot import RobotSettings

    if groot_port is not None and runtime == "btcpp" and not net["remote"]:
        raise AbteError("with --runtime btcpp, BT.CPP's Groot2 publisher listens on every network interface",
                        Position("--groot"),
                        "give --remote to allow it, or leave --runtime: our runtime's publisher listens on 127.0.0.1")
    simulation = simulation_options(runtime, groot_port, tick_delay)
    return RobotSettings(join_timeout=net["join_timeout"], deadline=net["deadline"], timeout=net["timeout"],
                         faults=Faults(net["drop"], net["duplicate"], net["fault_seed"]), corrupt=net["corrupt"],
                         pace=net["pace"], remote=net["remote"],
                         simulation=dataclasses.replace(simulation, groot_host="*" if net["remote"] else "127.0.0.1"))


@click.command("robot")
@click.argument("scenario_path", metavar="SCENARIO", type=click.Path(dir_okay=False))
@click.option("--id", "robot_id", required=True, help="Which robot of the team this process is.")
@click.option("--bus", "address", help="This robot's endpoint, tcp://HOST:PORT (or take it from --hosts).")
@click.option("--peer", "peers", multiple=True, metavar="ROBOT=ADDRESS", help="Another robot's endpoint.")
@click.option("--keys", "keys_dir", type=click.Path(file_okay=False),
              help="The team's keys: every robot's <id>.key and this robot's <id>.key_secret (abte team keys).")
@click.option("--epoch", metavar="HEX", help="The mission's epoch (32 hex digits), the same for every robot of "
                                             "one mission: abte team --print gives one.")
@click.option("--part", "part_dir", default=".", show_default=True, type=click.Path(file_okay=False),
              help="Folder for <id>.xml (final tree), <id>.json (what it did) and <id>.log.")
@click.option("--crash-at", metavar="POINT", callback=lambda ctx, param, value: crash_point(value),
              help="Fault injection: this robot kills itself "
              "(SIGKILL) on reaching this point: the team joined, the instruction or half the appointment sent "
              "(as auctioneer), its first task of the mission announced.")
@net_options
@runtime_options
@command_option
@scenario_options
@palette_option
def robot_command(scenario_path, robot_id, address, peers, keys_dir, epoch, part_dir, crash_at, hosts_path, remote,
                  runtime, groot_port, tick_delay, command_path, palettes, tasks, groups, energy, seed, **net) -> None:
    """One robot of the team as a process: handshake over the bus, evolve, splice, mission, re-auctions."""
    from ..pipeline import with_seed
    from ..team.launch import read_hosts

    scenario, project = load_project(scenario_path, command_path, palettes, tasks=tasks, groups=groups, energy=energy)
    scenario = with_seed(scenario, seed)
    scenario.robot(robot_id)
    addresses = read_hosts(hosts_path, scenario, remote) if hosts_path else {}
    addresses |= dict(parse_peer(p) for p in peers) | ({robot_id: address} if address else {})
    missing = [r.id for r in scenario.robots if r.id not in addresses]
    if missing:
        raise AbteError(f"no bus address for {' '.join(missing)}", hint="pass --hosts FILE, or --bus and --peer")
    keys, mission = team_keys(keys_dir, robot_id, scenario), mission_epoch(epoch)
    settings = dataclasses.replace(settings_from(runtime, groot_port, tick_delay, remote=remote, **net),
                                   crash_at=crash_at)
    robot = run_robot(scenario, project, robot_id, {r.id: addresses[r.id] for r in scenario.robots}, keys,
                      mission, settings, Path(part_dir))
    click.echo(f"{robot_id}: tasks {' '.join(robot.tasks) or '-'} -> {part_dir}/{robot_id}.json", err=True)


def crash_point(value: str | None) -> str | None:
    """``--crash-at``: one of :data:`CRASH_POINTS` (a fault to inject, not a choice of the API's vocabulary)."""
    if value is not None and value not in CRASH_POINTS:
        raise click.BadParameter(f"{value!r} is not one of {', '.join(CRASH_POINTS)}", param_hint="'--crash-at'")
    return value


def run_robot(scenario, project, robot_id: str, addresses: dict, keys, epoch: bytes, settings, part: Path,
              grammar=None):
    """One robot's whole run on its bus, its log in ``part/<id>.log``, its part written there; the robot
    (``grammar``: the scenario's, if already read)."""
    from ..command.netbus import NetBus
    from ..team.robot import Robot

    part.mkdir(parents=True, exist_ok=True)
    with logged(part / f"{robot_id}.log"), NetBus(robot_id, addresses, keys, epoch, settings.faults,
                                                  corrupt=settings.corrupt, remote=settings.remote) as bus:
        robot = Robot(scenario, project, robot_id, bus, settings, grammar=grammar)
        robot.run()
        robot.write(part)
    return robot


def team_keys(folder: str | None, robot_id: str, scenario):
    """This robot's key pair and the team's public keys from ``--keys``, or a clear error."""
    from ..command.keys import HINT, read_keys
    from ..errors import Position

    if folder is None:
        raise AbteError("no team keys", Position("--keys"), f"a robot talks only to its team: {HINT}")
    return read_keys(folder, robot_id, [r.id for r in scenario.robots])


def mission_epoch(text: str | None) -> bytes:
    """``--epoch`` as bytes, or a clear error."""
    from ..command.wire import EPOCH_BYTES, parse_epoch
    from ..errors import Position

    hint = "every robot of one mission takes the same epoch: abte team --print gives one"
    if text is None:
        raise AbteError("no mission epoch", Position("--epoch"), hint)
    try:
        return parse_epoch(text)
    except ValueError:
        raise AbteError(f"an epoch is {2 * EPOCH_BYTES} hex digits", Position("--epoch"), hint) from None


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


@click.command("keys")
@click.argument("folder", metavar="DIR", type=click.Path(file_okay=False))
@click.argument("scenario_path", metavar="SCENARIO", type=click.Path(dir_okay=False))
@scenario_options
def keys_command(folder, scenario_path, tasks, groups, energy) -> None:
    """A CURVE key pair for every robot of the scenario's team, in DIR (0700; every file 0600)."""
    from ..command.keys import make_keys
    from ..world.scenario import read_scenario

    from .project import plugins

    scenario = read_scenario(scenario_path, tasks=tasks, groups=groups, energy=energy, plugins=plugins())
    make_keys(folder, [r.id for r in scenario.robots])
    click.echo(f"{len(scenario.robots)} key pairs in {folder}: copy every <id>.key to every host, and each "
               "<id>.key_secret to its robot's host alone", err=True)


class TeamCommand(click.RichCommand):
    """``abte team SCENARIO``, and ``abte team keys DIR SCENARIO``: the keys for robots started by hand."""

    KEYS = "abte.team.keys"

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        if args[:1] == ["keys"]:
            ctx.meta[self.KEYS] = keys_command.make_context(f"{ctx.info_name} keys", args[1:], parent=ctx.parent)
            return []
        return super().parse_args(ctx, args)

    def invoke(self, ctx: click.Context):
        keys = ctx.meta.get(self.KEYS)
        if keys is None:
            return super().invoke(ctx)
        with keys:
            return keys_command.invoke(keys)


@click.command("team", cls=TeamCommand)
@click.argument("scenario_path", metavar="SCENARIO", type=click.Path(dir_okay=False))
@click.option("--bus", "bus_kind", type=click.Choice(["zmq"]), default="zmq", show_default=True,
              help="The link between the robot processes.")
@click.option("--out", "out_dir", default="out", show_default=True, type=click.Path(file_okay=False),
              help="Output folder, as abte run writes it, plus team.log and robots/<id>.log.")
@click.option("--print", "print_only", is_flag=True, help="Print each robot's command instead of starting it.")
@click.option("--keys", "keys_dir", type=click.Path(file_okay=False),
              help="The team's keys (abte team keys); default: fresh ones for this run (with --print: OUT/keys).")
@click.option("--no-images", is_flag=True, help="Skip the SVG/PNG drawings (no graphviz needed).")
@click.option("--json", "as_json", is_flag=True, help="Print the metrics as JSON instead of the summary.")
@net_options
@runtime_options
@command_option
@scenario_options
@palette_option
def team_command(scenario_path, bus_kind, out_dir, print_only, keys_dir, no_images, as_json, hosts_path, remote,
                 runtime, groot_port, tick_delay, command_path, palettes, **given) -> None:
    """Run the team, one process per robot, over the network bus: same allocation and metrics as abte run."""
    import json

    from rich.console import Console

    from ..command.wire import new_epoch
    from ..ge.grammar import read_grammar
    from ..pipeline import with_seed
    from ..report import metrics_json
    from ..team.launch import free_addresses, read_hosts, write_hosts

    overrides = {k: given.pop(k) for k in ("tasks", "groups", "energy")}
    scenario, project = load_project(scenario_path, command_path, palettes, **overrides)
    scenario = with_seed(scenario, given["seed"])
    team = [r.id for r in scenario.robots]
    addresses = read_hosts(hosts_path, scenario, remote) if hosts_path else free_addresses(team)
    options = pass_on(given, overrides, command_path, palettes, runtime, tick_delay, remote)
    epoch = new_epoch()
    options += ["--epoch", epoch.hex()]
    ports = {r: ["--groot", str(groot_port + 2 * k)] for k, r in enumerate(team)} if groot_port else {}
    out = Path(out_dir)
    if print_only:
        out.mkdir(parents=True, exist_ok=True)
        write_hosts(out / "hosts", addresses)
        keys = given_keys(keys_dir, team, scenario) if keys_dir else made_keys(out / "keys", team, reuse=True)
        print_commands(scenario_path, out / "hosts", keys, team, [*options, "--keys", str(keys)], ports)
        return
    settings = {r: settings_from(runtime, groot_port and groot_port + 2 * k, tick_delay, remote=remote, **given)
                for k, r in enumerate(team)}
    parts = out.parent / f".{out.name}.team-{time.time_ns()}"
    parts.mkdir(parents=True, mode=0o700)
    try:
        keys = given_keys(keys_dir, team, scenario) if keys_dir else made_keys(parts / "keys", team)
        mission = Mission(scenario, project, addresses, keys, epoch, settings, read_grammar(scenario.grammar))
        result, log_lines = run_parts(mission, parts, given["timeout"])
        write_outputs(result, out, parts, project, log_lines, not no_images)
    finally:
        shutil.rmtree(parts, ignore_errors=True)
    if as_json:
        click.echo(json.dumps(metrics_json(result), indent=2))
        return
    Console(width=160).print(summary_table(result, out_dir))


def made_keys(folder: Path, team, reuse: bool = False) -> Path:
    """Fresh keys for ``team`` in ``folder``; with ``reuse``, the keys already there if every robot has one."""
    from ..command.keys import PUBLIC, SECRET, make_keys

    if reuse and all((folder / f"{r}{end}").exists() for r in team for end in (PUBLIC, SECRET)):
        return folder
    return make_keys(folder, team)


def given_keys(folder: str, team, scenario) -> Path:
    """``--keys DIR``, checked now (every robot's key pair there) rather than in every robot."""
    for robot in team:
        team_keys(folder, robot, scenario)
    return Path(folder)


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


def print_commands(scenario_path, hosts: Path, keys: Path, team, options, ports) -> None:
    import shlex

    from ..team.launch import commands

    click.echo(f"# hosts file: {hosts} (copy it to every machine; start each robot on its host)", err=True)
    click.echo(f"# keys: {keys} (copy every <id>.key to every machine, each <id>.key_secret to its robot's "
               "machine alone)", err=True)
    for line in commands(scenario_path, hosts, Path("."), team, options, ports, plugin_modules()).values():
        click.echo(shlex.join(["abte", *line[3:]]))


@dataclasses.dataclass(frozen=True)
class Mission:
    """What every robot of a team started here shares: the project as read once, the endpoints, the
    keys' folder, the mission's epoch; and each robot's settings (its own Groot2 port)."""

    scenario: object
    project: object
    addresses: dict
    keys: Path
    epoch: bytes
    settings: dict
    grammar: object

    def run(self, robot: str, part: Path) -> None:
        """One robot's run, as ``abte robot`` runs it: in a process forked from the team's."""
        run_robot(self.scenario, self.project, robot, self.addresses, team_keys(str(self.keys), robot, self.scenario),
                  self.epoch, self.settings[robot], part, self.grammar)


def run_parts(mission: Mission, parts: Path, timeout: float):
    """Start every robot (forked from this process: the project is read once and nothing starts twice),
    reap them all (at the robots' own deadline and a grace period), gather the parts."""
    from ..team.launch import fork, gather, read_parts, reap

    began, scenario = time.monotonic(), mission.scenario
    procs = fork(list(mission.addresses), lambda robot: mission.run(robot, parts), parts)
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
    return gather(scenario, mission.project, parts, records), log_lines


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
        if record.get("buried"):
            lines.append(f"{robot}: found dead by its peers; gave up {' '.join(record['abandoned']) or 'nothing'}")
        rejected = {r: n for r, n in record["bus"]["rejected"].items() if r not in ("duplicate", "retransmitted")}
        if record["bus"].get("refused_connections") or rejected:  # (a lossy link's doubles are no news)
            refused = ", ".join(f"{reason} {n}" for reason, n in sorted(rejected.items()))
            lines.append(f"{robot}: refused {record['bus'].get('refused_connections', 0)} connections without a "
                         f"team key; messages refused: {refused or 'none'}")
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
