"""Scenarios: the world, the robot and task types, the team, the tasks and the GE/fitness parameters.

A scenario file is XML checked in two passes. The shipped XSD (``scenario.xsd``, in this package)
fixes structure and value types, so editors can autocomplete a scenario and a typo is caught before
anything is interpreted; XSD rather than RELAX NG because libxml2's XSD messages name the element and
attribute at fault. The semantic pass then checks what a schema cannot (positive speeds, tasks off
obstacles, known names, unique ids, an existing grammar file), each error at ``path:line:col``.

:func:`read_scenario` returns frozen records with the command line's ``--tasks/--groups/--energy``
overrides already applied, so every later stage sees one consistent scenario.

The records are in :mod:`.records`, the schema pass in :mod:`.xsd`, the reader and its semantic
checks in :mod:`.reader`, the bounds on what a scenario may ask for in :mod:`.limits`; every name is
imported from here.
"""

from .reader import (
                     EVOLUTION_NAMES,
                     ElementReader,
                     check_file,
                     check_grammar_of,
                     generate_tasks,
                     generate_team,
                     read_scenario,
                     read_scenario_warned,
)
from .records import (
                      AuctionConfig,
                      FitnessConfig,
                      GeeseConfig,
                      Obstacle,
                      Robot,
                      RobotType,
                      Scenario,
                      SimulationConfig,
                      Task,
                      TaskType,
                      WorldMap,
)
from .xsd import schema, schema_error

__all__ = [
    "AuctionConfig", "FitnessConfig", "Obstacle", "Robot", "RobotType", "Scenario", "SimulationConfig", "Task",
    "TaskType", "WorldMap",
    "EVOLUTION_NAMES", "ElementReader", "check_file", "check_grammar_of", "generate_tasks", "generate_team", "read_scenario", "read_scenario_warned",
    "schema", "schema_error",
]
