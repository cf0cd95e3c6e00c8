"""Every auction order on every shipped scenario (and on larger generated teams) gives the allocations it
gave before the auction kept a summary per round instead of every bid: ``golden/auctions.json`` was
recorded from the first, scalar implementation. A shipped scenario's record is the allocation and each
round's summary in full; a larger team's is the SHA-256 of the same JSON text.

``python tests/test_auction_golden.py`` writes the file again from the code as it is now.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest
from test_dynamic import charging

import abte_dsl as abte
from abte_dsl.command.auction import Order, auction
from abte_dsl.command.layer import team_states, task_specs
from abte_dsl.world.scenario import read_scenario

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "tests" / "golden" / "auctions.json"
SHIPPED = ("disaster_rescue", "dynamic_collapses", "dynamic_energy", "dynamic_rescue", "limited_energy",
           "paper_tasks", "tiny")
LARGER = (("disaster_rescue", dict(groups=25, tasks=2000)), ("limited_energy", dict(groups=50, tasks=1000)),
          ("disaster_rescue", dict(groups=10, tasks=400)), ("limited_energy", dict(groups=5, tasks=300)),
          ("disaster_rescue", dict(groups=2, tasks=200, energy=3000)), ("paper_tasks", dict(groups=7)))
CASES = [(name, {}, order) for name in SHIPPED for order in Order] + \
        [(name, over, order) for name, over in LARGER for order in Order]


def key(name: str, over: dict, order: str) -> str:
    return name + "".join(f" --{k} {v}" for k, v in over.items()) + f" --order {order}"


def record(name: str, over: dict, order: str, plugins: abte.Plugins):
    scenario = read_scenario(ROOT / "scenarios" / f"{name}.xml", plugins=plugins, **over)
    allocation = auction(team_states(scenario), task_specs(scenario), order)
    made = {"plan": {a.robot: [t.id for t in a.tasks] for a in allocation.assignments},
            "unallocated": [t.id for t in allocation.unallocated],
            "sales": [[r.task.id, r.winner, r.price, r.runner_up, r.runner_up_bid, r.bidders]
                      for r in allocation.rounds]}
    if not over:
        return made
    return hashlib.sha256(json.dumps(made, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


@pytest.fixture(scope="module")
def golden() -> dict:
    return json.loads(GOLDEN.read_text())


@pytest.mark.parametrize("name, over, order", CASES, ids=[key(*c) for c in CASES])
def test_the_allocation_is_the_recorded_one(golden, name, over, order):
    assert record(name, over, order, charging()) == golden[key(name, over, order)]


def test_every_case_is_recorded(golden):
    assert sorted(golden) == sorted(key(*c) for c in CASES)


if __name__ == "__main__":
    plugins = charging()
    GOLDEN.write_text(json.dumps({key(*c): record(*c, plugins) for c in CASES}, indent=1, sort_keys=True))
