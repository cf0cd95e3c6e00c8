"""A hostile process on the robots' own machine, with the project's packet code (tests/test_team.py).

    python tests/attacker.py ATTACK HOSTS KEYS

runs ATTACK against every robot of the hosts file until it is terminated:

- ``appointment``, ``bid``, ``auction``, ``heartbeats``: forged packets "from" the team's robots (a Task
  Appointment from the auctioneer, a bid that wins everything, a fake auction, heartbeats saying every
  robot is alive and done), over a plain socket and over a CURVE socket with a key of its own;
- ``flood``: 20 connections sending 1.5 MB messages, half of them ZeroMQ sockets, half raw TCP;
- ``replay``: a robot left over from an earlier mission, with R4-1's real key but that mission's epoch,
  sending what it sent then (heartbeats, a bid, an appointment).

It needs no key but the public ones (``KEYS/*.key``), except for ``replay``, which takes R4-1's pair.
"""

from __future__ import annotations

import json
import socket
import sys
import time
from pathlib import Path

import zmq
import zmq.auth

from abte_dsl.command.protocol import (CapabilityInstruction, RobotState, TaskAppointment, TaskInstruction,
                                       TaskSpec, encode)
from abte_dsl.command.wire import envelope, new_epoch

TASKS = ("T1", "T2", "T3", "T4")


def hosts(path: str) -> dict[str, str]:
    return dict(line.split() for line in Path(path).read_text().splitlines() if line.strip())


def beat(done=TASKS) -> bytes:
    return json.dumps({"v": 2, "at": time.time(), "phase": "finished", "held": list(done), "done": list(done),
                       "late": [], "acks": {}, "dead": ["R1-1", "R4-1"], "auction": 1}).encode()


def forged(attack: str, robots: list[str]) -> list[tuple[bytes, bytes]]:
    """(channel, payload) of what the attack sends, in the names of the team's robots."""
    chief, other = robots[0], robots[-1]
    rich = RobotState(other, "R4", 1000, {"Excavation": 100, "Communication": 100, "Transportation": 100,
                                          "Search": 100}, 16, 16, 1e6, 500)
    packets = {
        "appointment": [TaskAppointment("A1", chief, ((chief, ()), (other, TASKS)), (), attempt)
                        for attempt in range(1, 4)],
        "bid": [CapabilityInstruction("A1", other, rich, attempt) for attempt in range(1, 4)],
        "auction": [TaskInstruction("A1", other, (TaskSpec("T9", "Search", 1, 1),), time.time() + 60,
                                    time.time() + 120),
                    TaskInstruction("X1", chief, (TaskSpec("T1", "Excavation", 14, 10),), time.time() + 60,
                                    time.time() + 120)],
    }
    if attack == "heartbeats":
        return [(b"beat", beat())]
    return [(b"packet", encode(p)) for p in packets[attack]]


def curve_socket(context, server_key: bytes, pair=None):
    sock = context.socket(zmq.PUSH)
    sock.curve_publickey, sock.curve_secretkey = pair or zmq.curve_keypair()
    sock.curve_serverkey = server_key
    return sock


def forge(attack: str, addresses: dict[str, str], keys: Path) -> None:
    context = zmq.Context()
    socks = []
    for robot, address in addresses.items():
        server, _ = zmq.auth.load_certificate(keys / f"{robot}.key")
        for sock in (context.socket(zmq.PUSH), curve_socket(context, server)):
            sock.setsockopt(zmq.SNDHWM, 10)
            sock.connect(address)
            socks.append(sock)
    messages, seq = forged(attack, list(addresses)), 0
    while True:
        for sock in socks:
            for channel, payload in messages:
                seq += 1
                try:
                    sock.send_multipart([channel, envelope(new_epoch(), seq), payload], zmq.NOBLOCK)
                except zmq.Again:
                    pass
        time.sleep(0.02)


def flood(addresses: dict[str, str]) -> None:
    blob = b"\xff" * 1_500_000
    context = zmq.Context()
    zmq_socks, raw = [], []
    for k in range(20):
        address = list(addresses.values())[k % len(addresses)]
        if k % 2:
            sock = context.socket(zmq.PUSH)
            sock.setsockopt(zmq.SNDHWM, 4)
            sock.connect(address)
            zmq_socks.append(sock)
        else:
            raw.append(address.removeprefix("tcp://").rsplit(":", 1))
    while True:
        for sock in zmq_socks:
            try:
                sock.send_multipart([b"packet", blob], zmq.NOBLOCK)
            except zmq.Again:
                pass
        for host, port in raw:
            try:
                with socket.create_connection((host, int(port)), timeout=0.2) as conn:
                    conn.sendall(blob)
            except OSError:
                pass


def replay(addresses: dict[str, str], keys: Path) -> None:
    """R4-1 of an earlier mission: the real key, the old epoch, what it said then."""
    context = zmq.Context()
    pair = zmq.auth.load_certificate(keys / "R4-1.key_secret")
    old, seq = new_epoch(), 0
    state = RobotState("R4-1", "R4", 10, {"Search": 10}, 2, 10, 500, 500)
    said = [(b"beat", beat()), (b"packet", encode(CapabilityInstruction("A1", "R4-1", state))),
            (b"packet", encode(TaskAppointment("A1", "R4-1", (("R4-1", TASKS),))))]
    socks = []
    for robot, address in addresses.items():
        if robot != "R4-1":
            server, _ = zmq.auth.load_certificate(keys / f"{robot}.key")
            sock = curve_socket(context, server, pair)
            sock.connect(address)
            socks.append(sock)
    while True:
        for sock in socks:
            for channel, payload in said:
                seq += 1
                sock.send_multipart([channel, envelope(old, seq), payload])
        time.sleep(0.02)


def main(attack: str, hosts_path: str, keys: str) -> None:
    addresses = hosts(hosts_path)
    if attack == "flood":
        flood(addresses)
    elif attack == "replay":
        replay(addresses, Path(keys))
    else:
        forge(attack, addresses, Path(keys))


if __name__ == "__main__":
    main(*sys.argv[1:])
