"""The cost model of the paper (Eq. 1-4), shared by the auction's bids and the world's execution.

A robot at ``L`` with speed ``V``, energy ``E`` (of ``E0``) and capability ``C`` for a task's type, for a
task at ``l`` with energy rate ``mu`` and workload ``sigma``, on a map with energy factor ``f``::

    Pc = |l.x - L.x| + |l.y - L.y|          path
    Tc = Pc / V + sigma / C                 time
    Ec = f * Pc + mu * sigma / C            energy
    B  = (E - Ec) / E0 * 100 * 1 / Tc       bid

A robot neither bids on nor executes a task that would leave it below ``RESERVE`` of E0, and
``CheckState`` fails at or below ``CHECK_THRESHOLD`` of E0.
"""

from __future__ import annotations

RESERVE = 0.05
CHECK_THRESHOLD = 0.10


def path_cost(x0: float, y0: float, x1: float, y1: float) -> float:
    return abs(x1 - x0) + abs(y1 - y0)


def travel_time(distance: float, speed: float) -> float:
    return distance / speed


def travel_energy(distance: float, energy_factor: float) -> float:
    return energy_factor * distance


def execution_time(workload: float, capability: float) -> float:
    return workload / capability


def execution_energy(energy_rate: float, workload: float, capability: float) -> float:
    return energy_rate * workload / capability


def task_time(distance: float, speed: float, workload: float, capability: float) -> float:
    """``Tc``: travel there, then execute."""
    return travel_time(distance, speed) + execution_time(workload, capability)


def task_energy(distance: float, energy_factor: float, energy_rate: float, workload: float,
                capability: float) -> float:
    """``Ec``: travel there, then execute."""
    return travel_energy(distance, energy_factor) + execution_energy(energy_rate, workload, capability)


def bid(energy: float, cost: float, initial_energy: float, time: float) -> float:
    """``B``: remaining energy share (in %) per unit of time."""
    return (energy - cost) / initial_energy * 100.0 / time


def affordable(energy: float, cost: float, initial_energy: float) -> bool:
    """The reserve rule: never end a task below ``RESERVE`` of E0."""
    return energy - cost >= RESERVE * initial_energy
