"""How long the ``abte`` command takes to start: ``abte --help`` and ``abte check scenarios/tiny.xml``,
beside the baseline measured in the same run, the interpreter starting and doing nothing (``python -c pass``).

    python bench/startup.py [--rounds 10] [--no-bytecode]

Run with the environment's python (the ``abte`` beside it is timed), on the checkout this file is in:
its package comes first on the path and the commands run in its root. Every round runs each command
once, in turn, as a fresh process, so a change in the machine's load falls on all of them; a command
that fails stops the benchmark before any figure is printed. CPU is user + system time of the process
(``getrusage`` of the children), wall is from launch to exit; each figure is min / median / max over the
rounds, and each median is also a ratio to the baseline's. By default the package's bytecode is compiled
first and the runs may write it, as on a user's machine after the first run; ``--no-bytecode`` runs with
``PYTHONDONTWRITEBYTECODE=1`` and none of the package's bytecode, so every start compiles its sources.
Target: at most 0.25 s of CPU for each command (most of a start is imports: ``python -X importtime``).
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

TARGET_CPU_S = 0.25
ROOT = Path(__file__).resolve().parent.parent
ABTE = str(Path(sys.executable).with_name("abte"))
BASELINE = "python -c pass"
COMMANDS = {
    BASELINE: [sys.executable, "-c", "pass"],
    "abte --help": [ABTE, "--help"],
    "abte check scenarios/tiny.xml": [ABTE, "check", "scenarios/tiny.xml"],
}


def environment(bytecode: bool) -> dict[str, str]:
    """This checkout's package first on the path; its bytecode compiled and read, or removed and never written."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    if bytecode:
        subprocess.run([sys.executable, "-m", "compileall", "-q", str(ROOT / "abte_dsl")], check=True)
        return env
    for cache in (ROOT / "abte_dsl").rglob("__pycache__"):
        shutil.rmtree(cache)
    return env | {"PYTHONDONTWRITEBYTECODE": "1"}


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def once(argv: list[str], env: dict[str, str]) -> tuple[float, float]:
    """One run's (CPU, wall) seconds; a failed run is an error, not a figure."""
    cpu, start = children_cpu(), time.perf_counter()
    done = subprocess.run(argv, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - start
    if done.returncode:
        sys.exit(f"{' '.join(argv)} exited {done.returncode}:\n{done.stderr}")
    return children_cpu() - cpu, wall


def measure(rounds: int, env: dict[str, str]) -> dict[str, tuple[list[float], list[float]]]:
    """Each command's CPU and wall seconds, one run of each per round."""
    times = {name: ([], []) for name in COMMANDS}
    for _ in range(rounds):
        for name, argv in COMMANDS.items():
            cpu, wall = once(argv, env)
            times[name][0].append(cpu)
            times[name][1].append(wall)
    return times


def spread(values: list[float]) -> str:
    return f"{min(values):.3f} / {statistics.median(values):.3f} / {max(values):.3f}"


def report(times: dict[str, tuple[list[float], list[float]]]) -> None:
    base_cpu, base_wall = (statistics.median(v) for v in times[BASELINE])
    print(f"{'command':30} {'CPU s':>21} {'ratio':>6} {'wall s':>21} {'ratio':>6}  target")
    for name, (cpu, wall) in times.items():
        met = "met" if statistics.median(cpu) <= TARGET_CPU_S else "missed"
        print(f"{name:30} {spread(cpu):>21} {statistics.median(cpu) / base_cpu:>5.1f}x "
              f"{spread(wall):>21} {statistics.median(wall) / base_wall:>5.1f}x  "
              f"{'' if name == BASELINE else f'CPU <= {TARGET_CPU_S} s: {met}'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=10, help="runs of each command")
    parser.add_argument("--no-bytecode", dest="bytecode", action="store_false",
                        help="none of the package's bytecode: every start compiles its sources")
    args = parser.parse_args()
    times = measure(args.rounds, environment(args.bytecode))
    print(f"{ROOT}: {args.rounds} rounds, bytecode {'on' if args.bytecode else 'off'}; seconds as "
          f"min / median / max, ratios of the medians to {BASELINE}; load average {os.getloadavg()[0]:.2f}")
    report(times)


if __name__ == "__main__":
    main()
