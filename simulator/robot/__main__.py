"""``python -m simulator.robot [--host 127.0.0.1] [--port 8081] [--scene FILE] [--seed N]``"""

from __future__ import annotations

import argparse
import sys

from detection.inputs import InputError
from simulator.robot.scene import default_scene, load_scene
from simulator.robot.server import RobotServer, VirtualRobot


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m simulator.robot", description="Serve a virtual VLP robot over HTTP."
    )
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=8081)
    parser.add_argument("--scene", default=None, help="scene JSON (default: the thesis testbed)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--verbose", action="store_true", help="log every request")
    args = parser.parse_args(argv)
    try:
        scene = load_scene(args.scene) if args.scene else default_scene()
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    server = RobotServer((args.host, args.port), VirtualRobot(scene, args.seed), verbose=args.verbose)
    print(f"virtual robot on {server.url} (Ctrl-C to stop)", file=sys.stderr)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
