"""The bound's solve time and gap, and the insertion auction's time against SSI's, measured in the same run.

    python bench/bound.py [--repeat N] [--tasks 60,120] [--time-limit S]

Targets (issue 17): the bound at 60 tasks x 12 robots within 60 s to a gap of at most 5 %; the insertion
auction within 2x the SSI auction's time. The auctions are timed on the same team and tasks (the paper's
list and generated ones); each row says how many tasks both sold, so the ratio compares equal work: every
order sells every affordable task. SSI is timed in its default order, ``priority``, which sells each task
once (O(tasks x robots)), and in ``global``, which like ``insertion`` sells the best pair over all open
tasks each round.
"""

from __future__ import annotations

import argparse
import random
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from auction import make_team, make_tasks, timed  # noqa: E402  (bench/auction.py's team and tasks)

from abte_dsl.bound import solve  # noqa: E402
from abte_dsl.command.auction import auction  # noqa: E402
from abte_dsl.command.layer import task_specs, team_states  # noqa: E402
from abte_dsl.world.scenario import read_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def bound_rows(counts: list[int], time_limit: float) -> None:
    """The default solve (stops at the proven count), then at 60 tasks the CP-SAT search on the whole
    objective (``prove_energy``), which runs to optimality or the time limit."""
    print(f"{'tasks':>5} {'robots':>6} {'timed':>5} {'found':>5} {'bound':>5} {'gap':>6} {'wall':>7}  "
          f"{'energy':>8}  status")
    for n, energy in [(n, False) for n in counts] + ([(60, True)] if 60 in counts else []):
        scenario = read_scenario(ROOT / "scenarios" / "paper_tasks.xml", tasks=n)
        r = solve(scenario, time_limit, prove_energy=energy)
        print(f"{n:5} {len(scenario.robots):6} {r.timed:5} {r.found:5} {r.bound:5} {100 * r.gap:5.1f}% "
              f"{r.wall:6.1f}s  {r.energy:8.0f}  {r.status}{' (search on energy too)' if energy else ''}"
              f"{'' if r.proven else ' (not proven)'}", flush=True)
        if n == 60 and not energy:
            ok = r.wall <= 60 and r.gap <= 0.05
            print(f"      target 60 x 12: within 60 s to a gap <= 5 %: {'yes' if ok else 'NO'}")


def auction_row(label: str, states, specs, repeat: int) -> None:
    times, sold = {}, set()
    for order in ("priority", "global", "insertion"):
        times[order] = timed(lambda: auction(states, specs, order), repeat)
        a = auction(states, specs, order)
        sold.add(sum(len(x.tasks) for x in a.assignments) + len(a.unallocated))
    assert sold == {len(specs)}, "every order must account for every task"
    print(f"{label:24} {len(states):6} {len(specs):6} " + " ".join(f"{1e3 * times[o]:9.2f}" for o in times)
          + f" {times['insertion'] / times['priority']:8.2f}x {times['insertion'] / times['global']:8.2f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--tasks", default="60,120", help="task counts of paper_tasks.xml to bound")
    parser.add_argument("--time-limit", type=float, default=60.0)
    args = parser.parse_args()
    print("auction time (ms, best of --repeat); ratios: insertion / SSI priority, insertion / SSI global")
    print(f"{'tasks':24} {'robots':>6} {'tasks':>6} {'priority':>9} {'global':>9} {'insertion':>9} "
          f"{'/prio':>9} {'/global':>9}")
    for n in (60, 120):
        s = read_scenario(ROOT / "scenarios" / "paper_tasks.xml", tasks=n)
        auction_row("paper_tasks.xml", team_states(s), task_specs(s), args.repeat)
    rng = random.Random(1)
    for robots, tasks in ((12, 120), (60, 1000)):
        auction_row("generated", make_team(robots), make_tasks(tasks, rng), max(1, args.repeat // 5))
    print("\nthe bound on paper_tasks.xml (12 robots)")
    bound_rows([int(n) for n in args.tasks.split(",")], args.time_limit)


if __name__ == "__main__":
    start = time.perf_counter()
    main()
    print(f"\n(total {time.perf_counter() - start:.0f} s)")
