"""consor puts objects away the way a household already organizes its things.

Given a partially arranged scene (receptacles holding some objects, more objects on
the table) it infers the unstated organization from what is already placed and places
the rest. Every function here returns what the ``consor`` CLI prints with ``--json``,
as Python dicts and lists.
"""

from typing import Any, Dict, List, Mapping, Optional, Sequence, Union

__version__: str
"""The version of the consor crates this package was built from."""

Scene = Union[str, Mapping[str, Any]]
"""A scene: JSON text or its dict, in either key style.

Named: ``{"scene": {"pantry": ["rice"], "top drawer": ["fork"], "table": ["spoon"]}}``.
Published (the ConSOR benchmark): receptacles keyed ``"1"`` .. ``"k"`` holding the 67
ConSOR objects. ``"objects"`` (every object of the scene) is optional.
"""

class ConsorError(ValueError):
    """Every error consor raises: a ValueError whose message is the CLI's."""

class SceneError(ConsorError):
    """A scene that cannot be read or placed.

    ``line`` and ``column`` (1-based) locate the fault when the scene was JSON text;
    they are None for a dict or a fault of the whole scene.
    """

    line: Optional[int]
    column: Optional[int]

class LimitError(ConsorError):
    """An input past one of consor's limits (objects or receptacles of a scene, names
    asked about at once)."""

class Placer:
    """A model loaded once, shared by every thread that places with it.

    ``model`` is ``"consor-evidence"`` (the default: any names, the placed objects'
    evidence first), ``"consor-open"`` (the open-vocabulary network),
    ``"consor-benchmark"`` (the 67 ConSOR objects, similarities) or the path of a
    checkpoint file of either network. ``sequential`` applies to consor-benchmark:
    place one object at a time, most confident first (True) or all at once as the
    paper does (False). The GIL is released while loading and placing.

    Raises ConsorError when the model cannot be loaded.
    """

    def __init__(self, model: str = "consor-evidence", *, sequential: bool = True) -> None: ...
    @property
    def method(self) -> str:
        """Which model places scenes, in words (the ``method`` of every arrangement)."""
    def arrange(self, scene: Scene, *, ask_below: Optional[float] = None) -> Dict[str, Any]:
        """Puts every table object of ``scene`` away.

        Returns the ``consor arrange --json`` object: the arranged scene (``objects``,
        ``scene``), ``placements`` (``object``, ``container``, ``probability``,
        ``runner_up``, ``because``, ``principle``), ``ask``, ``rules`` and ``method``.
        With ``ask_below``, objects whose probability is under it stay on the table and
        are asked about in ``ask`` instead.

        Raises SceneError for a scene that cannot be read or placed, LimitError past
        500 objects or 128 receptacles, ConsorError for a bad ``ask_below``.
        """
    def knowledge(self, names: Sequence[str]) -> List[Dict[str, Any]]:
        """What consor knows or infers about each name: the ``consor knowledge --json``
        entries, in order (any number of names), each with its ``properties`` (property,
        value, confidence, source, cue) and ``labels`` ("size 2T").

        Raises ConsorError for an empty or over-long name.
        """

def arrange(scene: Scene, *, ask_below: Optional[float] = None) -> Dict[str, Any]:
    """``Placer().arrange(scene, ask_below=...)`` with a default Placer (consor-evidence)
    made on first use and shared by every later call."""

def knowledge(names: Sequence[str]) -> List[Dict[str, Any]]:
    """``Placer().knowledge(names)`` with the default Placer."""

def schemas(objects: Sequence[str]) -> Dict[str, Any]:
    """The goal of a multiset of ConSOR objects under each schema: the ``consor schemas
    --json`` object (``class``, ``utility``, ``affordance``, ``ooe``: lists of
    containers' object names, or None where the schema rejects the multiset;
    ``aliased``).

    Raises ConsorError for a name that is not one of the 67 ConSOR objects, LimitError
    past 200 objects.
    """

def scene_edit_distance(a: Scene, b: Scene) -> Optional[int]:
    """The scene edit distance between two published-style scenes (``consor sed``):
    the fewest object moves that turn ``a`` into ``b``, the containers matched in the
    best order; None (infinite) when the scenes have different numbers of containers or
    different object multisets.

    Raises SceneError for a scene that cannot be read.
    """
