"""The plugins of one command line: the installed ones, those ``ABTE_PLUGINS`` names and those of ``abte
--plugin MODULE``, loaded when a command first needs them (``abte --help`` never does: loading reads
every installed package's entry points).
"""

from __future__ import annotations

import click

TYPE_CHECKING = False
if TYPE_CHECKING:
    from ..plugins import Plugins


class CommandPlugins:
    """The group's ``--plugin`` modules, and the plugins once loaded."""

    def __init__(self, modules: tuple[str, ...] = ()):
        self.modules = modules
        self._plugins: Plugins | None = None

    def get(self) -> Plugins:
        if self._plugins is None:
            from ..plugins import Plugins

            self._plugins = Plugins.installed(self.modules)
        return self._plugins


def command_plugins() -> CommandPlugins:
    """The running command's :class:`CommandPlugins` (a fresh one outside a command line)."""
    ctx = click.get_current_context(silent=True)
    found = ctx.find_object(CommandPlugins) if ctx is not None else None
    return found or CommandPlugins()
