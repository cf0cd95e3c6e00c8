"""The three-way handshake's packets (paper §2.1-2.2), their JSON wire form, and the screen that admits them.

1. ``TaskInstruction``       auctioneer -> all: the tasks, and the deadlines for replies and appointment.
2. ``CapabilityInstruction`` bidder -> auctioneer: the bidder's state ``S_i = {V, C, L, E}``.
3. ``TaskAppointment``       auctioneer -> all: the allocation, as task ids per robot.
4. ``AppointmentAck``        bidder -> auctioneer: the appointment arrived (version 2 adds it).

Packets are frozen records validated on construction, so a bad one cannot exist in memory; every packet
carries the protocol version, its auction id, its sender and its ``attempt`` (1, then 2, 3, ... for each
retransmission of the same packet). A robot never trusts its link: ``decode`` turns bytes into a packet or
a :class:`Rejection` (malformed, wrong version), and a :class:`~abte_dsl.command.screen.Screen` held by each
robot's mailbox adds the checks that need the robot's own view (foreign auction, duplicate, retransmitted,
late, unexpected). A rejection is a value, logged and counted by the mailbox, so a bad packet can never
raise inside a robot's control loop.

Deadlines are absolute times on the bus clock (real seconds for the threaded bus, simulated time for the
simulated one); every robot of one bus reads the same clock.
"""

from __future__ import annotations

import json
import math
import reprlib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from enum import Enum

from ..errors import PacketError

VERSION = 2
MAX_PACKET_BYTES = 8 * 1024 * 1024
MAX_NAME_SHOWN = 64  # of a refused packet's kind, auction and sender, the characters a rejection keeps
MAX_DETAIL_SHOWN = 160  # of the reason's detail


# ----------------------------------------------------------------------------------------------- records

_REPR = reprlib.Repr()  # (Python 3.11's takes no keywords)
_REPR.maxstring = _REPR.maxother = 40
_REPR.maxlist = _REPR.maxdict = 4
_REPR.maxlevel = 2


def _shown(value) -> str:
    """``repr(value)`` cut short: a message quotes what it refuses, never a megabyte of it."""
    return _REPR.repr(value)


def _number(owner: str, name: str, value, *, least: float | None = None, above: float | None = None) -> float:
    """``value`` as a finite float, or a :class:`PacketError` naming the field and what is allowed."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PacketError(f"{owner}: {name} must be a number, not {_shown(value)}")
    value = float(value)
    if not math.isfinite(value):
        raise PacketError(f"{owner}: {name} must be finite, not {_shown(value)}")
    if least is not None and value < least:
        raise PacketError(f"{owner}: {name} must be >= {least:g}, not {value:g}")
    if above is not None and value <= above:
        raise PacketError(f"{owner}: {name} must be > {above:g}, not {value:g}")
    return value


def _name(owner: str, what: str, value) -> str:
    if not isinstance(value, str) or not value or value != value.strip():
        raise PacketError(f"{owner}: {what} must be a non-empty name without surrounding spaces, not {_shown(value)}")
    return value


def _set(record, name: str, value) -> None:
    object.__setattr__(record, name, value)


@dataclass(frozen=True, slots=True)
class TaskSpec:
    """A task as the auction sees it: ``Tk_m = {l, t, p, tau, mu, sigma}``; ``time_limit`` None is no limit."""

    id: str
    type: str
    x: float
    y: float
    priority: float = 1.0
    time_limit: float | None = None
    energy_rate: float = 100.0
    workload: float = 100.0

    def __post_init__(self) -> None:
        _name("task", "id", self.id)
        who = f"task {self.id}"
        _name(who, "type", self.type)
        for name in ("x", "y", "priority"):
            _set(self, name, _number(who, name, getattr(self, name)))
        if self.time_limit is not None:
            _set(self, "time_limit", _number(who, "time_limit", self.time_limit, least=0))
        _set(self, "energy_rate", _number(who, "energy_rate", self.energy_rate, least=0))
        _set(self, "workload", _number(who, "workload", self.workload, above=0))


@dataclass(frozen=True, slots=True)
class RobotState:
    """A bidder's report ``S_i``: what the bid needs and nothing else (``Tk`` travels in the appointment)."""

    id: str
    type: str
    speed: float
    capabilities: tuple[tuple[str, float], ...]
    x: float
    y: float
    energy: float
    initial_energy: float
    energy_factor: float = 5.0

    def __post_init__(self) -> None:
        _name("robot", "id", self.id)
        who = f"robot {self.id}"
        _name(who, "type", self.type)
        _set(self, "speed", _number(who, "speed", self.speed, above=0))
        _set(self, "capabilities", _capabilities(who, self.capabilities))
        for name in ("x", "y"):
            _set(self, name, _number(who, name, getattr(self, name)))
        _set(self, "energy", _number(who, "energy", self.energy, least=0))
        _set(self, "initial_energy", _number(who, "initial_energy", self.initial_energy, above=0))
        _set(self, "energy_factor", _number(who, "energy_factor", self.energy_factor, least=0))

    def capability(self, task_type: str) -> float:
        """``C_k`` for a task type; 0 (cannot do it) for a type the robot does not list."""
        return dict(self.capabilities).get(task_type, 0.0)


def _capabilities(who: str, value) -> tuple[tuple[str, float], ...]:
    pairs = tuple(value.items()) if isinstance(value, Mapping) else tuple(tuple(p) for p in value)
    seen: set[str] = set()
    out = []
    for pair in pairs:
        if len(pair) != 2:
            raise PacketError(f"{who}: a capability is a (task type, value) pair, not {_shown(pair)}")
        kind = _name(who, "capability task type", pair[0])
        if kind in seen:
            raise PacketError(f"{who}: capability for {kind} given twice")
        seen.add(kind)
        out.append((kind, _number(who, f"capability {kind}", pair[1], least=0)))
    return tuple(out)


def _unique(owner: str, what: str, ids: Iterable[str]) -> None:
    seen: set[str] = set()
    for one in ids:
        if one in seen:
            raise PacketError(f"{owner}: {what} {one} appears twice")
        seen.add(one)


@dataclass(frozen=True, slots=True)
class TaskInstruction:
    """First handshake: the tasks for sale; replies count until ``reply_by``, the appointment until ``appoint_by``."""

    auction: str
    sender: str
    tasks: tuple[TaskSpec, ...]
    reply_by: float
    appoint_by: float
    attempt: int = 1
    version: int = VERSION
    _by_id: dict[str, TaskSpec] | None = field(default=None, init=False, repr=False, compare=False)
    kind = "TaskInstruction"

    def __post_init__(self) -> None:
        _header(self)
        _set(self, "tasks", tuple(self.tasks))
        if not all(isinstance(t, TaskSpec) for t in self.tasks):
            raise PacketError("TaskInstruction: tasks must be TaskSpec records")
        _unique("TaskInstruction", "task", (t.id for t in self.tasks))
        _set(self, "reply_by", _number("TaskInstruction", "reply_by", self.reply_by))
        _set(self, "appoint_by", _number("TaskInstruction", "appoint_by", self.appoint_by))
        if self.appoint_by < self.reply_by:
            raise PacketError("TaskInstruction: appoint_by must not come before reply_by")

    def task(self, task_id: str) -> TaskSpec | None:
        """The task of that id, or None; the index is made once, on the first look-up, and shared by every
        robot that received this packet (a bus decodes a broadcast once)."""
        if self._by_id is None:
            _set(self, "_by_id", {t.id: t for t in self.tasks})
        return self._by_id.get(task_id)


@dataclass(frozen=True, slots=True)
class CapabilityInstruction:
    """Second handshake: the bidder's state, from which the auctioneer computes its bids."""

    auction: str
    sender: str
    state: RobotState
    attempt: int = 1
    version: int = VERSION
    kind = "CapabilityInstruction"

    def __post_init__(self) -> None:
        _header(self)
        if not isinstance(self.state, RobotState):
            raise PacketError("CapabilityInstruction: state must be a RobotState")
        if self.state.id != self.sender:
            raise PacketError(f"CapabilityInstruction: {self.sender} reports the state of {self.state.id}")


@dataclass(frozen=True, slots=True)
class TaskAppointment:
    """Third handshake: task ids per robot in execution order, and the tasks nobody could afford."""

    auction: str
    sender: str
    assignments: tuple[tuple[str, tuple[str, ...]], ...]
    unallocated: tuple[str, ...] = ()
    attempt: int = 1
    version: int = VERSION
    kind = "TaskAppointment"

    def __post_init__(self) -> None:
        _header(self)
        pairs = tuple((_name("TaskAppointment", "robot", r), tuple(ts)) for r, ts in self.assignments)
        _set(self, "assignments", pairs)
        _set(self, "unallocated", tuple(self.unallocated))
        _unique("TaskAppointment", "robot", (r for r, _ in pairs))
        _unique("TaskAppointment", "task", [*(t for _, ts in pairs for t in ts), *self.unallocated])

    def tasks_of(self, robot: str) -> tuple[str, ...]:
        return dict(self.assignments).get(robot, ())


@dataclass(frozen=True, slots=True)
class AppointmentAck:
    """The bidder's answer to the appointment: it arrived, so its tasks are this robot's to execute."""

    auction: str
    sender: str
    attempt: int = 1
    version: int = VERSION
    kind = "AppointmentAck"

    def __post_init__(self) -> None:
        _header(self)


Packet = TaskInstruction | CapabilityInstruction | TaskAppointment | AppointmentAck
KINDS: dict[str, type] = {k.kind: k for k in (TaskInstruction, CapabilityInstruction, TaskAppointment,
                                              AppointmentAck)}
HEAD = ("v", "kind", "auction", "sender", "attempt")


def _header(packet) -> None:
    if packet.version != VERSION:
        raise PacketError(f"{packet.kind}: version {_shown(packet.version)}, this side speaks {VERSION}")
    _name(packet.kind, "auction", packet.auction)
    _name(packet.kind, "sender", packet.sender)
    if isinstance(packet.attempt, bool) or not isinstance(packet.attempt, int) or packet.attempt < 1:
        raise PacketError(f"{packet.kind}: attempt must be a whole number >= 1, not {_shown(packet.attempt)}")


# ------------------------------------------------------------------------------------------------- wire

def _task_wire(t: TaskSpec) -> dict:
    return {"id": t.id, "type": t.type, "x": t.x, "y": t.y, "priority": t.priority,
            "time_limit": t.time_limit, "energy_rate": t.energy_rate, "workload": t.workload}


def _state_wire(s: RobotState) -> dict:
    return {"id": s.id, "type": s.type, "speed": s.speed, "capabilities": dict(s.capabilities),
            "x": s.x, "y": s.y, "energy": s.energy, "initial_energy": s.initial_energy,
            "energy_factor": s.energy_factor}


def _body(packet: Packet) -> dict:
    if isinstance(packet, TaskInstruction):
        return {"tasks": [_task_wire(t) for t in packet.tasks], "reply_by": packet.reply_by,
                "appoint_by": packet.appoint_by}
    if isinstance(packet, CapabilityInstruction):
        return {"state": _state_wire(packet.state)}
    if isinstance(packet, AppointmentAck):
        return {}
    return {"assignments": [{"robot": r, "tasks": list(ts)} for r, ts in packet.assignments],
            "unallocated": list(packet.unallocated)}


def encode(packet: Packet) -> bytes:
    """The packet as compact UTF-8 JSON: ``{"v", "kind", "auction", "sender", "attempt", ...body}``."""
    head = {"v": packet.version, "kind": packet.kind, "auction": packet.auction, "sender": packet.sender,
            "attempt": packet.attempt}
    return json.dumps({**head, **_body(packet)}, separators=(",", ":"), allow_nan=False).encode()


def _strict(what: str, obj, keys: Iterable[str], optional: Iterable[str] = ()) -> dict:
    """``obj`` as a dict holding exactly ``keys`` (plus any of ``optional``): a typo is an error, not a default."""
    if not isinstance(obj, dict):
        raise PacketError(f"{what} must be an object")
    keys, optional = set(keys), set(optional)
    missing, extra = keys - obj.keys(), obj.keys() - keys - optional
    if missing or extra:
        raise PacketError(f"{what}: missing {sorted(missing)}, unknown {_shown(sorted(extra))}")
    return obj


def _task_from(obj) -> TaskSpec:
    return TaskSpec(**_strict("task", obj, ("id", "type", "x", "y"),
                              ("priority", "time_limit", "energy_rate", "workload")))


def _state_from(obj) -> RobotState:
    fields = _strict("state", obj, ("id", "type", "speed", "capabilities", "x", "y", "energy",
                                    "initial_energy"), ("energy_factor",))
    return RobotState(**fields)


def _list(what: str, value) -> list:
    if not isinstance(value, list):
        raise PacketError(f"{what} must be a list")
    return value


def _from_wire(obj: dict) -> Packet:
    kind = obj.get("kind")
    head = dict(auction=obj.get("auction"), sender=obj.get("sender"), attempt=obj.get("attempt"),
                version=obj.get("v"))
    if kind == "TaskInstruction":
        _strict(kind, obj, (*HEAD, "tasks", "reply_by", "appoint_by"))
        return TaskInstruction(tasks=tuple(_task_from(t) for t in _list("tasks", obj["tasks"])),
                               reply_by=obj["reply_by"], appoint_by=obj["appoint_by"], **head)
    if kind == "CapabilityInstruction":
        _strict(kind, obj, (*HEAD, "state"))
        return CapabilityInstruction(state=_state_from(obj["state"]), **head)
    if kind == "AppointmentAck":
        _strict(kind, obj, HEAD)
        return AppointmentAck(**head)
    _strict(str(kind), obj, (*HEAD, "assignments", "unallocated"))
    pairs = [_strict("assignment", a, ("robot", "tasks")) for a in _list("assignments", obj["assignments"])]
    return TaskAppointment(assignments=tuple((a["robot"], tuple(_list("tasks", a["tasks"]))) for a in pairs),
                           unallocated=tuple(_list("unallocated", obj["unallocated"])), **head)


# ------------------------------------------------------------------------------------------- rejection

class Reason(str, Enum):
    """Why a robot refused a packet; the bus counts rejections by these values."""

    MALFORMED = "malformed"    # not JSON, not a packet, or breaks a record's rules
    VERSION = "version"        # a protocol version this side does not speak
    FOREIGN = "foreign"        # an auction this robot does not take part in
    DUPLICATE = "duplicate"    # the same kind, auction, sender and attempt seen before
    RETRANSMITTED = "retransmitted"  # a later attempt of a packet already admitted (answered again)
    LATE = "late"              # arrived after this robot stopped waiting for it
    UNEXPECTED = "unexpected"  # a sender or kind this robot is not waiting for
    FORGED = "forged"          # names a sender other than the robot whose key authenticated it
    REPLAYED = "replayed"      # another mission's, or a sequence number already past (network bus)
    FLOOD = "flood"            # its sender is over its rate (network bus)


@dataclass(frozen=True, slots=True)
class Rejection:
    """A refused packet: the reason, a readable detail, and whatever of its header could be read."""

    reason: Reason
    detail: str
    kind: str | None = None
    auction: str | None = None
    sender: str | None = None

    def __post_init__(self) -> None:
        """Cut a long detail or name short: a packet's content never reaches a log in full."""
        if len(self.detail) > MAX_DETAIL_SHOWN:
            _set(self, "detail", f"{self.detail[:MAX_DETAIL_SHOWN]}... ({len(self.detail)} characters)")
        for name in ("kind", "auction", "sender"):
            value = getattr(self, name)
            if value is not None and len(value) > MAX_NAME_SHOWN:
                _set(self, name, value[:MAX_NAME_SHOWN] + "...")

    def __str__(self) -> str:
        parts = [self.kind or "packet", self.sender and f"from {self.sender}",
                 self.auction and f"in auction {self.auction}"]
        return f"rejected {' '.join(p for p in parts if p)}: {self.reason.value}: {self.detail}"


def decode(data: bytes | str) -> Packet | Rejection:
    """Bytes from the wire as a packet, or a rejection for malformed data and unknown versions; never raises.

    JSON nested deeper than the parser's recursion limit is malformed data like any other (RecursionError),
    and so is a 400-digit number that no float can hold (OverflowError).
    """
    if not isinstance(data, (bytes, str)):
        return Rejection(Reason.MALFORMED, f"not bytes but {type(data).__name__}")
    if len(data) > MAX_PACKET_BYTES:
        return Rejection(Reason.MALFORMED, f"{len(data)} bytes, more than {MAX_PACKET_BYTES}")
    try:
        obj = json.loads(data)
    except (ValueError, RecursionError) as err:
        return Rejection(Reason.MALFORMED, f"not JSON: {type(err).__name__}: {err}")
    if not isinstance(obj, dict):
        return Rejection(Reason.MALFORMED, "not a JSON object")
    head = _header_of(obj)
    if obj.get("v") != VERSION:
        return Rejection(Reason.VERSION, f"version {_shown(obj.get('v'))}, this side speaks {VERSION}", *head)
    if obj.get("kind") not in KINDS:
        return Rejection(Reason.MALFORMED, f"unknown kind {_shown(obj.get('kind'))} (one of {', '.join(KINDS)})", *head)
    try:
        return _from_wire(obj)
    except PacketError as err:
        return Rejection(Reason.MALFORMED, err.message, *head)
    except (TypeError, ValueError, KeyError, AttributeError, ArithmeticError, RecursionError) as err:
        return Rejection(Reason.MALFORMED, f"{type(err).__name__}: {err}", *head)


def _header_of(obj: dict) -> tuple[str | None, str | None, str | None]:
    pick = lambda key: obj.get(key) if isinstance(obj.get(key), str) else None
    return pick("kind"), pick("auction"), pick("sender")
