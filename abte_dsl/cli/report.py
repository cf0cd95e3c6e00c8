"""``abte report RUN_DIR``: the page of a run folder, rebuilt from its files (an old run gets the new page)."""

from __future__ import annotations

from pathlib import Path

import rich_click as click


@click.command("report")
@click.argument("run_dir", metavar="RUN_DIR", type=click.Path(file_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help="Write the page here instead of RUN_DIR/report.html.")
def report_command(run_dir: str, output: str | None) -> None:
    """Rebuild report.html from a run folder's files (metrics, allocation, trace, evolution, trees)."""
    from .. import atomic
    from ..pages import report_html

    target = Path(output) if output else Path(run_dir) / "report.html"
    atomic.write_text(target, report_html(run_dir))
    click.echo(str(target))
