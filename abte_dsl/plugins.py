"""Plugins: leaves, world elements, fitness terms and methods from outside the package.

Whatever the package does for its own world, a plugin does through this module. A :class:`Plugin` is
a named record of

* leaves, :class:`Action` and :class:`Condition`: a node ID, its ports, and a Python callable over the
  robot's body and the world, ``tick(robot, world, **ports) -> Status`` (BT.CPP's
  ``registerSimpleAction``, with the robot and the world where BT.CPP passes the node);
* world elements, :class:`Element`: a scenario element (its XSD declaration, which extends the
  scenario schema, and how to read one into a record), and the state the world keeps for them;
* fitness terms, :class:`Term`: a number read off a robot's run, weighted into the GE's fitness by the
  scenario's ``<fitness><term name=… weight=…/></fitness>``;
* methods, :class:`Baseline`: a function that runs a scenario the way ``abte run --method NAME`` does.

The package finds plugins, as BT.CPP finds none and pytest finds its own, through Python entry points
(group :data:`ENTRY_POINTS`: ``pip install`` a plugin's package and every command has it), through the
modules that ``ABTE_PLUGINS`` names (comma-separated) and through ``abte --plugin MODULE``. A scenario
file never imports code: it names the plugins it needs (``<scenario plugins="charging">``), which must
then be installed. :class:`Plugins` is the set one run uses; the scenario reader adds the ones a
scenario names, and the scenario carries them to every stage (the world binds the leaves, the fitness
weighs the terms, the pipeline runs the methods, and every ``TreeNodesModel`` written lists the leaves).

A plugin loaded from an entry point or a module pickles as that reference (``module:attribute``), so a
worker process, local or on a cluster, imports the same plugin instead of receiving copies of its
functions. This stage may import :mod:`abte_dsl.bt` and the ground, nothing above.
"""

from __future__ import annotations

import importlib
import os
import re
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from typing import ClassVar

from .bt.nodes import BUILTINS, NodeModel, Port, check_name
from .errors import NOWHERE, PluginError, Position, did_you_mean

ENTRY_POINTS = "abte_dsl.plugins"
ENVIRONMENT = "ABTE_PLUGINS"
# The package's own plugins, by name: loaded when a scenario names one (they are written with this API)
BUILT_IN = {"dynamic": "abte_dsl.dynamic:plugin"}
PLUGIN_NAME = re.compile(r"[a-z][a-z0-9_-]*\Z")  # plugin and method names: what a scenario or --method writes
XML_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*\Z")


@dataclass(frozen=True)
class Action:
    """A leaf that acts on the world: ``tick(robot, world, **ports) -> Status``, called at every tick.

    ``robot`` is the robot's body (:class:`~abte_dsl.world.rescue.Agent`: its position, energy and
    clock, its current task) and ``world`` the :class:`~abte_dsl.world.rescue.World`; each declared
    input port arrives as a keyword argument, converted to its type (``int``, ``double``, ``bool``,
    else text). A plain action returns SUCCESS or FAILURE, and takes simulated time by advancing the
    robot's clock, as the built-in leaves do (BT.CPP's ``SyncActionNode`` refuses RUNNING); such leaves
    run in the GE's fused fast path. Given ``on_running`` it is stateful (``StatefulActionNode``):
    ``tick`` starts it, ``on_running(robot, world, **ports)`` is called while it is RUNNING and
    ``on_halted(robot, world, **ports)`` when a parent halts it."""

    name: str
    tick: Callable
    description: str = ""
    ports: tuple[Port, ...] = ()
    on_running: Callable | None = None
    on_halted: Callable | None = None
    kind: ClassVar[str] = "Action"

    def __post_init__(self) -> None:
        object.__setattr__(self, "ports", tuple(self.ports))
        check_name(self.name, "leaf name", Position(f"leaf '{self.name}'"))
        if self.name in BUILTINS:
            raise PluginError(f"leaf '{self.name}' is a BT.CPP built-in", hint="give the leaf another name")
        for port in self.ports:
            if port.direction != "input":
                raise PluginError(f"port '{port.name}' of leaf '{self.name}' is an {port.direction} port",
                                  hint="a world leaf reads input ports; it writes to the robot and the world")
        if self.on_halted is not None and self.on_running is None:
            raise PluginError(f"leaf '{self.name}' has on_halted but no on_running",
                              hint="only a stateful action (one with on_running) is halted")

    @property
    def stateful(self) -> bool:
        return self.on_running is not None

    def model(self, plugin: str) -> NodeModel:
        """The leaf's node model, as the ``TreeNodesModel`` lists it."""
        return NodeModel(self.name, self.kind, self.ports, description=self.description, plugin=plugin)


@dataclass(frozen=True)
class Condition(Action):
    """A leaf that only reads the world: ``tick(robot, world, **ports) -> Status``, SUCCESS or FAILURE."""

    kind: ClassVar[str] = "Condition"

    def __post_init__(self) -> None:
        if self.on_running is not None:
            raise PluginError(f"condition '{self.name}' has on_running",
                              hint="a condition never runs: make it an Action")
        super().__post_init__()


@dataclass(frozen=True)
class Element:
    """A scenario element of the world, ``<tag …/>`` inside ``<world>``.

    ``schema`` is its XSD, an ``<xs:schema>`` document or its ``<xs:element name="tag">`` declaration
    alone, which the reader adds to the scenario schema of a scenario that names the plugin;
    ``read(elem, reader)`` turns one element into a record (the reader checks numbers and points at
    their positions: :class:`~abte_dsl.world.scenario.reader.ElementReader`); ``state(records,
    world)``, if given, makes the world's state for the elements: an object with ``reset()`` (back to the start of a run: the world's ``future`` names its draw) and
    ``mark()`` (a value that changes whenever the state does, so that the GE's fast path can tell a tick
    that changed nothing), and, if it takes part in the run, ``tick(robot)``, ``fails(robot, t)`` and
    ``executed(robot, t)`` (:class:`~abte_dsl.world.rescue.World`); ``hidden(records, scenario)``, if
    given, the tasks the elements hide in the world until a leaf reveals them."""

    tag: str
    read: Callable
    schema: str
    state: Callable | None = None
    description: str = ""
    hidden: Callable | None = None

    def __post_init__(self) -> None:
        if not XML_NAME.match(self.tag):
            raise PluginError(f"element tag {self.tag!r} is not an XML name")


class _Named:
    """A record a scenario or the command line names: its ``name`` is a lowercase word."""

    what: ClassVar[str]

    def __post_init__(self) -> None:
        _check_plugin_name(self.name, self.what)


@dataclass(frozen=True)
class Term(_Named):
    """A fitness term: ``value(robot, world) -> float`` after a robot's run, added to the GE's fitness
    (minimised) times the weight the scenario gives it."""

    name: str
    value: Callable
    description: str = ""
    what: ClassVar[str] = "fitness term"


@dataclass(frozen=True)
class Baseline(_Named):
    """A method to run a scenario with: ``run(scenario, project, options, progress) -> RunResult``, as
    the pipeline's own methods (:func:`abte_dsl.pipeline.run`); ``abte run --method NAME`` and
    ``abte experiment --methods NAME`` run it."""

    name: str
    run: Callable
    description: str = ""
    what: ClassVar[str] = "method"


@dataclass(frozen=True)
class Plugin:
    """A named set of leaves, world elements, fitness terms and methods."""

    name: str
    leaves: tuple[Action, ...] = ()
    elements: tuple[Element, ...] = ()
    terms: tuple[Term, ...] = ()
    methods: tuple[Baseline, ...] = ()
    description: str = ""
    source: str | None = field(default=None, compare=False)  # "module:attribute", when loaded from there

    def __post_init__(self) -> None:
        _check_plugin_name(self.name, "plugin")
        for name in ("leaves", "elements", "terms", "methods"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        kinds = ((self.leaves, Action, "leaf"), (self.elements, Element, "element"), (self.terms, Term, "term"),
                 (self.methods, Baseline, "method"))
        for items, kind, what in kinds:
            for item in items:
                if not isinstance(item, kind):
                    also = " or Condition" if kind is Action else ""
                    raise PluginError(f"plugin '{self.name}' lists {item!r} among its {what}s",
                                      hint=f"use abte_dsl.{kind.__name__}{also}")

    def __reduce__(self):
        """A plugin loaded from a module pickles as that reference; one made in code, as its fields."""
        if self.source is None:
            return super().__reduce__()
        return load_plugin, (self.source,)

    def defines(self, what: str) -> list[str]:
        """The names of its ``what``: ``plugin`` (its own), ``leaf``, ``element``, ``fitness term``, ``method``."""
        return {"plugin": [self.name], "leaf": [x.name for x in self.leaves], "element": [x.tag for x in self.elements],
                "fitness term": [x.name for x in self.terms], "method": [x.name for x in self.methods]}[what]

    def __str__(self) -> str:
        return f"'{self.name}'" + (f" ({self.source})" if self.source else "")


def _check_plugin_name(name: str, what: str) -> None:
    if not isinstance(name, str) or not PLUGIN_NAME.match(name):
        raise PluginError(f"{what} name {name!r} is not a lowercase word",
                          hint="letters, digits, '-' and '_', starting with a letter, as a scenario or --method "
                               "writes it")


@dataclass(frozen=True)
class Plugins:
    """The plugins one run uses, none of them in conflict: each leaf, element tag, term and method
    defined once, and no leaf named as a BT.CPP built-in."""

    plugins: tuple[Plugin, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "plugins", tuple(self.plugins))
        for what in ("plugin", "leaf", "element", "fitness term", "method"):
            names = [n for p in self.plugins for n in p.defines(what)]
            twice = sorted({n for n in names if names.count(n) > 1})
            if twice:
                raise PluginError(f"{what} '{twice[0]}' is defined by two plugins: "
                                  + " and ".join(str(p) for p in self.plugins if twice[0] in p.defines(what)),
                                  hint="uninstall one of them, or leave it out of --plugin and ABTE_PLUGINS")

    def __or__(self, other: Plugins | Iterable[Plugin]) -> Plugins:
        """These plugins and the other's, each once (by name; the first stays)."""
        names = {p.name for p in self.plugins}
        more = other.plugins if isinstance(other, Plugins) else tuple(other)
        return Plugins(self.plugins + tuple(p for p in more if p.name not in names))

    def __bool__(self) -> bool:
        return bool(self.plugins)

    def __iter__(self):
        return iter(self.plugins)

    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.plugins)

    def get(self, name: str) -> Plugin | None:
        return next((p for p in self.plugins if p.name == name), None)

    @property
    def leaves(self) -> dict[str, Action]:
        return {leaf.name: leaf for p in self.plugins for leaf in p.leaves}

    @property
    def elements(self) -> dict[str, Element]:
        return {e.tag: e for p in self.plugins for e in p.elements}

    @property
    def terms(self) -> dict[str, Term]:
        return {t.name: t for p in self.plugins for t in p.terms}

    @property
    def methods(self) -> dict[str, Baseline]:
        return {m.name: m for p in self.plugins for m in p.methods}

    def models(self) -> list[NodeModel]:
        """Every leaf's node model, for a palette (``palette | plugins.models()``)."""
        return [leaf.model(p.name) for p in self.plugins for leaf in p.leaves]

    def owner(self, what: str, name: str) -> Plugin | None:
        """The plugin that defines the ``what`` (:meth:`Plugin.defines`) called ``name``."""
        return next((p for p in self.plugins if name in p.defines(what)), None)

    @classmethod
    def installed(cls, modules: Iterable[str] = (), environ: dict | None = None) -> Plugins:
        """The plugins of the entry points, then those of ``ABTE_PLUGINS`` (``environ``, default
        ``os.environ``), then ``modules`` (``abte --plugin``): what every command runs with."""
        modules = tuple(modules)
        named = [*_split((os.environ if environ is None else environ).get(ENVIRONMENT, "")), *modules]
        loaded = [*installed_plugins(), *(load_plugin(ref, Position("--plugin" if ref in modules else ENVIRONMENT))
                                          for ref in dict.fromkeys(named))]
        return cls({(p.name, p.source): p for p in loaded}.values())  # one module named twice loads once

    def with_names(self, names: Iterable[str], pos: Position = NOWHERE) -> Plugins:
        """These plugins and the installed ones that ``names`` asks for (a scenario's ``plugins``);
        a name neither here nor installed is a :class:`PluginError` at ``pos``."""
        missing = [n for n in names if self.get(n) is None]
        if not missing:
            return self
        found = {p.name: p for p in installed_plugins()}
        found |= {name: load_plugin(BUILT_IN[name]) for name in missing if name in BUILT_IN and name not in found}
        for name in missing:
            if name not in found:
                close = did_you_mean(name, {*found, *self.names()}, lambda s: f"'{s}'")
                raise PluginError(f"plugin '{name}' is not installed", pos, (f"{close} " if close else "")
                                  + "pip install the plugin's package, or name its module with --plugin MODULE")
        return self | (found[n] for n in missing)


def _split(text: str) -> list[str]:
    return [part.strip() for part in text.split(",") if part.strip()]


def load_plugin(reference: str, where: Position = NOWHERE) -> Plugin:
    """The plugin of ``module`` (its attribute ``plugin``) or ``module:attribute``; a
    :class:`PluginError` at ``where`` (the option or variable that named it) when there is none."""
    module_name, _, attribute = reference.partition(":")
    attribute = attribute or "plugin"
    try:
        module = importlib.import_module(module_name)
    except ImportError as err:
        raise PluginError(f"cannot import plugin module '{module_name}': {err}", where,
                          "install the plugin's package, or put its folder on PYTHONPATH") from None
    except Exception as err:  # noqa: BLE001 - the plugin's own code failed while importing
        raise PluginError(f"plugin module '{module_name}' failed to import: {type(err).__name__}: {err}",
                          where) from None
    value = getattr(module, attribute, None)
    if not isinstance(value, Plugin):
        raise PluginError(f"'{module_name}' has no Plugin named '{attribute}'", where,
                          "a plugin module defines plugin = abte_dsl.Plugin(…), or name it as module:attribute")
    return replace(value, source=f"{module_name}:{attribute}")


def installed_plugins() -> tuple[Plugin, ...]:
    """The plugins of the installed packages' :data:`ENTRY_POINTS` entry points, by name."""
    if not _declared():
        return ()
    from importlib.metadata import entry_points

    found = []
    for point in sorted(entry_points(group=ENTRY_POINTS), key=lambda p: p.name):
        where = Position(f"entry point '{point.name}' ({point.value})")
        plugin = load_plugin(point.value, where)
        if plugin.name != point.name:
            raise PluginError(f"the entry point names plugin '{point.name}' but loads plugin '{plugin.name}'", where,
                              "name the entry point after the plugin, as scenarios name it")
        found.append(plugin)
    return tuple(found)


def _declared() -> bool:
    """Whether an installed package declares an entry point of :data:`ENTRY_POINTS`: the
    ``entry_points.txt`` of every metadata folder on ``sys.path``, as ``importlib.metadata`` finds
    them. Reading them takes a few milliseconds where importing ``importlib.metadata`` takes some 60,
    and a command's start-up is counted in tenths of a second (``bench/startup.py``)."""
    heading = f"[{ENTRY_POINTS}]"
    for folder in dict.fromkeys(sys.path):
        try:
            entries = list(os.scandir(folder or "."))
        except OSError:
            continue
        for entry in entries:
            name = entry.name
            if name.endswith((".dist-info", ".egg-info", ".egg")):
                metadata = os.path.join(entry.path, "EGG-INFO") if name.endswith(".egg") else entry.path
                try:
                    with open(os.path.join(metadata, "entry_points.txt"), encoding="utf-8", errors="replace") as f:
                        if heading in f.read():
                            return True
                except OSError:
                    continue
    return False
