"""Sweep benchmark: the ``coverage-vs-tasks`` sweep (Fig. 8) as ``abte experiment`` runs it.

28 task counts (12..120 step 4) x abte and greedy, 1 seed, 12 robots, the scenario's Table-1 GE
(population 100, 100 generations), on ``--workers`` local processes (default 2). The baseline, measured in
the same run, is the same sweep on one worker (inline, no pool): by default every cell, so the ratio is a
measurement; ``--baseline-every K`` runs only every K-th task count serially and extrapolates it to the
whole sweep by the ratio of the parallel run's per-cell times (printed as an estimate). Both runs must give
the same metric columns (only ``wall_s`` may differ): the benchmark checks that too. Target: the parallel
sweep under 10 minutes with 2 workers.

    python bench/sweep.py [--workers 2] [--baseline-every 1] [--scenario scenarios/paper_tasks.xml]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from abte_dsl.experiment import EXPERIMENTS, METRICS, CellJob, run_sweep

TARGET_S = 600.0


def job(args) -> CellJob:
    resolve = lambda p: str(Path(p).resolve())
    return CellJob(resolve(args.scenario), (resolve(args.palette),), resolve(args.command), resolve(args.greedy))


def sweep(cells, evaluate, workers: int) -> tuple[dict, float]:
    """Rows and wall time of one sweep into a fresh folder."""
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        rows = run_sweep(cells, evaluate, Path(folder) / "results.csv", workers)
        return rows, time.perf_counter() - start


def cell_table(rows: dict) -> str:
    lines = ["tasks   abte_s  greedy_s  abte_cov  greedy_cov"]
    for tasks in sorted({c.tasks for c in rows}):
        by = {c.method: r for c, r in rows.items() if c.tasks == tasks}
        lines.append(f"{tasks:5d} {float(by['abte']['wall_s']):8.2f} {float(by['greedy']['wall_s']):9.2f}"
                     f" {float(by['abte']['coverage_pct']):9.1f} {float(by['greedy']['coverage_pct']):11.1f}")
    return "\n".join(lines)


def same_metrics(a: dict, b: dict) -> bool:
    return all(a[c][k] == b[c][k] for c in b for k in METRICS)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--baseline-every", type=int, default=1, metavar="K",
                        help="serial baseline on every K-th task count, extrapolated (1: the whole sweep)")
    parser.add_argument("--scenario", default="scenarios/paper_tasks.xml")
    parser.add_argument("--palette", default="trees/nodes.xml")
    parser.add_argument("--command", default="trees/command.xml")
    parser.add_argument("--greedy", default="trees/greedy.xml")
    args = parser.parse_args()

    evaluate = job(args)
    cells = EXPERIMENTS["coverage-vs-tasks"].cells(("abte", "greedy"), (1,))
    rows, wall = sweep(cells, evaluate, args.workers)
    cpu = sum(float(r["wall_s"]) for r in rows.values())
    print(f"coverage-vs-tasks: {len(cells)} cells, {args.workers} workers: {wall:.1f} s wall "
          f"(sum of per-cell times {cpu:.1f} s; target {TARGET_S:.0f} s: {'met' if wall < TARGET_S else 'MISSED'})")
    print(cell_table(rows))

    counts = sorted({c.tasks for c in cells})[::args.baseline_every]
    subset = [c for c in cells if c.tasks in counts]
    base_rows, base_wall = sweep(subset, evaluate, 1)
    if len(subset) == len(cells):
        print(f"baseline, 1 worker, same {len(cells)} cells (measured): {base_wall:.1f} s; "
              f"speed-up x{base_wall / wall:.2f}")
    else:
        share = sum(float(rows[c]["wall_s"]) for c in subset) / cpu
        estimate = base_wall / share
        print(f"baseline, 1 worker, {len(subset)} of {len(cells)} cells measured in {base_wall:.1f} s, "
              f"which took {share:.0%} of the parallel run's per-cell time: whole sweep about {estimate:.1f} s "
              f"(estimate); speed-up about x{estimate / wall:.2f}")
    same = same_metrics(rows, base_rows)
    print(f"metric columns equal in both runs: {same}")
    return 0 if same and wall < TARGET_S else 1


if __name__ == "__main__":
    sys.exit(main())
