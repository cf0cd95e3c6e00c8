"""How long ``abte check`` takes on a large tree, and whether the time grows linearly with its size.

    python bench/check.py [--megabytes 7.7] [--rounds 3]

Writes a tree of about the size asked for, and one of half of it, into a temporary folder: nested
``Sequence``/``Fallback`` levels of the project's leaves, with ports, ``Script`` nodes (a few codes,
repeated, as an evolved tree holds them) and pre-conditions. Each round checks both as fresh processes;
the baseline, measured in the same round, is lxml alone parsing the large file (``python -c``). Prints
min / median / max of the wall time and peak memory (``ru_maxrss`` of the children), the large check's
median as a ratio to the baseline's, and the large file's median over the half file's (2.0 is linear).
Target: at most 10 s for the 7.7 MB tree on one core.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_S = 10.0
ROOT = Path(__file__).resolve().parent.parent
ABTE = str(Path(sys.executable).with_name("abte"))
PALETTE = str(ROOT / "trees" / "nodes.xml")
LEAVES = ('<IsExcavation/>', '<MoveToTask/>', '<AvoidObstacle/>', '<ExecuteExcavation/>', '<CheckState/>',
          '<Script code="done := done + 1"/>', '<Script code="ok := energy &gt; 10 &amp;&amp; !done"/>',
          '<AlwaysSuccess _skipIf="done &gt;= 3"/>', '<ScriptCondition code="energy &gt; 10"/>')


def tree(megabytes: float) -> str:
    """A tree of about ``megabytes``: blocks of nine leaves in a Fallback in a Sequence, 40 blocks a level."""
    block = "      <Fallback>\n" + "".join(f"        {leaf}\n" for leaf in LEAVES) + "      </Fallback>\n"
    group = "    <Sequence>\n" + block * 40 + "    </Sequence>\n"
    groups = max(1, round(megabytes * 1e6 / len(group)))
    return ('<root BTCPP_format="4" main_tree_to_execute="Main">\n  <BehaviorTree ID="Main">\n   <Sequence>\n'
            + group * groups + "   </Sequence>\n  </BehaviorTree>\n</root>\n")


def timed(command: list[str]) -> tuple[float, float]:
    """Wall seconds and the peak memory (MB) of ``command`` as a fresh process; a failure stops the bench."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    start = time.perf_counter()
    proc = subprocess.run(command, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        sys.exit(f"{' '.join(command)} failed:\n{proc.stderr}")
    return wall, max(before, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss) / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--megabytes", type=float, default=7.7)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        big, half = Path(folder) / "big.xml", Path(folder) / "half.xml"
        big.write_text(tree(args.megabytes))
        half.write_text(tree(args.megabytes / 2))
        commands = {"lxml parses the file (baseline)": [sys.executable, "-c",
                                                        f"import lxml.etree as e; e.parse({str(big)!r})"],
                    f"abte check, {big.stat().st_size / 1e6:.1f} MB": [ABTE, "check", str(big), "--palette", PALETTE],
                    f"abte check, {half.stat().st_size / 1e6:.1f} MB": [ABTE, "check", str(half), "--palette", PALETTE]}
        walls = {name: [] for name in commands}
        for _ in range(args.rounds):
            for name, command in commands.items():
                walls[name].append(timed(command)[0])
        peak = timed(commands[f"abte check, {big.stat().st_size / 1e6:.1f} MB"])[1]
    medians = {name: statistics.median(w) for name, w in walls.items()}
    baseline, large, small = medians.values()
    for name, w in walls.items():
        print(f"{name:40} {min(w):7.2f} / {statistics.median(w):7.2f} / {max(w):7.2f} s  "
              f"(x{statistics.median(w) / baseline:.1f} the baseline)")
    print(f"peak memory of the large check: {peak:.0f} MB (a later round's children may raise it)")
    print(f"large / half: {large / small:.2f} (2.0 is linear); target {TARGET_S:g} s: "
          f"{'met' if large <= TARGET_S else 'missed'}")


if __name__ == "__main__":
    main()
