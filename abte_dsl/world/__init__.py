"""The Disaster Rescue world: scenario files, the world's terrain, robots and tasks with the leaves that act
on them and the events they report, the one discrete-event loop, the simulation of a team, and the fitness
that scores a tree by simulating it.

It is the last stage of the method's data flow and the first of its inputs. It may import every stage below
it (:mod:`abte_dsl.command` for the cost model, :mod:`abte_dsl.ge`, :mod:`abte_dsl.runtime`,
:mod:`abte_dsl.bt`) and the ground, never :mod:`abte_dsl.pipeline` or anything above.
"""
