"""System test: `gail-footstep viz` relays the live graph to a Foxglove WebSocket client.

A plain WebSocket client (the `websockets` package, no Foxglove code) speaks the Foxglove
WebSocket protocol: it reads the server's "advertise" of channels, subscribes to every one, and
decodes the binary MessageData frames (opcode 1, uint32 subscription id, uint64 log time, payload).
Each relayed channel must deliver a message whose CDR payload decodes (rosbags) as its type.
"""

from __future__ import annotations

import asyncio
import json
import re
import struct
import subprocess

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rosbags.typesys import Stores, get_typestore
from visualization_msgs.msg import MarkerArray

from gail_footstep import conversions as gcv
from gail_footstep.viz.foxglove_relay import RELAYED
from sim_bridge.processes import stop_group, wait_for

pytestmark = pytest.mark.system


async def _receive_all(port: int, wanted: set[str], timeout_s: float) -> tuple[dict, dict]:
    import websockets

    channels, payloads = {}, {}
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"],
                                  max_size=None) as ws:
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout_s
        subscribed: dict[int, str] = {}
        while loop.time() < deadline and not wanted <= set(payloads):
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=max(0.1, deadline - loop.time()))
            except asyncio.TimeoutError:
                break
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg.get("op") == "advertise":
                    new = []
                    for ch in msg["channels"]:
                        channels[ch["topic"]] = ch
                        sub_id = len(subscribed) + 1
                        subscribed[sub_id] = ch["topic"]
                        new.append({"id": sub_id, "channelId": ch["id"]})
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
            elif frame[0] == 1:  # MessageData
                sub_id, _log_time = struct.unpack_from("<IQ", frame, 1)
                payloads.setdefault(subscribed[sub_id], bytes(frame[13:]))
    return channels, payloads


def test_viz_relays_every_channel_to_a_websocket_client(start_node, tmp_path):
    sim = start_node("sim_bridge", "sim_node", params={"real_time_factor": 1.0, "suite": "smoke"})
    start_node("elevation_map", "elevation_mapping_node", params={"use_sim_time": True, "ready_topic": ""})
    start_node("gail_footstep", "swing_controller_node", params={"use_sim_time": True})
    log = open(tmp_path / "viz.log", "w")
    viz = subprocess.Popen(["gail-footstep", "viz", "--port", "0", "--status-period", "1"], stdout=log,
                           stderr=subprocess.STDOUT, start_new_session=True)
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node("marker_source", context=context)

    def output() -> str:
        with open(tmp_path / "viz.log", errors="replace") as f:
            return f.read()[-3000:]

    try:
        assert wait_for(lambda: "ws://" in output() or viz.poll() is not None, 60.0), output()
        port = int(re.search(r"ws://127\.0\.0\.1:(\d+)", output()).group(1))
        # the footstep markers come from a plan; here the test is the source
        pub = node.create_publisher(MarkerArray, "/footstep_markers", 10)
        markers = gcv.footstep_markers(np.array([[1.0, 0.2, 0.0], [1.1, -0.2, 0.0]]), [0, 1], 1.0, "plan", 0)
        wanted = {node.resolve_topic_name(t.rel) for t in RELAYED}

        async def run():
            async def keep_publishing():
                while True:
                    pub.publish(markers)
                    await asyncio.sleep(0.2)

            task = asyncio.ensure_future(keep_publishing())
            try:
                return await _receive_all(port, wanted, 60.0)
            finally:
                task.cancel()

        channels, payloads = asyncio.run(run())
        assert set(channels) == wanted, (sorted(channels), output())
        assert set(payloads) == wanted, (sorted(wanted - set(payloads)), output(), sim.output()[-1000:])
        store = get_typestore(Stores.ROS2_JAZZY)
        for topic in RELAYED:
            name = node.resolve_topic_name(topic.rel)
            ch = channels[name]
            assert (ch["encoding"], ch["schemaName"], ch["schemaEncoding"]) == ("cdr", topic.type, "ros2msg")
            store.deserialize_cdr(payloads[name], topic.type)  # the bytes are the type's CDR
        tf = store.deserialize_cdr(payloads["/tf"], "tf2_msgs/msg/TFMessage")
        assert [t.child_frame_id for t in tf.transforms][:2] == ["base", "LF_HIP"] and len(tf.transforms) == 13
        static = store.deserialize_cdr(payloads["/tf_static"], "tf2_msgs/msg/TFMessage")  # latched: sent on subscribe
        assert "laser" in [t.child_frame_id for t in static.transforms]
        urdf = store.deserialize_cdr(payloads["/robot_description"], "std_msgs/msg/String").data
        assert urdf.startswith("<?xml") and "LF_HAA" in urdf
        got_markers = store.deserialize_cdr(payloads["/footstep_markers"], "visualization_msgs/msg/MarkerArray")
        assert [m.pose.position.x for m in got_markers.markers] == [1.0, 1.1]
    finally:
        node.destroy_node()
        context.try_shutdown()
        rc = stop_group(viz, grace_s=15.0)
        log.close()
    assert rc == 0, output()
