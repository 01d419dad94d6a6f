"""`gail-footstep viz`: relay the live graph to Foxglove (a WebSocket server, foxglove-sdk).

Open Foxglove, "Open connection", Foxglove WebSocket, ws://HOST:PORT, and import
docs/foxglove_layout.json for the map, the scan, the robot, the footsteps and /gait_status. The
relay runs until Ctrl-C and prints, every `--status-period` seconds, how many messages each
channel relayed. Recorded bags (MCAP) open in Foxglove directly.
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--host", default="127.0.0.1", help="interface to listen on (0.0.0.0: all)")
    parser.add_argument("--port", type=int, default=8765, help="WebSocket port (Foxglove's default 8765; 0 = any)")
    parser.add_argument("--namespace", default="", help="the graph's ROS namespace, e.g. /robot_a")
    parser.add_argument("--status-period", type=float, default=10.0, help="seconds between count lines (0 = none)")


def run(args: argparse.Namespace) -> int:
    import time

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from sim_bridge.nodes.spinner import Spinner

    from gail_footstep.viz.foxglove_relay import FoxgloveRelay, RelayConfig

    config = RelayConfig(host=args.host, port=args.port)
    rclpy.init()
    node = rclpy.create_node("foxglove_relay", namespace=args.namespace or None)
    relay = FoxgloveRelay(node, config)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = Spinner(executor, name="foxglove_relay").start()
    print(f"[viz] Foxglove WebSocket server on ws://{config.host}:{relay.port} relaying {len(relay.channels)} "
          f"topics: {', '.join(relay.channels)}", flush=True)
    try:
        last = time.monotonic()
        while rclpy.ok():
            time.sleep(0.2)
            if args.status_period > 0 and time.monotonic() - last >= args.status_period:
                last = time.monotonic()
                with relay.lock:
                    counts = dict(relay.counts)
                print("[viz] relayed: " + ", ".join(f"{k} {v}" for k, v in counts.items()), flush=True)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        relay.close()
        spinner.stop()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
