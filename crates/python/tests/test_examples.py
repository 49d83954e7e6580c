"""examples/python: the script that arranges a scene, and the ROS 2 node's logic (ROS
itself is not installed here: the node's module must import without it)."""

import importlib.util
import json
import pathlib
import subprocess
import sys

import consor

REPO = pathlib.Path(__file__).resolve().parents[3]
EXAMPLES = REPO / "examples" / "python"
KITCHEN = REPO / "examples" / "free-text-kitchen.json"


def load(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_arrange_scene_script_prints_each_placement():
    run = subprocess.run(
        [sys.executable, str(EXAMPLES / "arrange_scene.py")],
        capture_output=True, text=True, timeout=300,
    )
    assert run.returncode == 0, run.stderr
    expected = consor.arrange(KITCHEN.read_text(encoding="utf-8"))
    lines = run.stdout.splitlines()
    assert lines[0] == f"placed by {expected['method']}"
    for p in expected["placements"]:
        assert f"  {p['object']} -> {p['container']} ({p['probability']:.2f}): {p['principle']}" in lines


def test_arrange_scene_script_reports_a_bad_file(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"scene": {"shelf": ["cup"],\n "table": [42]}}', encoding="utf-8")
    run = subprocess.run(
        [sys.executable, str(EXAMPLES / "arrange_scene.py"), str(bad)],
        capture_output=True, text=True, timeout=300,
    )
    assert run.returncode == 2
    assert "(line 2, column 13)" in run.stderr


def test_ros2_node_imports_without_ros_and_refuses_to_start():
    node = load("ros2_node")
    assert node.rclpy is None
    assert node.main() == 2


def test_ros2_node_replies_with_the_placements():
    node = load("ros2_node")
    placer = consor.Placer()
    text = KITCHEN.read_text(encoding="utf-8")
    reply = json.loads(node.placements_message(placer, text))
    arranged = placer.arrange(text)
    assert reply == {key: arranged[key] for key in ("placements", "ask", "rules", "method")}
    # Just above the least confident placement: that one, at least, is asked about.
    least = min(p["probability"] for p in arranged["placements"])
    asked = json.loads(node.placements_message(placer, text, ask_below=least + 1e-9))
    assert asked["ask"] and len(asked["ask"]) + len(asked["placements"]) == 6
    assert all(q["probability"] < least + 1e-9 for q in asked["ask"])
    assert all(p["probability"] >= least + 1e-9 for p in asked["placements"])


def test_ros2_node_replies_with_errors_and_their_position():
    node = load("ros2_node")
    placer = consor.Placer()
    reply = json.loads(node.placements_message(placer, '{"scene": {"shelf": ["cup"]'))
    assert reply["line"] == 1 and reply["column"] == 27 and "EOF" in reply["error"]
    reply = json.loads(node.placements_message(placer, '{"scene": {"shelf": ["cup"], "table": ["mug"]}}', ask_below=7))
    assert reply == {"error": "ask_below must be a probability from 0 to 1, not 7"}
