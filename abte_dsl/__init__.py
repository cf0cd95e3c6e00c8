"""abte_dsl: Auction-Based Behavior Tree Evolution (Wen et al., Appl. Sci. 2024) as a toolkit.

A heterogeneous robot team splits its tasks by an SSI auction that runs inside one fixed behavior tree,
each robot evolves its execution subtree by grammatical evolution, and the trees it writes load in
BehaviorTree.CPP v4 and Groot2.
"""

__version__ = "0.1.0"
