"""consor puts objects away the way a household already organizes its things.

Given a partially arranged scene (receptacles holding some objects, more objects on
the table) it infers the unstated organization from what is already placed and places
the rest. The work is done by the compiled module ``consor._native`` (Rust, the same
code as the ``consor`` CLI and server); see ``__init__.pyi`` for the API and
docs/python.md in the repository for a guide.
"""

from ._native import (
    ConsorError,
    HomeNotFoundError,
    LimitError,
    Placer,
    SceneError,
    __version__,
    arrange,
    knowledge,
    scene_edit_distance,
    schemas,
)

__all__ = [
    "ConsorError",
    "HomeNotFoundError",
    "LimitError",
    "Placer",
    "SceneError",
    "__version__",
    "arrange",
    "knowledge",
    "scene_edit_distance",
    "schemas",
]
