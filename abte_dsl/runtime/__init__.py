"""Tick a behavior tree in pure Python with BehaviorTree.CPP 4.8's semantics, node for node.

The GE fitness loop ticks small trees hundreds of thousands of times, so :func:`load` compiles a
:class:`~abte_dsl.bt.tree.Node` tree once into plain slotted objects, one per node, whose ``tick`` is BT.CPP's
``executeTick``: no per-tick allocation, no lookup by name, statuses as small ints. Each class mirrors the
C++ source it names, including the parts that are easy to get wrong:

* a node's status is set from what its ``tick`` returns, except SKIPPED, which leaves it as it was
  (``TreeNode::executeTick``); a Sequence returning SKIPPED is therefore left RUNNING, as in BT.CPP;
* a parent halts only RUNNING children and resets every child it touches to IDLE (``haltChild``);
* a stateful leaf ticked while SUCCESS or FAILURE returns that status without calling anything
  (``StatefulActionNode::tick``), which is what a WhileDoElse's condition sees on its second tick;
* every BT.CPP tree carries a wake-up signal: SequenceWithMemory, Repeat and RetryUntilSuccessful return
  RUNNING after each child that completed from IDLE and raise it, and ``tickOnce`` then ticks the root
  again at once. Reactive parents see those RUNNINGs and halt their other children, so this is
  observable and is reproduced, stale signals included;
* the root is reset to IDLE (status only) when it completes (``Tree::tickRoot``).

Every BT.CPP 4 built-in runs, the scripting language and the pre/post-condition attributes included
(:mod:`.script`, :mod:`.conditions`); Sleep, Timeout and Delay wait on the clock the tree is given.
:mod:`.btcpp` runs the same trees in the real BehaviorTree.CPP. This stage may import :mod:`abte_dsl.bt`
and the ground (:mod:`abte_dsl.errors`).
"""

from .blackboard import Blackboard
from .compiler import (
                       CONSTANTS,
                       CONTROLS,
                       DECORATORS,
                       SCRIPT_ATTRIBUTES,
                       SUPPORTED,
                       Loader,
                       OnTick,
                       load,
)
from .leaves import Leaf, PerNode, SimpleDecorator, StatefulLeaf, check_leaves
from .status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, Status, TickError
from .tree import MAX_SETTLE, Tree

__all__ = ["Blackboard", "CONSTANTS", "CONTROLS", "DECORATORS", "FAILURE", "IDLE", "Leaf", "Loader", "MAX_SETTLE",
           "OnTick", "PerNode", "RUNNING", "SCRIPT_ATTRIBUTES", "SKIPPED", "SUCCESS", "SUPPORTED", "SimpleDecorator",
           "StatefulLeaf", "Status", "TickError", "Tree", "check_leaves", "load"]
