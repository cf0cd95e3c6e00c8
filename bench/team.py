"""``abte team`` beside ``abte run`` on the same scenario: wall time, CPU time and memory, in one run.

    python bench/team.py [--scenario scenarios/disaster_rescue.xml] [--workers N] [--repeat 3]

Run from the project root. The commands run as a user runs them, in subprocesses, in turn, so a change
in the machine's load falls on all: ``abte run SCENARIO`` (its default, one process), ``abte run SCENARIO
--workers N`` (a pool of N evolving processes, the machine's cores by default) and ``abte team SCENARIO``
(every robot its own process on the CURVE-authenticated bus: security cannot be turned off), each with
``--no-images --json`` into a temporary folder. For each run:

- **wall**: launch to exit;
- **cpu**: user + system time of the command and every process it waited for;
- **memory**: the peak, over the run, of the summed PSS of the command and all its descendants (each
  shared page counted once, split among the processes sharing it: what the run costs the machine), and
  of their summed RSS (shared pages counted in every process), sampled every 20 ms from /proc.

Before a ratio is printed every side must have done the same work: the same ``metrics.json`` and
``allocation.json``. Figures are medians over the repeats; the ratios are the team's over each run's.
Target: the team within x1.5 of ``abte run``'s wall time (the default, one process), and the ratio to the
pool beside it. The machine may be shared: the load average is printed before and after.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

TARGET = 1.5
SAME_WORK = ("metrics.json", "allocation.json")


def descendants(pid: int) -> list[int]:
    """``pid`` and every process below it, from /proc."""
    parents: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as stat:
                    parents[int(entry)] = int(stat.read().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
    found, frontier = [pid], [pid]
    while frontier:
        frontier = [p for p, parent in parents.items() if parent in frontier]
        found += frontier
    return found


def memory_kib(pid: int) -> tuple[int, int]:
    """(PSS, RSS) of one process in KiB; (0, 0) for one gone."""
    try:
        with open(f"/proc/{pid}/smaps_rollup") as rollup:
            fields = dict(line.split()[:2] for line in rollup if line.split()[0] in ("Pss:", "Rss:"))
        return int(fields["Pss:"]), int(fields["Rss:"])
    except (OSError, KeyError, ValueError):
        return 0, 0


class Peak:
    """Samples the summed memory of a process tree every 20 ms until stopped; the peaks."""

    def __init__(self, pid: int):
        self.pid, self.pss, self.rss = pid, 0, 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            sizes = [memory_kib(p) for p in descendants(self.pid)]
            self.pss = max(self.pss, sum(s[0] for s in sizes))
            self.rss = max(self.rss, sum(s[1] for s in sizes))
            self._stop.wait(0.02)

    def stop(self) -> tuple[int, int]:
        self._stop.set()
        self._thread.join()
        return self.pss, self.rss


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def measure(command: list[str], out: Path) -> dict:
    """One run of ``command``: wall and CPU seconds, peak PSS and RSS in MiB, and what it wrote."""
    cpu, start = children_cpu(), time.perf_counter()
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    peak = Peak(proc.pid)
    _, err = proc.communicate()
    wall = time.perf_counter() - start
    pss, rss = peak.stop()
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed:\n{err.decode()[-2000:]}")
    return {"wall": wall, "cpu": children_cpu() - cpu, "pss": pss / 1024, "rss": rss / 1024,
            "files": {name: (out / name).read_bytes() for name in SAME_WORK}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="scenarios/disaster_rescue.xml")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    python = [sys.executable, "-m", "abte_dsl"]
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    sides = {"run": ["run"], f"run --workers {args.workers}": ["run", "--workers", str(args.workers)],
             "team": ["team"]}
    runs: dict[str, list[dict]] = {side: [] for side in sides}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            for n, (side, words) in enumerate(sides.items()):
                out = Path(tmp) / f"{n}-{k}"
                runs[side].append(measure([*python, *words, args.scenario, "--no-images", "--json", "--out", str(out)],
                                          out))
    print(f"load average after:  {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    same = all(r["files"] == runs["run"][0]["files"] for side in runs.values() for r in side)
    if not same:
        raise SystemExit("the team and the runs did not do the same work (metrics.json, allocation.json)")
    report(runs, args)


def report(runs: dict[str, list[dict]], args: argparse.Namespace) -> None:
    median = {side: {key: statistics.median(r[key] for r in rs) for key in ("wall", "cpu", "pss", "rss")}
              for side, rs in runs.items()}
    print(f"\n{args.scenario}: {args.repeat} runs each (medians; the same metrics.json and allocation.json)")
    print(f"{'':26}{'wall s':>9}{'cpu s':>9}{'PSS MiB':>10}{'RSS MiB':>10}")
    for side, m in median.items():
        print(f"{'abte ' + side:26}{m['wall']:9.2f}{m['cpu']:9.2f}{m['pss']:10.0f}{m['rss']:10.0f}")
    for side in (s for s in median if s != "team"):
        ratio = {key: median["team"][key] / median[side][key] for key in median[side]}
        print(f"{'team / ' + side:26}{ratio['wall']:8.2f}x{ratio['cpu']:8.2f}x{ratio['pss']:9.2f}x{ratio['rss']:9.2f}x")
    wall = median["team"]["wall"] / median["run"]["wall"]
    verdict = "within" if wall <= TARGET else "over"
    print(f"wall time against abte run: x{wall:.2f}, {verdict} the target of x{TARGET}")
    print("every wall time (s): " + "; ".join(f"{side} " + " ".join(f"{r['wall']:.2f}" for r in rs)
                                              for side, rs in runs.items()))


if __name__ == "__main__":
    main()
