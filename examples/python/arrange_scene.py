"""Arrange a scene from Python and print where each object went, and why.

    python examples/python/arrange_scene.py [SCENE.json]

Without an argument it arranges examples/free-text-kitchen.json. Needs the consor
wheel installed (docs/python.md).
"""

import pathlib
import sys

import consor

KITCHEN = pathlib.Path(__file__).resolve().parents[1] / "free-text-kitchen.json"


def main(argv):
    path = pathlib.Path(argv[1]) if len(argv) > 1 else KITCHEN
    placer = consor.Placer()  # load once, place many scenes
    try:
        arranged = placer.arrange(path.read_text(encoding="utf-8"))
    except consor.SceneError as e:
        where = f" (line {e.line}, column {e.column})" if e.line else ""
        print(f"{path}: {e}{where}", file=sys.stderr)
        return 2
    print(f"placed by {arranged['method']}")
    for p in arranged["placements"]:
        print(f"  {p['object']} -> {p['container']} ({p['probability']:.2f}): {p['principle']}")
    for receptacle, rule in arranged["rules"].items():
        print(f"  {receptacle} holds {rule}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
