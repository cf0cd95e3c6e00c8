"""How a simulation runs, as opposed to what it runs: the runtime that ticks the trees, the trace, injected
faults, Groot2 and pacing.

What a simulation runs — the scenario, each robot's tree, the allocation (or none, and robots claim the
nearest idle task), the palette that reads the trees, a re-auction for failed robots — are the arguments
of :func:`~abte_dsl.world.simulate.simulate`; how it runs is one :class:`SimulationOptions` record, which
travels unchanged from the command line through the pipeline and the baselines. The record checks itself
when made, so a bad choice fails before any tree is loaded.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from ..errors import AbteError, check_choice


class Runtime(StrEnum):
    """What ticks the trees in the world: our pure-Python engine (:mod:`abte_dsl.runtime`, the one the
    GE's fitness uses) or the real BehaviorTree.CPP (:mod:`abte_dsl.runtime.btcpp`)."""

    OURS = "ours"
    BTCPP = "btcpp"


@dataclass(frozen=True)
class SimulationOptions:
    """``trace=False`` records no per-node trace (faster); ``failures`` injects faults, (robot id, time on
    its clock at which it fails) pairs; ``groot_port`` publishes team robot ``k``'s tree to Groot2 on
    ``groot_port + 2k``, from our runtime on ``groot_host`` (loopback by default; ``*`` is every interface),
    from BT.CPP through its own publisher, which listens on every interface; ``tick_delay`` pauses after
    each root tick, in wall-clock seconds, so a watcher can follow a run that would otherwise end in
    milliseconds; ``btlog`` records each robot's tree as BT.CPP's FileLogger2 does (the ``.btlog`` Groot2
    replays: the tree a robot starts with, on its clock with our runtime, on wall time with BT.CPP's). A
    runtime given by its name is stored as its :class:`Runtime`."""

    runtime: Runtime = Runtime.OURS
    trace: bool = True
    failures: tuple[tuple[str, float], ...] = ()
    groot_port: int | None = None
    tick_delay: float = 0.0
    groot_host: str = "127.0.0.1"
    btlog: bool = False
    future: object = None  # the draw of a stochastic world (a plugin's) the run is in; None: the scenario's seed

    def __post_init__(self) -> None:
        object.__setattr__(self, "runtime", check_choice(self.runtime, Runtime, "runtime"))
        if self.tick_delay < 0:
            raise AbteError(f"tick delay {self.tick_delay} is negative", hint="pause 0 seconds or more")
