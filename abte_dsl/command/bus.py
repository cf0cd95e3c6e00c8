"""The link between robots: per-robot mailboxes on a bus, with deadlines and fault injection.

Two buses share one :class:`Mailbox` and one fault model and differ only in time:

- :class:`ThreadedBus`: each robot runs in its own thread, as in the paper's experiments; the clock is real
  (``time.monotonic``), a waiting robot blocks on its mailbox's ``Condition`` until a packet arrives or its
  deadline passes -- no polling, no ``sleep``.
- :class:`SimulatedBus`: one thread and a simulated clock that moves only when :meth:`SimulatedBus.advance`
  says so; packets arrive after a fixed latency. Same inputs, same run, which the tests and the pipeline
  rely on.

A robot's control loop is a :class:`Ticker`: ``tick()`` does what can be done now and says whether the
robot is finished, ``wake_at()`` names the next deadline it cares about. ``Bus.run`` drives tickers the way
a behavior tree is ticked: a blocking node returns RUNNING and the loop sleeps until something can change.

Packets are screened when they arrive (see :class:`abte_dsl.command.screen.Screen`); a refused packet is logged
and counted by reason in :meth:`Bus.stats`, never raised. A mailbox answers a retransmission by itself (the
answer a role gave with :meth:`Mailbox.reply` is sent again), the way a network stack re-acknowledges, so
a robot whose tree has moved on -- or finished -- still confirms what it received. The fault model lives in
:mod:`abte_dsl.command.faults` (``Faults`` and ``Rule`` are importable from here too).
"""

from __future__ import annotations

import heapq
import logging
import math
import threading
import time
from collections import Counter, deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Protocol

from .faults import Faults, Link, Rule
from .protocol import Packet, Reason, Rejection, decode, encode
from .screen import Expectation, Screen

__all__ = ["Bus", "BusStats", "Faults", "Mailbox", "Rule", "SimulatedBus", "ThreadedBus", "Ticker"]

log = logging.getLogger(__name__)

EXPECTED_ON_A_LOSSY_LINK = (Reason.DUPLICATE, Reason.RETRANSMITTED)  # logged at INFO, the others at WARNING

@dataclass(frozen=True)
class BusStats:
    """Counters since the bus was made: packets per outcome, and rejections per reason."""

    sent: int
    delivered: int
    dropped: int
    duplicated: int
    rejected: dict[str, int]


class Ticker(Protocol):
    """One robot's control loop as the bus drives it."""

    mailbox: Mailbox

    def tick(self) -> bool:
        """Do what can be done now; True once this robot is finished."""

    def wake_at(self) -> float:
        """The next bus time at which ticking could change something without a packet (inf: none)."""


class Mailbox:
    """One robot's end of the bus: sends, screened arrivals queued by kind, and waiting for them."""

    def __init__(self, bus: Bus, robot: str):
        self.robot = robot
        self._bus = bus
        self._cond = threading.Condition()
        self._screen = Screen()
        self._queues: dict[str, deque[Packet]] = {}
        self._arrivals = 0
        self._rejected: Counter[str] = Counter()
        self._answers: dict[tuple[str, str, str], Packet] = {}

    def now(self) -> float:
        return self._bus.now()

    def send(self, to: str, packet: Packet) -> None:
        self._bus.transmit(self.robot, (to,), packet)

    def reply(self, request: Packet, answer: Packet) -> None:
        """Send ``answer`` to ``request``'s sender now, and again whenever a retransmission of it arrives."""
        with self._cond:
            self._answers[(request.kind, request.auction, request.sender)] = answer
        self.send(request.sender, answer)

    def broadcast(self, packet: Packet) -> None:
        """To every robot on the bus, this one included (the auctioneer is also a bidder)."""
        self._bus.transmit(self.robot, self._bus.members, packet)

    def expect(self, kind: str, auction: str | None = None, senders: Iterable[str] | None = None,
               until: float = math.inf) -> None:
        """Start admitting ``kind`` packets; set it before sending whatever provokes them."""
        group = None if senders is None else frozenset(senders)
        with self._cond:
            self._screen.expect(Expectation(kind, auction, group, until))

    def close(self, kind: str) -> None:
        """Stop admitting ``kind``: from now on such packets are late or foreign."""
        with self._cond:
            self._screen.close(kind)

    def take(self, kind: str) -> Packet | None:
        """The oldest admitted ``kind`` packet, or None; never blocks (a node's tick calls it)."""
        with self._cond:
            queue = self._queues.get(kind)
            packet = queue.popleft() if queue else None
        if packet is not None:
            self._bus.note_activity()
        return packet

    def waiting(self, kind: str) -> int:
        """How many admitted ``kind`` packets wait to be taken."""
        with self._cond:
            return len(self._queues.get(kind, ()))

    def take_all(self, kind: str) -> list[Packet]:
        out = []
        while (packet := self.take(kind)) is not None:
            out.append(packet)
        return out

    @property
    def arrivals(self) -> int:
        """How many packets were admitted so far; pass it to :meth:`wait` to sleep until the next one."""
        with self._cond:
            return self._arrivals

    @property
    def rejected(self) -> Counter[str]:
        with self._cond:
            return Counter(self._rejected)

    def wait(self, since: int, until: float) -> None:
        """Block until a packet is admitted after ``since`` arrivals, or the bus clock reaches ``until``."""
        if not self._bus.blocking:
            raise RuntimeError("a simulated bus never blocks: drive its robots with SimulatedBus.run")
        with self._cond:
            while self._arrivals == since:
                left = until - self._bus.now()
                if left <= 0:
                    return
                self._cond.wait(None if math.isinf(left) else left)

    def deliver(self, data: bytes, sender: str | None = None) -> None:
        """Called by the bus when bytes reach this robot: screen them, then queue, answer or count the refusal.
        ``sender`` is who sent them, when the bus knows it (a network bus: the robot whose key
        authenticated them); a packet naming another sender is then refused as forged."""
        answer = None
        with self._cond:
            verdict = self._screen.admit(data, self._bus.now(), self._bus.decode, sender)
            if isinstance(verdict, Rejection):
                self._rejected[verdict.reason.value] += 1
                answer = self._answer_to(verdict)
            else:
                self._queues.setdefault(verdict.kind, deque()).append(verdict)
                self._arrivals += 1
                self._cond.notify_all()
        if isinstance(verdict, Rejection):
            level = logging.INFO if verdict.reason in EXPECTED_ON_A_LOSSY_LINK else logging.WARNING
            source = f", from {sender}" if sender and sender != verdict.sender else ""
            self._bus.refusals.note(self.robot, sender or verdict.sender or "?", level,
                                    f"{self.robot} {verdict} ({len(data)} bytes{source})")
            self._bus.note_rejection(verdict.reason)
        else:
            self._bus.note_delivery()
        if answer is not None:
            self.send(verdict.sender, answer)

    def _answer_to(self, refusal: Rejection) -> Packet | None:
        if refusal.reason is not Reason.RETRANSMITTED:
            return None
        return self._answers.get((refusal.kind, refusal.auction, refusal.sender))


class RefusalLog:
    """The log of refused messages, at most one line per receiving robot and peer every ``interval``
    seconds (wall clock): a peer sending garbage in a loop costs the log a line every few seconds, each
    saying how many refusals it stands for, never the content of any."""

    MAX_PEERS = 1024  # names a forged packet may claim: beyond this many, the oldest are forgotten

    def __init__(self, interval: float = 5.0, clock=time.monotonic):
        self.interval, self.clock = interval, clock
        self._lock = threading.Lock()
        self._last: dict[tuple[str, str], tuple[float, int]] = {}  # -> (logged at, refusals not logged since)

    def note(self, robot: str, peer: str, level: int, text: str) -> None:
        now = self.clock()
        with self._lock:
            at, skipped = self._last.get((robot, peer), (-math.inf, 0))
            if now - at < self.interval:
                self._last[(robot, peer)] = (at, skipped + 1)
                return
            if len(self._last) >= self.MAX_PEERS:
                self._last.pop(next(iter(self._last)))
            self._last[(robot, peer)] = (now, 0)
        more = f" (and {skipped} more refused from {peer} since the last line)" if skipped else ""
        log.log(level, "%s%s", text, more)


class Bus:
    """What both buses share: membership, counters and the fault model; subclasses own time and delivery."""

    blocking = False

    def __init__(self, faults: Faults = Faults(), latency: float = 0.0):
        self.faults = faults
        self.latency = latency
        self.refusals = RefusalLog()
        self._lock = threading.Lock()
        self._link = Link(faults)
        self._mailboxes: dict[str, Mailbox] = {}
        self._counts: Counter[str] = Counter()
        self._activity = 0
        # A broadcast puts the same bytes in every mailbox: decoded once, its (frozen) packet is shared, so
        # a TaskInstruction of n tasks to r robots costs n records, not r x n.
        memo = lru_cache(maxsize=8)(decode)
        self.decode = lambda data: memo(data) if isinstance(data, (bytes, str)) else decode(data)

    # ---- membership and counters
    def join(self, robot: str) -> Mailbox:
        if robot in self._mailboxes:
            raise ValueError(f"robot {robot} joined the bus twice")
        self._mailboxes[robot] = box = Mailbox(self, robot)
        return box

    def leave(self, robot: str) -> None:
        """Take a robot off the bus (it died): broadcasts skip it, packets sent to it are dropped."""
        self._mailboxes.pop(robot, None)

    @property
    def members(self) -> tuple[str, ...]:
        return tuple(self._mailboxes)

    def mailbox(self, robot: str) -> Mailbox:
        return self._mailboxes[robot]

    def stats(self) -> BusStats:
        with self._lock:
            c = self._counts
            rejected = {r.value: c[f"rejected.{r.value}"] for r in Reason if c[f"rejected.{r.value}"]}
            return BusStats(c["sent"], c["delivered"], c["dropped"], c["duplicated"], rejected)

    def _count(self, key: str, n: int = 1) -> None:
        with self._lock:
            self._counts[key] += n
            self._activity += 1

    def note_delivery(self) -> None:
        self._count("delivered")

    def note_rejection(self, reason: Reason) -> None:
        self._count(f"rejected.{reason.value}")

    def note_activity(self) -> None:
        with self._lock:
            self._activity += 1

    # ---- sending
    def transmit(self, sender: str, recipients: Sequence[str], packet: Packet) -> None:
        """Encode once, apply the faults per recipient, and hand the copies to :meth:`schedule`."""
        data = encode(packet)
        for to in recipients:
            if not self.reaches(to):
                self._count("sent")
                self._count("dropped")
                continue
            for delay in self._fate(sender, to, packet.kind):
                self.schedule(to, data, self.latency + delay)

    def reaches(self, robot: str) -> bool:
        """Whether a packet sent to ``robot`` can arrive (a network bus reaches robots in other processes)."""
        return robot in self._mailboxes

    def inject(self, to: str, data: bytes, delay: float = 0.0) -> None:
        """Put raw bytes on the wire to ``to``, past the fault model: how tests forge bad packets."""
        self._count("sent")
        self.schedule(to, data, delay)

    def _fate(self, sender: str, to: str, kind: str) -> list[float]:
        """The extra delays of the copies that reach ``to`` (see :meth:`Link.fate`), counted."""
        with self._lock:
            fate = self._link.fate(sender, to, kind)
            self._counts["sent"] += 1
            self._counts["dropped"] += not fate
            self._counts["duplicated"] += max(0, len(fate) - 1)
            self._activity += 1
            return fate

    # ---- for subclasses
    def now(self) -> float:
        raise NotImplementedError

    def schedule(self, to: str, data: bytes, delay: float) -> None:
        raise NotImplementedError

    def run(self, tickers: Sequence[Ticker], timeout: float = math.inf) -> tuple[str, ...]:
        """Drive every ticker until it finishes or ``timeout`` bus seconds pass; the robots left unfinished."""
        raise NotImplementedError


class ThreadedBus(Bus):
    """Real time, one thread per robot; a delayed packet rides a ``threading.Timer``."""

    blocking = True

    def __init__(self, faults: Faults = Faults(), latency: float = 0.0):
        super().__init__(faults, latency)
        self._t0 = time.monotonic()
        self._timers: list[threading.Timer] = []

    def now(self) -> float:
        return time.monotonic() - self._t0

    def schedule(self, to: str, data: bytes, delay: float) -> None:
        box = self._mailboxes[to]
        if delay <= 0:
            box.deliver(data)
            return
        timer = threading.Timer(delay, box.deliver, (data,))
        timer.daemon = True
        with self._lock:
            self._timers.append(timer)
        timer.start()

    def run(self, tickers: Sequence[Ticker], timeout: float = 10.0) -> tuple[str, ...]:
        if not math.isfinite(timeout):
            raise ValueError("a threaded run needs a finite timeout: it is a real-time bound")
        stop = self.now() + timeout
        outcome: dict[str, BaseException | bool] = {}
        threads = [threading.Thread(target=self._loop, args=(t, stop, outcome), daemon=True,
                                    name=f"robot-{t.mailbox.robot}") for t in tickers]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(max(0.0, stop - self.now()) + 1.0)
        self.flush(max(0.0, stop - self.now()))
        for robot, result in outcome.items():
            if isinstance(result, BaseException):
                raise RuntimeError(f"robot {robot} failed") from result
        return tuple(t.mailbox.robot for t in tickers if outcome.get(t.mailbox.robot) is not True)

    def _loop(self, ticker: Ticker, stop: float, outcome: dict) -> None:
        box = ticker.mailbox
        try:
            while True:
                since = box.arrivals
                if ticker.tick():
                    outcome[box.robot] = True
                    return
                if self.now() >= stop:
                    outcome[box.robot] = False
                    return
                box.wait(since, min(ticker.wake_at(), stop))
        except BaseException as err:  # reported by run() in the caller's thread
            outcome[box.robot] = err

    def flush(self, timeout: float = 1.0) -> None:
        """Let delayed packets still in flight arrive (so late ones get counted), waiting at most ``timeout``."""
        with self._lock:
            timers, self._timers = self._timers, []
        end = time.monotonic() + timeout
        for timer in timers:
            timer.join(max(0.0, end - time.monotonic()))


@dataclass(order=True)
class _Flight:
    at: float
    seq: int
    to: str = field(compare=False)
    data: bytes = field(compare=False)


class SimulatedBus(Bus):
    """Simulated time on one thread: packets land ``latency`` (+ rule delays) after they are sent."""

    def __init__(self, faults: Faults = Faults(), latency: float = 0.001, start: float = 0.0):
        super().__init__(faults, latency)
        self._clock = start
        self._flights: list[_Flight] = []
        self._seq = 0

    def now(self) -> float:
        return self._clock

    def schedule(self, to: str, data: bytes, delay: float) -> None:
        if delay <= 0:
            self._mailboxes[to].deliver(data)
            return
        self._seq += 1
        heapq.heappush(self._flights, _Flight(self._clock + delay, self._seq, to, data))

    def next_arrival(self) -> float:
        return self._flights[0].at if self._flights else math.inf

    def advance(self, to: float) -> None:
        """Move the clock to ``to``, delivering every packet due on the way at its own arrival time."""
        if to < self._clock:
            raise ValueError(f"the clock cannot go back from {self._clock} to {to}")
        while self._flights and self._flights[0].at <= to:
            flight = heapq.heappop(self._flights)
            self._clock = flight.at
            self._mailboxes[flight.to].deliver(flight.data)
        self._clock = to

    def flush(self) -> None:
        """Deliver every packet still in flight, advancing the clock to the last arrival."""
        while self._flights:
            self.advance(self.next_arrival())

    def run(self, tickers: Sequence[Ticker], timeout: float = math.inf) -> tuple[str, ...]:
        """Discrete events: tick everyone while anything changes, then jump to the next arrival or deadline.

        loop:
            tick every unfinished robot (in team order)
            if a robot finished, or a packet was sent, delivered or taken: tick again at the same time
            else: advance the clock to min(next arrival, earliest wake_at); stop if that is past the timeout
        finally deliver what is still in flight, so late packets are counted
        """
        stop = self._clock + timeout
        pending = list(tickers)
        while pending:
            before = self._activity
            still = [t for t in pending if not t.tick()]
            if len(still) == len(pending) and self._activity == before:
                nxt = min([self.next_arrival(), *(t.wake_at() for t in still)])
                if nxt > stop or math.isinf(nxt):
                    break
                if nxt <= self._clock:
                    raise RuntimeError(f"robots {[t.mailbox.robot for t in still]} wait for the past")
                self.advance(nxt)
            pending = still
        self.flush()
        return tuple(t.mailbox.robot for t in pending)
