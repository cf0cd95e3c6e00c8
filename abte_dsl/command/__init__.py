"""The command layer (paper §2.2, §3.1): handshake packets, the buses that carry them, the handshake's
roles, the SSI auction with its cost model (Eq. 1-4), and the driver that ticks every robot's command tree.

Its output is an :class:`~abte_dsl.command.auction.Allocation`; evolving and executing it are later stages,
reached only through callbacks (an ``evolver``). It may import :mod:`abte_dsl.runtime`, :mod:`abte_dsl.bt`
and the ground.
"""
