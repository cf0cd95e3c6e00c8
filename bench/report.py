"""How long the run report (``report.html``) takes to build from a run folder, and the timeline's share.

The page is built from the folder's files alone (:func:`abte_dsl.pages.report_html`), so this times
exactly what ``abte report RUN_DIR`` does, less writing the file. The baseline, measured in the same run,
is the same page without its timeline section; before any figure is printed, the two pages must be the
same page but for that section (both sides did the same other work). Figures are best of ``--repeat``.

    abte run scenarios/disaster_rescue.xml --compare greedy --out out
    python bench/report.py out [--repeat 3]
"""

from __future__ import annotations

import argparse
import time
from unittest import mock

from abte_dsl import pages


def best(build, repeat: int) -> tuple[float, str]:
    """The fastest of ``repeat`` builds, and the page."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        page = build()
        times.append(time.perf_counter() - start)
    return min(times), page


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", help="the --out folder of an abte run")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    whole, page = best(lambda: pages.report_html(args.run_dir), args.repeat)
    with mock.patch.object(pages, "gantt", lambda *_: ""):
        without, rest = best(lambda: pages.report_html(args.run_dir), args.repeat)
    section = pages.gantt(pages.read_folder(args.run_dir), {})
    start = page.index("<h2>Timeline</h2>")
    end = page.index("<h2>", start + 1)  # the section and the newline after it
    assert page[:start] + page[end:] == rest[:start] + rest[start + 1:], "the pages differ beyond the timeline"
    print(f"page: {whole:.2f} s ({len(page) / 1e6:.2f} MB); without the timeline: {without:.2f} s; "
          f"the timeline: {whole - without:.2f} s ({(whole - without) / whole:.0%} of the page, "
          f"{len(section) / 1e3:.0f} kB); page / baseline {whole / without:.2f}")


if __name__ == "__main__":
    main()
