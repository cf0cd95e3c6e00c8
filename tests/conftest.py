"""Shared fixtures: the project's folders and palette, found from this file (tests are project code)."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import settings

from abte_dsl.bt.nodes import read_palette

ROOT = Path(__file__).resolve().parent.parent

settings.register_profile("suite", deadline=None, derandomize=True, database=None)
settings.load_profile("suite")


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def palette():
    return read_palette(ROOT / "trees" / "nodes.xml")
