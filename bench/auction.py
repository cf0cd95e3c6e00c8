"""How the SSI auction's time grows with robots and tasks, against a naive implementation timed in the same run;
and the insertion auction's time against SSI's.

    python bench/auction.py [--repeat N] [--profile [ORDER]] [--handshake] [--insertion-only]

SSI sells one task per round and a round asks every robot for a bid: O(tasks x robots) bids for the
``priority``/``listed`` orders, so the time per bid (us/bid) should stay flat as the sizes grow. The naive
baseline is the textbook loop that recomputes each robot's virtual state by replaying its wins for every
bid (O(tasks x robots x wins)). ``global`` is timed against the naive full rescan of all (robot, task) pairs
each round, where that rescan fits in the time budget. Target: 60 robots x 1,000 tasks under 2 s.

The insertion order (issue 17's target: within 2x SSI's ``priority`` order) is timed against ``priority`` on
the same sizes, on the paper's 120 tasks x 12 robots (``scenarios/paper_tasks.xml``) and on a scattered
team (robots at random starts with mixed energies, so no two start alike). Before a ratio is printed, each
row checks that both orders accounted for every task (sold or unallocated, each once) and that the
insertion allocation equals, round for round with every bid, that of the first implementation
(``reference_insertion.py``), whose time is printed too. Times are CPU seconds of this process, best of
``--repeat`` runs taken in turn: on a shared machine the wall clock also counts the others' work.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import random
import time
from pathlib import Path

from abte_dsl.bt import xml as btxml
from abte_dsl.bt.palettes import read_palette
from abte_dsl.command import cost
from abte_dsl.command.auction import auction
from abte_dsl.command.bus import SimulatedBus
from abte_dsl.command.handshake import HandshakeConfig
from abte_dsl.command.layer import run_handshake
from abte_dsl.command.layer import task_specs, team_states
from abte_dsl.command.protocol import RobotState, TaskSpec
from abte_dsl.world.scenario import read_scenario
from reference_insertion import insertion_auction

TYPES = ("Excavation", "Communication", "Transportation", "Search")
ROBOTS = (12, 60, 240)
TASKS = (120, 1000)
NAIVE_BUDGET = 3e6  # bid evaluations the naive global rescan may make before it is skipped
ROOT = Path(__file__).resolve().parents[1]


def make_team(n: int, energy: float = 20000) -> list[RobotState]:
    """Paper robots R1..R4 group by group, all at the start (50, 50)."""
    return [RobotState(f"R{k + 1}-{i // 4 + 1}", f"R{k + 1}", 100,
                       {t: (10 if j == k else 5) for j, t in enumerate(TYPES)}, 50, 50, energy, energy)
            for i in range(n) for k in (i % 4,)]


def make_tasks(n: int, rng: random.Random) -> list[TaskSpec]:
    return [TaskSpec(f"T{i + 1}", TYPES[i % 4], rng.randint(0, 100), rng.randint(0, 100), 4 - i % 4,
                     None if i % 4 == 3 else 60) for i in range(n)]


def naive_bid(s: RobotState, won: list[TaskSpec], t: TaskSpec) -> float | None:
    x, y, energy = s.x, s.y, s.energy
    for w in won:
        energy -= cost.task_energy(cost.path_cost(x, y, w.x, w.y), s.energy_factor, w.energy_rate, w.workload,
                                   s.capability(w.type))
        x, y = w.x, w.y
    c = s.capability(t.type)
    if c <= 0:
        return None
    d = cost.path_cost(x, y, t.x, t.y)
    ec = cost.task_energy(d, s.energy_factor, t.energy_rate, t.workload, c)
    return cost.bid(energy, ec, s.initial_energy, cost.task_time(d, s.speed, t.workload, c)) \
        if cost.affordable(energy, ec, s.initial_energy) else None


def naive_sequential(states, tasks) -> int:
    won = {s.id: [] for s in states}
    for t in sorted(tasks, key=lambda t: -t.priority):
        offers = [(b, -i, s.id) for i, s in enumerate(states) if (b := naive_bid(s, won[s.id], t)) is not None]
        if offers:
            won[max(offers)[2]].append(t)
    return sum(map(len, won.values()))


def naive_global(states, tasks) -> int:
    won = {s.id: [] for s in states}
    left = list(range(len(tasks)))
    while left:
        offers = [(b, -i, -j) for i, s in enumerate(states) for j in left
                  if (b := naive_bid(s, won[s.id], tasks[j])) is not None]
        if not offers:
            break
        _, i, j = max(offers)
        won[states[-i].id].append(tasks[-j])
        left.remove(-j)
    return sum(map(len, won.values()))


def timed(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def naive_cost_estimate(order: str, robots: int, tasks: int) -> float:
    """Bid evaluations (each replaying ~wins/robot tasks) the naive loop would make."""
    wins = tasks / robots
    per_bid = 1 + wins / 2
    return robots * tasks * per_bid * (tasks / 2 if order == "global" else 1)


def row(order: str, robots: int, tasks: int, repeat: int, rng: random.Random, energy: float) -> str:
    states, specs = make_team(robots, energy), make_tasks(tasks, rng)
    ours = timed(lambda: auction(states, specs, order), repeat)
    sold = sum(len(a.tasks) for a in auction(states, specs, order).assignments)
    naive_fn = naive_global if order == "global" else naive_sequential
    if naive_cost_estimate(order, robots, tasks) <= NAIVE_BUDGET:
        naive = timed(lambda: naive_fn(states, specs), 1)
        versus = f"{naive:9.3f} s {naive / ours:7.1f}x"
    else:
        versus = f"{'skipped':>11} {'':>8}"
    bids = robots * tasks * (tasks / 2 if order == "global" else 1)
    return (f"{order:9} {robots:6} {tasks:6} {sold:5} {ours:9.3f} s {1e6 * ours / (robots * tasks):9.2f} "
            f"{1e6 * ours / bids:9.3f} {versus}")


def scattered(states: list[RobotState], rng: random.Random) -> list[RobotState]:
    """The team at random starts with mixed energies: no two robots make the same first offers."""
    return [RobotState(s.id, s.type, s.speed, s.capabilities, rng.randint(0, 100), rng.randint(0, 100), e,
                       s.initial_energy, s.energy_factor)
            for s in states for e in [s.initial_energy * rng.choice((0.5, 0.75, 1.0))]]


def cpu_best(fns, repeat: int) -> list[float]:
    """Each function's least CPU time over ``repeat`` rounds, the functions taking turns within a round."""
    best = [float("inf")] * len(fns)
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            start = time.process_time()
            fn()
            best[k] = min(best[k], time.process_time() - start)
    return best


def accounted(allocation, specs) -> bool:
    """Every task sold or reported unallocated, exactly once."""
    ids = [t.id for a in allocation.assignments for t in a.tasks] + [t.id for t in allocation.unallocated]
    return sorted(ids) == sorted(t.id for t in specs)


def insertion_row(label: str, states, specs, repeat: int) -> float:
    """Check the work of both orders and the identity with the reference, then time them; the ratio."""
    ours, ssi = auction(states, specs, "insertion"), auction(states, specs, "priority")
    assert accounted(ours, specs) and accounted(ssi, specs), f"{label}: a task is missing or twice"
    assert ours == insertion_auction(states, specs), f"{label}: the insertion allocation differs from the reference"
    prio, ins = cpu_best([lambda: auction(states, specs, "priority"), lambda: auction(states, specs, "insertion")],
                         repeat)
    (ref,) = cpu_best([lambda: insertion_auction(states, specs)], 1)
    sold = sum(len(a.tasks) for a in ours.assignments)
    print(f"{label:10} {len(states):6} {len(specs):6} {sold:5} {1e3 * prio:10.1f} {1e3 * ins:10.1f} "
          f"{ins / prio:7.2f}x {1e3 * ref:10.1f} {ref / prio:7.2f}x", flush=True)
    return ins / prio


def insertion_rows(repeat: int, energy: float) -> None:
    print("\ninsertion vs SSI priority (CPU ms, best of --repeat; the allocation checked against the reference)")
    print(f"{'team':10} {'robots':>6} {'tasks':>6} {'sold':>5} {'priority':>10} {'insertion':>10} {'ratio':>8} "
          f"{'reference':>10} {'ratio':>8}")
    rng, ratios = random.Random(1), []
    scenario = read_scenario(ROOT / "scenarios" / "paper_tasks.xml", tasks=120)
    ratios.append(insertion_row("paper", team_states(scenario), task_specs(scenario), repeat))
    for tasks in TASKS:
        for robots in ROBOTS:
            specs = make_tasks(tasks, rng)
            ratios.append(insertion_row("generated", make_team(robots, energy), specs, repeat))
    for robots, tasks in ((12, 120), (60, 1000)):
        team = scattered(make_team(robots, energy), rng)
        ratios.append(insertion_row("scattered", team, make_tasks(tasks, rng), repeat))
    print(f"target insertion <= 2x priority: {'met' if max(ratios) <= 2 else 'NOT met'} (worst {max(ratios):.2f}x)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--energy", type=float, default=20000,
                        help="E0 of every robot (20000 as in the paper; large values make every bid affordable)")
    parser.add_argument("--profile", nargs="?", const="priority", metavar="ORDER",
                        help="profile ORDER (default priority) on 60 robots x 1000 tasks and stop")
    parser.add_argument("--insertion-only", action="store_true", help="only the insertion rows")
    parser.add_argument("--handshake", action="store_true", help="also time the whole handshake on the simulated bus")
    args = parser.parse_args()
    rng = random.Random(1)
    if args.profile:
        states, specs = make_team(60), make_tasks(1000, rng)
        cProfile.runctx("auction(states, specs, args.profile)", globals(), locals(), "/tmp/auction.prof")
        pstats.Stats("/tmp/auction.prof").sort_stats("tottime").print_stats(12)
        return
    if args.insertion_only:
        insertion_rows(args.repeat, args.energy)
        return
    print(f"E0 = {args.energy:g}; 'sold' = tasks allocated (an unaffordable bid stops early, so it is cheaper)")
    print(f"{'order':9} {'robots':>6} {'tasks':>6} {'sold':>5} {'time':>11} {'us/(RxT)':>9} {'us/bid':>9} "
          f"{'naive':>11} {'speedup':>8}")
    for order in ("priority", "global"):
        for tasks in TASKS:
            for robots in ROBOTS:
                print(row(order, robots, tasks, args.repeat, rng, args.energy), flush=True)
    states, specs = make_team(60, args.energy), make_tasks(1000, rng)
    target = timed(lambda: auction(states, specs), args.repeat)
    print(f"\ntarget 60 robots x 1000 tasks (priority): {target:.3f} s "
          f"({'within' if target < 2 else 'OVER'} 2 s)")
    insertion_rows(args.repeat, args.energy)
    if args.handshake:
        config = HandshakeConfig(reply_timeout=1.0, appoint_timeout=1.0)
        trees = Path(__file__).resolve().parents[1] / "trees"
        palette = read_palette(trees / "nodes.xml")
        command = btxml.read_tree(trees / "command.xml", palette)
        whole = timed(lambda: run_handshake(SimulatedBus(), states, specs, config=config, command=command,
                                            palette=palette), 1)
        print(f"whole handshake on the simulated bus, 60 x 1000: {whole:.3f} s (JSON included)")


if __name__ == "__main__":
    main()
