"""The compiled core: the modules on the evolution's hot path, which the build compiles with Cython
where a C compiler is present (``setup.py``), and which stay plain Python where one is not.

A compiled module is the same source run without the interpreter's loop (a ``.pxd`` file beside one
declares for the compiler its hottest loops' small ints and lists, and the classes whose fields its
neighbours read, the world's robots, the engine and its draws, the grammar's tables, as C structs;
plain Python never reads it), so a seeded run gives the same individuals, fitnesses and files either
way; only its speed differs (docs/evolution.md §8). This module names them, tells which ones a process
runs compiled, and finds a build older than its source (an edited module, or a ``.pxd``).

A stale build is never run silently. In a source checkout, ``import abte_dsl`` (so every entry point:
``abte``, ``python -m abte_dsl``, a notebook) first calls :func:`run_plain_if_stale`, which, when a
source or a ``.pxd`` was edited after the build, makes the process import every module of
:data:`MODULES` from its source and says so in one warning line (a :class:`StaleBuildWarning`, from
module ``abte_dsl``: ``python -W "ignore:::abte_dsl"`` silences it). It falls back rather than refuse
to run because the plain modules are the same source: the results are the same, only slower, and the
edit the user just made takes effect at once, where the old build would run code that no longer
exists; ``pip install -e .`` makes it fast again. It falls back for all of them, not the edited one
alone, because compiled modules ``cimport`` each other's C classes (the ``.pxd`` files): beside a
plain ``world/rescue.py`` the compiled ``world/fitness`` refuses to load (``abte_dsl.world.rescue.
Terrain size changed, may indicate binary incompatibility``).

The processes a run starts make the same choice, so that no module is compiled in one process and
plain in another: a forked one keeps the parent's import finder, and a spawned one (a ``spawn`` pool, a
Dask worker) finds :data:`PLAIN` in its environment and imports the plain modules without a second
warning.

This module imports nothing from the package, so that ``setup.py`` can read :data:`MODULES` before
anything is built, and nothing at all but ``os`` and ``sys`` until asked, so that ``import abte_dsl``
stays instant: the check is a few dozen ``stat`` calls, and only in a source checkout.
"""

from __future__ import annotations

import os
import sys

TYPE_CHECKING = False  # true for type checkers; typing is not imported
if TYPE_CHECKING:
    from pathlib import Path

MODULES = (
    "abte_dsl.bt.phenotype",
    "abte_dsl.command.cost",
    "abte_dsl.ge.draws",
    "abte_dsl.ge.tables",
    "abte_dsl.ge.growth",
    "abte_dsl.ge.moves",
    "abte_dsl.ge.mapping",
    "abte_dsl.ge.evolution",
    "abte_dsl.runtime.fused",
    "abte_dsl.world.fitness",
    "abte_dsl.world.loop",
    "abte_dsl.world.rescue",
    "abte_dsl.world.simulate",
)
ROOT = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))  # the checkout, or site-packages
PLAIN = "ABTE_DSL_PLAIN"  # set to ROOT by a process running the plain modules, for the processes it starts


class StaleBuildWarning(UserWarning):
    """The compiled core is older than its source, so the plain modules run."""


def source(module: str) -> Path:
    """The ``.py`` file a module of :data:`MODULES` is built from."""
    from pathlib import Path

    return Path(_file(module, ".py"))


def built(module: str) -> Path | None:
    """The compiled file of ``module`` beside its source, or ``None`` if it was not built."""
    from pathlib import Path

    found = _build(module)
    return Path(found[0]) if found else None


def compiled() -> list[str]:
    """The modules of :data:`MODULES` that this process imports (or has imported) compiled."""
    from importlib.machinery import ExtensionFileLoader
    from importlib.util import find_spec

    return [m for m in MODULES
            if (spec := find_spec(m)) is not None and isinstance(spec.loader, ExtensionFileLoader)]


def stale() -> list[Path]:
    """In a source checkout (an editable install), the sources edited since they were compiled: the old
    build would run. A module is built from its source, its ``.pxd`` and the ``.pxd`` files that one
    cimports. (An installed wheel writes its sources and compiled modules at once, in no set order, so
    there is nothing to tell.) When no source is newer than the oldest build, it is one ``stat`` a file."""
    if not os.path.exists(os.path.join(ROOT, "setup.py")):
        return []
    builds = {m: found[1] for m in MODULES if (found := _build(m))}
    sources = [when for m in MODULES for suffix in (".py", ".pxd")
               if (when := _mtime(_file(m, suffix))) is not None]
    if not builds or max(sources) <= min(builds.values()):
        return []
    from pathlib import Path

    return [Path(file) for file in dict.fromkeys(file for m, when in builds.items()
                                                 for file in (_file(m, ".py"), *_declarations(m))
                                                 if (_mtime(file) or 0.0) > when)]


def run_plain_if_stale() -> None:
    """The plain modules for a stale build (a warning says so, and how to rebuild), or where the process
    that started this one chose them; nothing otherwise. Call it before any of :data:`MODULES` is imported."""
    if os.environ.get(PLAIN) == os.fspath(ROOT):
        plain()
        return
    edited = stale()
    if edited:
        plain()
        _warn(edited)


def plain() -> None:
    """Make this process, and the processes it starts, import the modules of :data:`MODULES` from their
    source, not compiled: call it before any of them is imported (the benchmarks time both in one run;
    the tests hold both to the same results)."""
    if not any(isinstance(finder, _Source) for finder in sys.meta_path):
        sys.meta_path.insert(0, _Source())
    os.environ[PLAIN] = os.fspath(ROOT)


def _warn(edited: list[Path]) -> None:
    import warnings

    first = os.path.relpath(edited[0], ROOT)
    what = f"{first} was" if len(edited) == 1 else f"{first} and {len(edited) - 1} more files were"
    message = (f"{what} edited after it was compiled: running the plain Python modules (same results, "
               "slower); rebuild with pip install -e .")
    warnings.warn_explicit(message, StaleBuildWarning, "abte_dsl", 0)  # one line: no source line to show


def _file(module: str, suffix: str) -> str:
    return os.path.join(ROOT, *module.split(".")) + suffix


def _build(module: str) -> tuple[str, float] | None:
    """The compiled file of ``module`` beside its source and when it was written, or ``None``."""
    from importlib.machinery import EXTENSION_SUFFIXES

    for suffix in EXTENSION_SUFFIXES:
        if (when := _mtime(path := _file(module, suffix))) is not None:
            return path, when
    return None


def _mtime(file: str) -> float | None:
    """When ``file`` was last written, or ``None`` if there is none."""
    try:
        return os.stat(file).st_mtime
    except FileNotFoundError:
        return None


def _declarations(module: str) -> list[str]:
    """The ``.pxd`` files a module is compiled with: its own, and those it cimports, in turn."""
    own = _file(module, ".pxd")
    if not os.path.exists(own):
        return []
    with open(own, encoding="utf-8") as text:
        cimported = [line.split()[1] for line in text if line.startswith("from ") and " cimport " in line]
    return [own, *(d for m in cimported if m in MODULES for d in _declarations(m))]


class _Source:
    """A meta path finder that gives :data:`MODULES` their source files."""

    def find_spec(self, name, path, target=None):
        from importlib.util import spec_from_file_location

        return spec_from_file_location(name, _file(name, ".py")) if name in MODULES else None
