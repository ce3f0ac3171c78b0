"""The virtual robot: an HTTP server speaking the robot protocol (docs/robot-protocol.md) that serves
frames rendered (by :mod:`detection.render`) from its current pose under a scene of
nodes. Run it with ``python -m simulator.robot --port 8081``, or start it in-process
with :func:`start_robot_server` (port 0 picks a free port)."""

from simulator.robot.scene import Scene, default_scene, load_scene
from simulator.robot.server import RobotServer, VirtualRobot, start_robot_server

__all__ = ["RobotServer", "Scene", "VirtualRobot", "default_scene", "load_scene", "start_robot_server"]
