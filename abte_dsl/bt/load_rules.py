"""BT.CPP's load rules, one check each: a name, an attribute, a node, a reference. Each raises
:class:`TreeError` with the position, our reason and BT.CPP's own text (``btcpp``: "Error at line 3: ->
Node not recognized: MoveTo", its line counted in tinyxml2's print of the file, see :mod:`.tinyxml`); the
reader (:mod:`.xml`) runs them all and keeps every error.

What BT.CPP loads but this toolkit refuses is a :class:`Lint`: child counts and thresholds BT.CPP only
checks when the node is first ticked, ports such a node reads only then, and what BT.CPP ignores. The
reader drops Lints when it reads as BT.CPP does (``like_btcpp``, the ``abte_dsl.behaviortree`` API); the
runtime then fails at the first tick with BT.CPP's text (a Lint's ``btcpp``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

from ..errors import AbteError, TreeError, did_you_mean
from . import script
from .convert import converter, to_bool, to_integer
from .nodes import KINDS, NodeModel, Palette
from .tree import Node
from .xmlsafe import Source

ROOT_CHILDREN = ("BehaviorTree", "TreeNodesModel", "include")
ROOT_ATTRIBUTES = ("BTCPP_format", "main_tree_to_execute", "project_name")  # project_name: a Groot2 project
FIRST_TICK = "BT.CPP loads this file; it fails at the first tick"
# Built-in ports without a default that BT.CPP reads only when the node ticks, and the class it names then
READ_AT_TICK = {("Repeat", "num_cycles"): "RepeatNode", ("RetryUntilSuccessful", "num_attempts"): "RetryNode",
                ("Timeout", "msec"): "TimeoutNode", ("Delay", "delay_msec"): "DelayNode",
                ("Sleep", "msec"): "SleepNode"}
# BT.CPP's names of the types our palette spells its own way, as its conversion errors print them
CPP_TYPES = {f"SharedQueue<{t}>": f"std::shared_ptr<std::deque<{t}, std::allocator<{t}> > >"
             for t in ("int", "double", "bool", "std::string")}


class Lint(TreeError):
    """What BT.CPP loads and this toolkit refuses: a mistake BT.CPP finds only when the node is first
    ticked (its hint says so; ``btcpp`` is what BT.CPP raises then), or something BT.CPP ignores."""


def a(kind: str) -> str:
    """``kind`` with its article, as the word is said: "an Action", "a Condition"."""
    return f"{'an' if kind[:1] in 'AEIOU' else 'a'} {kind}"


def verify_text(line: int | Callable[[], int], text: str) -> str:
    """BT.CPP's ``VerifyXML`` error: the line is the element's in tinyxml2's print of the file, or a
    function that counts it (printing the file is the cost of a large tree's check: only an error pays it)."""
    return f"Error at line {line() if callable(line) else line}: -> {text}"


def missing_parameter(tag: str, port: str) -> str | None:
    """What BT.CPP raises when a node of :data:`READ_AT_TICK` cannot read its port at a tick."""
    cls = READ_AT_TICK.get((tag, port))
    return f"Missing parameter [{port}] in {cls}" if cls else None
# BT.CPP's pre- and post-condition attributes, in the order it tries them, and the script ports of built-ins
CONDITIONS = ("_failureIf", "_successIf", "_skipIf", "_while", "_onSuccess", "_onFailure", "_post", "_onHalted")
SCRIPT_PORTS = {("Script", "code"), ("ScriptCondition", "code"), ("Precondition", "if")}
GROOT_METADATA = ("editable",)


def check_root_child(elem, source: Source) -> None:
    if elem.tag not in ROOT_CHILDREN:
        hint = did_you_mean(elem.tag, ROOT_CHILDREN, lambda s: f"<{s}>") or "use <BehaviorTree>, <TreeNodesModel> or <include>"
        raise Lint(f"<{elem.tag}> cannot stand directly under <root>", source.pos(elem), hint + "; BT.CPP ignores it")


def root_warnings(root, source: Source) -> tuple[str, ...]:
    """BT.CPP 4 loads any ``BTCPP_format`` and warns when it is missing, and ignores attributes it does not
    know (a Groot2 project's ``project_name``): so do we, and ``fmt`` keeps them."""
    warnings = tuple(f"{source.pos(root, key)}: warning: unknown attribute '{key}' on <root> (BT.CPP ignores it; "
                     "fmt keeps it)" for key in root.keys() if key not in ROOT_ATTRIBUTES and not key.startswith("_"))
    fmt = root.get("BTCPP_format")
    if fmt is None:
        return (f"{source.pos(root)}: warning: <root> has no BTCPP_format (BT.CPP 4 loads it as a v4 file; "
                'add BTCPP_format="4")', *warnings)
    if fmt != "4":
        return (f'{source.pos(root, "BTCPP_format")}: warning: BTCPP_format="{fmt}" is read as BT.CPP v4 '
                '(as BT.CPP 4 does)', *warnings)
    return warnings


def node_model(elem, tag: str, attrs: dict, pos, palette: Palette, line: int | Callable[[], int] = 0) -> NodeModel:
    """The model of a node element whose compact tag is ``tag`` (``elem.tag`` may be its kind); ``line``
    is its line as BT.CPP counts it (:func:`verify_text`)."""
    if elem.tag in KINDS and elem.tag != "SubTree" and tag == elem.tag:
        raise TreeError(f"<{elem.tag}> without ID", pos, f'write <{elem.tag} ID="NodeName"/> or <NodeName/>',
                        verify_text(line, f"The tag <{elem.tag}> must have the attribute [ID]"))
    try:
        model = palette.require(tag, pos)
    except AbteError as err:
        raise TreeError(err.message, err.pos, err.hint, verify_text(line, f"Node not recognized: {tag}")) from None
    if elem.tag in KINDS and elem.tag != "SubTree" and model.kind != elem.tag:
        raise Lint(f"<{tag}> is {a(model.kind)}, not {a(elem.tag)}", pos, f"BT.CPP runs it as the {model.kind} it is")
    if model.kind == "SubTree" and not attrs.get("ID"):
        raise TreeError("<SubTree> has no ID", pos, "name the tree it runs: <SubTree ID=\"TreeID\"/>",
                        verify_text(line, "The tag <SubTree> must have the attribute [ID]"))
    return model


def check_port(model: NodeModel, key: str, value: str, pos, written: str = "") -> None:
    """``key="value"`` on a node of ``model``, written as the element ``<written>`` (its kind, in the
    explicit syntax)."""
    if model.port(key) is None:
        declared = ", ".join(p.name for p in model.ports)
        hint = did_you_mean(key, [p.name for p in model.ports]) or (
            f"its ports are {declared}" if declared else f"<{model.id}> has no ports")
        raise TreeError(f"port '{key}' is not declared for <{model.id}>", pos,
                        hint + "; editor metadata goes in _-prefixed attributes",
                        f"a port with name [{key}] is found in the XML (<{written or model.id}>, line {pos.line}) "
                        "but not in the providedPorts() of its registered node type.")
    if model.builtin:
        _check_literal(model, key, value, pos)
    if model.builtin and (model.id, key) in SCRIPT_PORTS:
        _check_script_port(model, key, value, pos)


def _check_script_port(model: NodeModel, key: str, value: str, pos) -> None:
    """BT.CPP parses a script port when it builds the node: a ``{key}`` has no value yet then, and an
    empty script is the one text it skips (it equals the node's initial script)."""
    if value.strip(" ")[:1] == "{" and value.strip(" ")[-1:] == "}":
        raise TreeError(f'<{model.id}> {key}="{value}" is read from the blackboard before it can be set', pos,
                        f"BT.CPP refuses it at load (missing port [{key}]); write the script itself",
                        missing_script(model.id, key))
    if value:
        script.check(value, f"<{model.id}> {key}", pos)


def _check_literal(model: NodeModel, key: str, value: str, pos) -> None:
    """A literal of a typed built-in port converts, as BT.CPP tries at load (``{key}`` is read per tick)."""
    port = model.port(key)
    convert = converter(port.type) if port.type != "NodeStatus" else None  # BT.CPP checks that one per tick
    if convert is None or (len(value) >= 3 and value[0] == "{" and value[-1] == "}"):
        return
    try:
        convert(value)
    except ValueError as exc:
        cpp = CPP_TYPES.get(port.type, port.type)
        raise TreeError(f'<{model.id}> {key}="{value}" is not a valid {port.type}', pos,
                        f"BT.CPP refuses it at load: {exc}",
                        f'The port with name "{key}" and value "{value}" can not be converted to {cpp}') from None


def missing_script(tag: str, key: str) -> str:
    """What BT.CPP raises at load for a script port it cannot read (missing, or a ``{key}``)."""
    return f"Missing parameter [{key}] in {tag}" if tag == "Precondition" else f"Missing port [{key}] in {tag}"


def check_script_ports(node_tag: str, attrs, pos) -> None:
    """A Script or ScriptCondition without ``code``, a Precondition without ``if``: BT.CPP refuses them at
    load; a node that reads a port only when it ticks and has no value for it is a :class:`Lint`."""
    for tag, key in SCRIPT_PORTS:
        if node_tag == tag and key not in attrs:
            raise TreeError(f"<{tag}> has no {key}", pos, f'add {key}="..."', missing_script(tag, key))
    for (tag, key), _ in READ_AT_TICK.items():
        if node_tag == tag and key not in attrs:
            raise Lint(f"<{tag}> needs the port '{key}'", pos, f'add {key}="..."; {FIRST_TICK}',
                       missing_parameter(tag, key))


# BT.CPP's texts for the child counts it checks at load, by kind, and at the first tick, by node
_AT_LOAD = {"Decorator": "The node '{}' must have exactly 1 child", "Control": "The node '{}' must have 1 or more children",
            "Action": "The node '{}' must not have any child", "Condition": "The node '{}' must not have any child",
            "SubTree": "<SubTree> with ID '{}' should not have any child"}
_AT_TICK = {"IfThenElse": "IfThenElseNode must have either 2 or 3 children",
            "WhileDoElse": "WhileDoElseNode must have either 2 or 3 children",
            **{f"Switch{n}": "Wrong number of children in SwitchNode; must be (num_cases + default)" for n in range(2, 7)}}


def check_children(node: Node, model: NodeModel, line: int | Callable[[], int] = 0) -> None:
    """Child counts, including the ones BT.CPP only checks at the first tick (a :class:`Lint`); ``line`` is
    the node's line as BT.CPP counts it."""
    least, most = model.children_range
    n = len(node.children)
    name = node.get("ID", "") if model.kind == "SubTree" else node.tag

    def btcpp() -> str:  # only an error prints it (counting BT.CPP's line prints the whole file)
        return verify_text(line, _AT_LOAD[model.kind].format(name))

    if model.is_leaf and n:
        raise TreeError(f"<{node.tag}> is a {model.kind.lower()} and cannot have children", node.pos, None, btcpp())
    if n < least or (most is not None and n > most):
        want = f"exactly {least}" if least == most else (f"{least} to {most}" if most else f"at least {least}")
        last = most if most is not None and most != least else least  # the number the noun follows
        message = f"<{node.tag}> has {n} {'child' if n == 1 else 'children'}, needs {want} " \
                  f"{'child' if last == 1 else 'children'}"
        if node.tag in _AT_TICK and n:
            raise Lint(message, node.pos, FIRST_TICK, _AT_TICK[node.tag])
        raise TreeError(message, node.pos, "a decorator wraps exactly one node" if model.kind == "Decorator" else None,
                        btcpp())
    if node.tag == "Parallel":
        _check_parallel(node)


def _check_parallel(node: Node) -> None:
    n = len(node.children)
    for port, default, never in (("success_count", -1, "succeed"), ("failure_count", 1, "fail")):
        raw = node.get(port, str(default))
        try:
            value = to_integer(raw)
        except ValueError:
            continue  # a blackboard reference such as {count}: checked when ticked
        threshold = value if value >= 0 else n + value + 1
        if threshold > n or threshold < 0:
            raise Lint(f"<Parallel> {port}={raw} cannot be met with {n} children", node.pos,
                       f"negative counts are taken from the child total: -1 means all; {FIRST_TICK}",
                       f"Number of children is less than threshold. Can never {never}.")


def subtree_errors(doc, broken=frozenset(), dangling: bool = True, known=None) -> Iterator[TreeError]:
    """Every ``<SubTree ID>`` that names no tree (unless not ``dangling``: BT.CPP finds those only in
    the trees it creates, and says "Can't find a tree with name"), and every way a tree reaches itself
    through SubTrees (on which BT.CPP 4.8 crashes); references to the ``broken`` trees (already reported)
    are left out; ``known`` are trees beside the document's (a Groot2 project's)."""
    trees = dict(known or {}) | doc.all_trees()
    calls: dict[str, list[Node]] = {}
    for tree_id, root in trees.items():
        calls[tree_id] = [sub for sub in root.find_all("SubTree") if sub.get("ID") and sub.get("ID") not in broken]
        for sub in calls[tree_id] if dangling else ():
            if sub.get("ID") not in trees:
                yield TreeError(f"<SubTree ID=\"{sub.get('ID')}\"> names no tree", sub.pos,
                                did_you_mean(sub.get("ID"), trees) or "trees here: " + ", ".join(trees))
    state: dict[str, int] = {}

    def visit(tree_id: str, stack: list[str]):
        """Depth-first along the SubTree calls: a call to a tree on the stack closes a cycle."""
        state[tree_id] = 1
        for sub in calls[tree_id]:
            target = sub.get("ID")
            if state.get(target) == 1:
                cycle = " -> ".join(stack[stack.index(target):] + [target])
                yield TreeError(f"recursive SubTree: {cycle}", sub.pos, "a tree may not contain itself")
            elif target in trees and target not in state:
                yield from visit(target, stack + [target])
        state[tree_id] = 2

    for tree_id in trees:
        if tree_id not in state:
            yield from visit(tree_id, [tree_id])


def remapping_errors(doc) -> Iterator[TreeError]:
    """Every ``<SubTree>`` call that leaves out a port its tree's model requires (one without a default),
    unless it ``_autoremap``\\ s, as BT.CPP refuses it when it builds the tree."""
    models = doc.subtree_models()
    for root in doc.all_trees().values():
        for sub in root.find_all("SubTree"):
            model = models.get(sub.get("ID"))
            if model is None or _autoremaps(sub):
                continue
            for port in model.ports:
                if sub.get(port.name) is None and not port.default:
                    yield TreeError(f"<SubTree ID=\"{model.id}\"> does not remap '{port.name}'", sub.pos,
                                    f"the model of '{model.id}' declares the port without a default; "
                                    f'add {port.name}="..."',
                                    f"In the <TreeNodesModel> the <Subtree ID=\"{model.id}\"> is defining a mandatory "
                                    f"port called [{port.name}], but you are not remapping it")


def _autoremaps(sub: Node) -> bool:
    try:
        return to_bool(sub.get("_autoremap", "false"))
    except ValueError:
        return False  # refused where the attribute is read

