"""abte_dsl: Auction-Based Behavior Tree Evolution (Wen et al., Appl. Sci. 2024) as a toolkit.

A heterogeneous robot team splits its tasks by an SSI auction that runs inside one fixed behavior tree,
each robot evolves its execution subtree by grammatical evolution, and the trees it writes load in
BehaviorTree.CPP v4 and Groot2.

This module is the public Python API (``docs/api.md``): every name in ``__all__``, stage by stage, the
way ``abte run`` uses them. Names are imported on first use (module ``__getattr__``), so
``import abte_dsl`` costs nothing until a name is used; ``abte_dsl.read_scenario`` is
``abte_dsl.world.scenario.read_scenario``, the same object. Type checkers and IDEs, which do not run
``__getattr__``, read the same imports in the ``TYPE_CHECKING`` block (``tests/test_docs.py`` holds it to
:data:`_MODULES`). It is the top stage: it may import any other.
"""

from __future__ import annotations

import importlib

from .compiled import run_plain_if_stale

run_plain_if_stale()  # before any compiled module is imported: a stale build is never run (compiled.py)

__version__ = "0.1.0"

# Where each public name lives, bottom stage first.
_MODULES = {
    "abte_dsl.errors": ("AbteError", "AbteErrors", "GrammarError", "PacketError", "PluginError", "Position",
                        "ScenarioError", "ScriptError", "TreeError"),
    "abte_dsl.bt.nodes": ("BUILTINS", "NodeModel", "Palette", "Port"),
    "abte_dsl.bt.palettes": ("read_palette",),
    "abte_dsl.bt.tree": ("Node",),
    "abte_dsl.bt.xml": ("Document", "parse_fragment", "parse_tree", "read_tree", "to_xml", "write_tree"),
    "abte_dsl.bt.splice": ("SLOT", "splice"),
    "abte_dsl.bt.render": ("render",),
    "abte_dsl.runtime.status": ("Status",),
    "abte_dsl.ge.grammar": ("Grammar", "parse_grammar", "read_grammar"),
    "abte_dsl.ge.evolution": ("EvolutionConfig", "Run", "evolve"),
    "abte_dsl.command.auction": ("Allocation", "Order", "auction"),
    "abte_dsl.command.layer": ("HandshakeResult", "auction_scenario"),
    "abte_dsl.plugins": ("Action", "Baseline", "Condition", "Element", "Plugin", "Plugins", "Term", "load_plugin"),
    "abte_dsl.world.scenario": ("ElementReader", "Scenario", "read_scenario"),
    "abte_dsl.world.rescue": ("Agent", "World"),
    "abte_dsl.world.fitness": ("Fitness",),
    "abte_dsl.world.events": ("Event", "EventKind", "Kind"),
    "abte_dsl.world.options": ("Runtime", "SimulationOptions"),
    "abte_dsl.world.simulate": ("Metrics", "SimulationResult", "read_allocation", "read_trees", "simulate"),
    "abte_dsl.methods": ("Method",),
    "abte_dsl.pipeline": ("Evolved", "Project", "RunOptions", "RunResult", "evolve_robot", "read_project", "run"),
    "abte_dsl.report": ("write_run",),
    "abte_dsl.experiment": ("EXPERIMENTS",),
}
_HOME = {name: module for module, names in _MODULES.items() for name in names}

__all__ = [name for names in _MODULES.values() for name in names]

TYPE_CHECKING = False  # true for type checkers (they take the name for typing's), without importing typing
if TYPE_CHECKING:  # _MODULES as imports, which type checkers follow; "X as X" marks a re-export
    from .errors import (AbteError as AbteError, AbteErrors as AbteErrors, GrammarError as GrammarError,
                         PacketError as PacketError, PluginError as PluginError, Position as Position,
                         ScenarioError as ScenarioError, ScriptError as ScriptError, TreeError as TreeError)
    from .bt.nodes import BUILTINS as BUILTINS, NodeModel as NodeModel, Palette as Palette, Port as Port
    from .bt.palettes import read_palette as read_palette
    from .bt.tree import Node as Node
    from .bt.xml import (Document as Document, parse_fragment as parse_fragment, parse_tree as parse_tree,
                         read_tree as read_tree, to_xml as to_xml, write_tree as write_tree)
    from .bt.splice import SLOT as SLOT, splice as splice
    from .bt.render import render as render
    from .runtime.status import Status as Status
    from .ge.grammar import Grammar as Grammar, parse_grammar as parse_grammar, read_grammar as read_grammar
    from .ge.evolution import EvolutionConfig as EvolutionConfig, Run as Run, evolve as evolve
    from .command.auction import Allocation as Allocation, Order as Order, auction as auction
    from .command.layer import HandshakeResult as HandshakeResult, auction_scenario as auction_scenario
    from .plugins import (Action as Action, Baseline as Baseline, Condition as Condition, Element as Element,
                          Plugin as Plugin, Plugins as Plugins, Term as Term, load_plugin as load_plugin)
    from .world.scenario import ElementReader as ElementReader, Scenario as Scenario, read_scenario as read_scenario
    from .world.rescue import Agent as Agent, World as World
    from .world.fitness import Fitness as Fitness
    from .world.events import Event as Event, EventKind as EventKind, Kind as Kind
    from .world.options import Runtime as Runtime, SimulationOptions as SimulationOptions
    from .world.simulate import (Metrics as Metrics, SimulationResult as SimulationResult,
                                 read_allocation as read_allocation, read_trees as read_trees,
                                 simulate as simulate)
    from .methods import Method as Method
    from .pipeline import (Evolved as Evolved, Project as Project, RunOptions as RunOptions,
                           RunResult as RunResult, evolve_robot as evolve_robot, read_project as read_project,
                           run as run)
    from .report import write_run as write_run
    from .experiment import EXPERIMENTS as EXPERIMENTS
else:  # hidden from type checkers, so that a name not imported above is an error to them too
    def __getattr__(name: str):
        """Import a public name from its module on first use, then keep it here."""
        if name not in _HOME:
            raise AttributeError(f"module 'abte_dsl' has no attribute '{name}'")
        value = getattr(importlib.import_module(_HOME[name]), name)
        globals()[name] = value
        return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
