"""A real team: every robot its own process, the handshake over a :class:`~abte_dsl.command.netbus.NetBus`.

- :mod:`.robot`: one robot (``abte robot``): it ticks its command tree on the network bus (auctioneer when
  it received the task list), evolves and splices its execution subtree, runs its mission in its own copy
  of the world, watches its peers' heartbeats and re-auctions a dead robot's unfinished tasks, and writes
  its part: final tree, log, and a JSON record of what it did.
- :mod:`.launch`: the team (``abte team``): one process per robot on this machine (or the commands to start
  them elsewhere), every process reaped, and the parts gathered into the run folder ``abte run`` writes.

This stage runs robots end to end, so it sits beside :mod:`abte_dsl.pipeline`, whose GE it calls: it may
import the pipeline and every stage below it, never the report or the command line.
"""
