"""consor puts objects away the way a household already organizes its things.

Given a partially arranged scene (receptacles holding some objects, more objects on
the table) it infers the unstated organization from what is already placed and places
the rest. Every function here returns what the ``consor`` CLI prints with ``--json``,
as Python dicts and lists.
"""

import os
import sys
from typing import Any, Dict, List, Mapping, Optional, Sequence, Union

if sys.version_info >= (3, 11):
    from typing import Literal, NotRequired, TypedDict
else:  # typing_extensions ships with type checkers; nothing imports it at run time
    from typing_extensions import Literal, NotRequired, TypedDict

__version__: str
"""The version of the consor crates this package was built from."""

Scene = Union[str, Mapping[str, Any]]
"""A scene: JSON text or its dict, in either key style.

Named: ``{"scene": {"pantry": ["rice"], "top drawer": ["fork"], "table": ["spoon"]}}``.
Published (the ConSOR benchmark): receptacles keyed ``"1"`` .. ``"k"`` holding the 67
ConSOR objects. ``"objects"`` (every object of the scene) is optional.
"""

ModelName = Literal[
    "consor-evidence", "consor-open", "consor-benchmark", "nearest", "context", "affinity"
]
"""The shipped models a Placer loads by name (a checkpoint file's path also works)."""

Container = Union[str, int]
"""A receptacle: its name in a named scene, its number in a published-style one."""

StorePath = Union[str, "os.PathLike[str]"]
"""The path of a home store (one SQLite file holding any number of homes)."""

class RunnerUp(TypedDict, total=False):
    container: Container
    probability: float
    similarity: float

class Placement(TypedDict, total=False):
    object: str
    container: Container
    probability: float
    similarity: float
    runner_up: Optional[RunnerUp]
    because: List[str]
    principle: str
    remembered: str
    """Only for a home, when the placement rests on a memory, in words: "remembered:
    the oat milk was in the door shelf on 12-17"."""

class Question(TypedDict):
    object: str
    question: str
    options: List[Container]
    probability: float

class Arrangement(TypedDict):
    objects: List[str]
    scene: Dict[str, List[str]]
    placements: List[Placement]
    ask: List[Question]
    rules: Dict[str, str]
    method: str
    home: NotRequired[HomeNote]
    """Only with ``home=``."""

class HomeNote(TypedDict):
    name: str
    recalled: int
    """Remembered objects counted as examples of receptacles in view, or as the table
    objects' own past places."""
    overridden: int
    """Memories not used because today's view shows the object elsewhere (today's view
    wins; they are forgotten)."""
    evicted: int
    """Memories dropped by the home's limits in this update (the oldest first)."""

class RememberedObject(TypedDict):
    object: str
    source: Literal["seen", "placed", "corrected"]
    probability: Optional[float]
    """consor's probability, for ``"placed"``."""
    at: int
    """When it was last seen, placed or corrected there (Unix seconds)."""

class ReceptacleView(TypedDict):
    name: str
    last_seen: Optional[int]
    """When it was last in view (Unix seconds); None when only placed into."""
    objects: List[RememberedObject]
    rule: Optional[str]
    """What it holds, inferred from its remembered objects; None when it holds nothing."""

class HomeLimits(TypedDict):
    receptacles: int
    objects: int
    bytes: int

class HomeView(TypedDict):
    name: str
    created: int
    updated: int
    receptacles: List[ReceptacleView]
    evicted: int
    """Memories the limits have dropped since the home was made."""
    limits: HomeLimits
    bytes: int
    """Bytes of names it keeps, against ``limits["bytes"]``."""

class Updated(TypedDict):
    home: str
    changed: int
    evicted: int

class Forgotten(TypedDict):
    home: str
    forgot: Literal["home", "receptacle", "object"]
    name: Optional[str]
    removed: int

class Synset(TypedDict):
    name: str
    lexname: str
    lemma: str
    head_noun: bool
    hypernym_path: List[str]

class NearestKnown(TypedDict):
    object: str
    cosine: float

class Retail(TypedDict):
    category: Optional[List[str]]
    best: List[str]
    confidence: float
    level_confidences: List[float]

class Affordance(TypedDict):
    affordance: str
    value: Optional[bool]
    best: bool
    confidence: float

class PropertyValue(TypedDict):
    property: str
    value: str
    confidence: float
    source: str
    cue: str

class KnowledgeEntry(TypedDict):
    name: str
    embedding: str
    known: bool
    known_object: Optional[str]
    synset: Optional[Synset]
    nearest_known: List[NearestKnown]
    retail: Retail
    affordances: List[Affordance]
    properties: List[PropertyValue]
    labels: List[str]

SchemaGoals = TypedDict(
    "SchemaGoals",
    {
        "class": Optional[List[List[str]]],
        "utility": Optional[List[List[str]]],
        "affordance": Optional[List[List[str]]],
        "ooe": Optional[List[List[str]]],
        "aliased": bool,
    },
)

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

class HomeNotFoundError(ConsorError):
    """A home its store has never written (or has forgotten): raised by
    ``Placer.home`` and ``Placer.forget`` for an unknown name."""

class Placer:
    """A model loaded once, shared by every thread that places with it.

    ``model`` is ``"consor-evidence"`` (the default: any names, the placed objects'
    evidence first), ``"consor-open"`` (the open-vocabulary network),
    ``"consor-benchmark"`` (the 67 ConSOR objects, similarities), the no-learning
    ``"nearest"``, ``"context"`` or ``"affinity"`` (similarities), or the path of a
    checkpoint file of either network. ``sequential`` applies to consor-benchmark:
    place one object at a time, most confident first (True) or all at once as the
    paper does (False). The GIL is released while loading and placing.

    Raises ConsorError when the model cannot be loaded.
    """

    def __init__(
        self, model: Union[ModelName, str] = "consor-evidence", *, sequential: bool = True
    ) -> None: ...
    @property
    def method(self) -> str:
        """Which model places scenes, in words (the ``method`` of every arrangement)."""
    def arrange(
        self,
        scene: Scene,
        *,
        ask_below: Optional[float] = None,
        home: Optional[str] = None,
        store: Optional[StorePath] = None,
    ) -> Arrangement:
        """Puts every table object of ``scene`` away.

        Returns the ``consor arrange --json`` object: the arranged scene (``objects``,
        ``scene``), ``placements`` (``object``, ``container``, ``probability``,
        ``runner_up``, ``because``, ``principle``), ``ask``, ``rules`` and ``method``.
        With ``ask_below``, objects whose probability is under it stay on the table and
        are asked about in ``ask`` instead.

        With ``home`` (its name: ASCII letters, digits, ``-``, ``_`` and ``.``, at most
        64), the scene is placed with what that home remembers (consor-evidence only),
        then today's view and the placements are remembered, as ``consor arrange --home``
        does: the answer gains ``home`` (``name``, ``recalled``, ``overridden``,
        ``evicted``) and each placement that rests on a memory its ``remembered``.
        ``store`` is the path of the home store (SQLite), or a PostgreSQL URL
        (``postgres://…``, shared by several servers; default
        ``$CONSOR_DATA/homes.sqlite``, else ``consor/homes.sqlite`` in the XDG data
        folder), opened once by this Placer and kept.

        Raises SceneError for a scene that cannot be read or placed, LimitError past
        500 objects or 128 receptacles, ConsorError for a bad ``ask_below``, a bad home
        name, a ``store`` without a ``home``, a store that cannot be opened.
        """
    def home(self, name: str, *, store: Optional[StorePath] = None) -> HomeView:
        """What the home ``name`` remembers: the ``consor home show --json`` object
        (``name``, ``created``, ``updated``, ``receptacles``, each with its ``name``,
        ``last_seen``, ``objects`` (``object``, ``source``, ``probability``, ``at``) and
        ``rule``; ``evicted``, ``limits``, ``bytes``). Times are Unix seconds; a
        ``source`` is ``"seen"``, ``"placed"`` (by consor) or ``"corrected"`` (by a
        person). ``store`` is as for ``arrange``.

        Raises HomeNotFoundError for a home never written, ConsorError for a bad home
        name or a store that cannot be opened.
        """
    def correct(
        self, name: str, corrections: Mapping[str, str], *, store: Optional[StorePath] = None
    ) -> Updated:
        """A person's corrections of the home ``name``, as by ``consor home correct``: each
        object of ``corrections`` (object name → receptacle name) is remembered in that
        receptacle and nowhere else; corrections weigh most in the home's next
        arrangements. A home never written is made. Returns ``home``, ``changed``
        (memories written or removed) and ``evicted`` (memories dropped by the home's
        limits). ``store`` is as for ``arrange``.

        Raises ConsorError for a bad home name, no corrections, a name that is not a
        string, an empty or over-long object or receptacle name, a store that cannot be
        opened.
        """
    def forget(
        self,
        name: str,
        *,
        receptacle: Optional[str] = None,
        object: Optional[str] = None,
        store: Optional[StorePath] = None,
    ) -> Forgotten:
        """Forgets what the home ``name`` remembers, as by ``consor home forget``: all of
        it, or only the ``receptacle`` and what it is remembered to hold, or only the
        ``object``, wherever it is remembered. Returns ``home``, ``forgot`` (``"home"``,
        ``"receptacle"`` or ``"object"``), ``name`` (the receptacle or object; None for
        the home) and ``removed`` (memories removed). ``store`` is as for ``arrange``.

        Raises HomeNotFoundError for a home never written, ConsorError for a bad home
        name, both ``receptacle`` and ``object``, a store that cannot be opened.
        """
    def knowledge(self, names: Sequence[str]) -> List[KnowledgeEntry]:
        """What consor knows or infers about each name: the ``consor knowledge --json``
        entries, in order (any number of names), each with its ``properties`` (property,
        value, confidence, source, cue) and ``labels`` ("size 2T").

        Raises ConsorError for an empty or over-long name.
        """

def arrange(
    scene: Scene,
    *,
    ask_below: Optional[float] = None,
    home: Optional[str] = None,
    store: Optional[StorePath] = None,
) -> Arrangement:
    """``Placer().arrange(scene, ask_below=..., home=..., store=...)`` with a default
    Placer (consor-evidence) made on first use and shared by every later call, as are
    the home stores it opens."""

def knowledge(names: Sequence[str]) -> List[KnowledgeEntry]:
    """``Placer().knowledge(names)`` with the default Placer."""

def schemas(objects: Sequence[str]) -> SchemaGoals:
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
