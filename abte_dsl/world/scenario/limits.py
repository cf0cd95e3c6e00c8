"""The limits on what a scenario, and the command line's overrides of it, may ask for (docs/limits.md).

Reading stops at a limit with an error at the attribute that exceeds it, so that no scenario makes a
command build a map, a team or a task list without bound.
"""

from __future__ import annotations

import math

from ...errors import Position, ScenarioError
from ...ge.grammar import DERIVATION_DEPTH_LIMIT, TREE_DEPTH_LIMIT
from ...ge.growth import CODON_SIZE_LIMIT

MAX_SIDE = 10_000          # world width and height
MAX_POINTS = 1_000_000     # grid points, (width + 1) * (height + 1)
MAX_OBSTACLES = 1_000
MAX_TYPES = 100            # task types, and robot types
MAX_TASKS = 20_000
MAX_ROBOTS = 1_000         # listed, or generated groups times robot types
MAX_NUMBER = 1e12          # any other decimal attribute
MAX_INT = 10**9            # any other integer attribute
MAX_SEED = 2**63 - 1
EVOLUTION_LIMITS = {"population": 100_000, "generations": 100_000, "max_depth": TREE_DEPTH_LIMIT,
                    "max_derivation_depth": DERIVATION_DEPTH_LIMIT, "max_init_depth": DERIVATION_DEPTH_LIMIT,
                    "max_replace_depth": DERIVATION_DEPTH_LIMIT,
                    "genome_length": 100_000, "codon_size": CODON_SIZE_LIMIT, "wraps": 1_000, "seed": MAX_SEED,
                    "futures": 1_000}
LIMITS_HINT = "the limits are listed in docs/limits.md"


def check_overrides(tasks, groups, energy) -> None:
    """The command line's ``--tasks/--groups/--energy``, blamed on the option, not on the file."""
    for name, value, low, high in (("--tasks", tasks, 0, MAX_TASKS), ("--groups", groups, 1, MAX_ROBOTS)):
        if value is not None and not low <= value <= high:
            raise ScenarioError(f"must be between {low} and {high}, got {value}", Position(name), LIMITS_HINT)
    if energy is not None and not (math.isfinite(energy) and 0 < energy <= MAX_NUMBER):
        raise ScenarioError(f"must be a positive number up to {MAX_NUMBER:g}, got {energy}", Position("--energy"))
