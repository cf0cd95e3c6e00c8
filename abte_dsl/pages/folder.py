"""A run folder read back: the files :func:`abte_dsl.report.write_run` wrote, as plain records.

The report is drawn from these alone, so ``abte report DIR`` gives an old run the current page. A folder
from before ``run.json`` and ``timings.json`` existed still reads: what those files held (the settings,
the scenario's map, the timings) is then missing from the page, and the page says so.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path

from ..bt import xml as btxml
from ..errors import AbteError, Position

REQUIRED = ("metrics.json", "allocation.json", "trace.csv", "evolution.csv")


@dataclass(frozen=True)
class RunFolder:
    path: Path
    metrics: dict  # metrics.json
    allocation: dict  # allocation.json
    trace: list[dict]  # trace.csv, one dict per row
    evolution: dict[str, list[dict]]  # evolution.csv: evolved tree (robot id or "team") -> its generations
    trees: dict[str, btxml.Document]  # robots/<id>.xml, in team order
    run: dict = field(default_factory=dict)  # run.json; empty for a folder from before it
    timings: dict = field(default_factory=dict)  # timings.json
    compare: dict[str, RunFolder] = field(default_factory=dict)  # compare/<method>/

    @property
    def method(self) -> str:
        return self.run.get("method", "abte")

    @property
    def scenario(self) -> dict:
        return self.run.get("scenario", {})

    @property
    def team(self) -> list[str]:
        return [r["id"] for r in self.metrics["robots"]]


def read_folder(path: str | Path) -> RunFolder:
    """The run folder at ``path``; an error naming the first missing file if it is not one."""
    path = Path(path)
    for name in REQUIRED:
        if not (path / name).is_file():
            raise AbteError(f"not a run folder: no {name}", Position(str(path)),
                            "give the --out folder of an `abte run`")
    metrics = _json(path / "metrics.json")
    team = [r["id"] for r in metrics["robots"]]
    compare = path / "compare"
    return RunFolder(
        path, metrics, _json(path / "allocation.json"), _rows(path / "trace.csv"), _generations(path / "evolution.csv"),
        {rid: btxml.read_tree(path / "robots" / f"{rid}.xml") for rid in team if (path / "robots" / f"{rid}.xml").is_file()},
        _json(path / "run.json") if (path / "run.json").is_file() else {},
        _json(path / "timings.json") if (path / "timings.json").is_file() else {},
        {d.name: read_folder(d) for d in sorted(compare.iterdir()) if d.is_dir()} if compare.is_dir() else {})


def files(folder: RunFolder) -> list[str]:
    """Every file of the folder, relative to it, in a stable order (the page's links)."""
    return sorted(str(p.relative_to(folder.path)) for p in folder.path.rglob("*") if p.is_file())


def _json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise AbteError(f"cannot read this file: {err}", Position(str(path))) from None


def _rows(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def _generations(path: Path) -> dict[str, list[dict]]:
    by_robot: dict[str, list[dict]] = {}
    for row in _rows(path):
        by_robot.setdefault(row["robot"], []).append(row)
    return by_robot
