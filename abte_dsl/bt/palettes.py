"""Reading a palette: the node models a BT.CPP file declares in its ``<TreeNodesModel>`` (``trees/nodes.xml``,
any tree file), or a Groot2 project's (:mod:`.project`), which brings its files' models and trees.

Apart from :mod:`.nodes`, which defines the models, so that reading a palette imports no tree reader
until a file includes others.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import TreeError, raises
from .nodes import BUILTINS, Palette, models_from_element
from .xmlsafe import read_xml


@raises(TreeError)
def read_palette(path: str | Path) -> Palette:
    """The built-ins plus the models declared in ``path`` (any BT.CPP file with a ``<TreeNodesModel>``); a
    file that includes others, as a Groot2 project (``.btproj``) does, with theirs and their trees."""
    source = read_xml(path)
    if source.root.tag == "root" and source.root.find("include") is not None:
        from .project import read_project_palette  # a file of included trees: theirs too

        return read_project_palette(path)
    models = [m for tnm in source.root.iter("TreeNodesModel") for m in models_from_element(tnm, source, [])]
    if source.root.tag != "root" and source.root.tag != "TreeNodesModel":
        raise TreeError(f"<{source.root.tag}> is not a palette", source.pos(source.root),
                        "a palette is a BT.CPP file with a <TreeNodesModel>")
    return BUILTINS | models
