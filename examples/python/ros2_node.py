"""A minimal ROS 2 node that puts objects away with consor.

Subscribes to ``consor/scene`` (``std_msgs/String``: a scene as JSON, either key style)
and publishes to ``consor/placements`` (``std_msgs/String``: JSON with ``placements``,
``ask``, ``rules`` and ``method`` as ``consor arrange --json`` gives them, or
``{"error": ..., "line": ..., "column": ...}`` for a scene consor cannot take).

    source /opt/ros/jazzy/setup.bash
    python examples/python/ros2_node.py --ros-args -p ask_below:=0.6
    ros2 topic pub --once consor/scene std_msgs/String \\
        "{data: '{\\"scene\\": {\\"shelf\\": [\\"cup\\"], \\"table\\": [\\"mug\\"]}}'}"

The node's logic is the plain function ``placements_message``, which runs (and is
tested) without ROS. consor releases the GIL while placing, so a
MultiThreadedExecutor keeps serving other callbacks meanwhile.
"""

import json
import sys

import consor

try:  # ROS 2 is optional: without it, only placements_message is usable.
    import rclpy
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import String
except ImportError:
    rclpy = None

REPLY_KEYS = ("placements", "ask", "rules", "method")


def placements_message(placer, scene_json, ask_below=None):
    """The reply to one scene message, as JSON text: the arrangement's placements,
    questions, rules and method, or the error with its position in the scene text."""
    try:
        arranged = placer.arrange(scene_json, ask_below=ask_below)
    except consor.SceneError as e:
        return json.dumps({"error": str(e), "line": e.line, "column": e.column})
    except consor.ConsorError as e:
        return json.dumps({"error": str(e)})
    return json.dumps({key: arranged[key] for key in REPLY_KEYS})


if rclpy is not None:

    class ConsorNode(Node):
        """Scenes in on ``consor/scene``, placements out on ``consor/placements``."""

        def __init__(self):
            super().__init__("consor")
            model = self.declare_parameter("model", "consor-evidence").value
            self.declare_parameter("ask_below", 0.0)
            self.placer = consor.Placer(model)
            self.get_logger().info(f"placing with {self.placer.method}")
            self.publisher = self.create_publisher(String, "consor/placements", 10)
            self.create_subscription(String, "consor/scene", self.on_scene, 10)

        def on_scene(self, message):
            ask_below = self.get_parameter("ask_below").value or None
            reply = placements_message(self.placer, message.data, ask_below)
            self.publisher.publish(String(data=reply))


def main():
    if rclpy is None:
        print("rclpy is not installed: source a ROS 2 setup first", file=sys.stderr)
        return 2
    rclpy.init()
    node = ConsorNode()
    try:
        rclpy.spin(node, executor=MultiThreadedExecutor())
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
