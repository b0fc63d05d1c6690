"""f2c foxglove: the graph's topics served live over Foxglove's WebSocket protocol (foxglove-sdk), read by a client
in the suite (aiohttp) as the Foxglove app reads them: the server advertises one channel per topic with the
topic's ros2msg schema (the bag's definition text), and a subscribed client receives each message's CDR bytes as a
stock publisher sent them, which a strict reader (rosbags) deserialises with that schema. Runs inside the private
network namespace of scripts/netns.sh like every rclpy test."""
import asyncio
import json
import socket
import struct
import time

import pytest

from .ros_helpers import (
    MessageCollector,
    node_output,
    require_private_netns,
    start_context,
    start_node,
    stop_node,
)

require_private_netns()

TOPICS = {"/fx/joints": "sensor_msgs/msg/JointState", "/fx/view": "f2c_msgs/msg/ViewState"}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def read_live(port: int, publish, want: int, timeout: float = 30.0):
    """Connect, wait for both topics' channels, subscribe to them, then call ``publish()`` until ``want`` messages
    per channel came back: (advertised channels by topic, [(subscription id, log time, payload bytes)])."""
    import aiohttp

    channels, frames, ops = {}, [], []
    deadline = time.monotonic() + timeout
    async with aiohttp.ClientSession() as http:
        for _ in range(100):                          # the server comes up a moment after the process
            try:
                ws = await http.ws_connect(f"ws://127.0.0.1:{port}", protocols=["foxglove.sdk.v1",
                                                                                "foxglove.websocket.v1"])
                break
            except aiohttp.ClientError:
                await asyncio.sleep(0.1)
        else:
            raise AssertionError(f"no Foxglove server on port {port}")
        async with ws:
            assert ws.protocol in ("foxglove.sdk.v1", "foxglove.websocket.v1"), ws.protocol
            subscribed = False
            while time.monotonic() < deadline:
                if subscribed:
                    publish()
                try:
                    msg = await ws.receive(timeout=0.05)
                except asyncio.TimeoutError:
                    continue
                if msg.type == aiohttp.WSMsgType.TEXT:
                    doc = json.loads(msg.data)
                    ops.append((doc["op"], [(c["topic"], c["id"]) for c in doc.get("channels", [])],
                                doc.get("message")))
                    if doc["op"] == "advertise":
                        channels.update({c["topic"]: c for c in doc["channels"]})
                    retry = doc["op"] == "status" and "unknown channel" in doc.get("message", "").lower()
                    if retry:
                        # foxglove-sdk 0.30.3 advertises a channel a moment before it takes subscriptions to it
                        # (seen here: status "Unknown channel ID: 3" right after its advertise): subscribe again
                        await asyncio.sleep(0.2)
                    if (retry or not subscribed) and set(TOPICS) <= set(channels):
                        subs = [{"id": k, "channelId": channels[t]["id"]} for k, t in enumerate(TOPICS)]
                        if retry:
                            await ws.send_str(json.dumps({"op": "unsubscribe", "subscriptionIds": [0, 1]}))
                        await ws.send_str(json.dumps({"op": "subscribe", "subscriptions": subs}))
                        subscribed = True
                elif msg.type == aiohttp.WSMsgType.BINARY:
                    op = msg.data[0]
                    if op == 1:                       # Message Data: uint32 subscription, uint64 log time, payload
                        sub, log_time = struct.unpack_from("<IQ", msg.data, 1)
                        frames.append((sub, log_time, bytes(msg.data[13:])))
                        if all(sum(1 for s, _, _ in frames if s == k) >= want for k in range(len(TOPICS))):
                            return channels, frames
                else:
                    raise AssertionError(f"connection ended: {msg}")
    raise AssertionError(f"timed out: channels {sorted(channels)}, {len(frames)} messages, subscriptions "
                         f"{sorted({s for s, _, _ in frames})}, server ops {ops}")


def test_the_graph_s_topics_stream_to_a_foxglove_client_as_cdr_with_their_schemas(tmp_path):
    import rclpy
    from rosbags.typesys import Stores, get_typestore
    from sensor_msgs.msg import JointState

    from f2c_ros.bags.bag_writer import message_definition
    from f2c_ros.wire.ros_env import get_message_class

    ViewState = get_message_class("f2c_msgs/msg/ViewState")
    ctx = start_context()
    node = rclpy.create_node("fx_pub", context=ctx)
    pubs = {"/fx/joints": node.create_publisher(JointState, "/fx/joints", 10),
            "/fx/view": node.create_publisher(ViewState, "/fx/view", 10)}
    port = free_port()
    proc = start_node("f2c_ros.dashboard.foxglove_server", "--port", str(port), "--exclude", "/rosout",
                      "--discovery-period", "0.2", "--duration", "60")
    count = [0]

    def publish():
        k = count[0] = count[0] + 1
        js = JointState(name=["hip", "knee"], position=[0.1 * k, -0.2], velocity=[1.5, float(k)])
        js.header.stamp.sec, js.header.frame_id = k, "walker"
        vs = ViewState(names=["lidar", "angles"], data=[float(k), 0.5])
        vs.header.stamp.sec = k
        for topic, msg in (("/fx/joints", js), ("/fx/view", vs)):
            pubs[topic].publish(msg)

    # what a stock subscriber of each topic receives (raw CDR): the bytes the graph carries
    collector = MessageCollector(ctx, {"/fx/joints": JointState, "/fx/view": ViewState}, raw=True)
    try:
        with collector:
            try:
                channels, frames = asyncio.run(read_live(port, publish, want=5))
            except AssertionError as err:
                raise AssertionError(f"{err}\nserver output:\n{node_output(proc)[-3000:]}") from None
            collector.wait_quiet()
            wire = {t: [bytes(m) for m in ms] for t, ms in collector.messages.items()}
    finally:
        rc, out = stop_node(proc)
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    assert rc == 0, out[-3000:]
    typestore = get_typestore(Stores.ROS2_JAZZY)
    for k, (topic, msgtype) in enumerate(TOPICS.items()):
        ch = channels[topic]
        encoding, msgdef = message_definition(typestore, msgtype)
        assert (ch["encoding"], ch["schemaName"], ch["schemaEncoding"]) == ("cdr", msgtype, encoding)
        assert ch["schema"] == msgdef                 # the bag's definition text (f2c_msgs from the ament index)
        got = [payload for sub, _, payload in frames if sub == k]
        assert got and all(p in wire[topic] for p in got), topic        # byte for byte what the graph carried
        order = [wire[topic].index(p) for p in got]
        assert order == sorted(set(order)), topic                       # in order, none duplicated
        for p in got:                                                   # and a strict reader reads them
            msg = typestore.deserialize_cdr(p, msgtype)
            assert typestore.serialize_cdr(msg, msgtype) == p
    assert all(abs(t - time.time_ns()) < 120e9 for _, t, _ in frames)   # log times: receive times (ns)
    assert "served" in out and "/fx/joints:" in out and "/fx/view:" in out, out[-2000:]
    assert "serving /fx/view [f2c_msgs/msg/ViewState]" in out, out[-2000:]


def test_the_command_refuses_a_bad_port():
    r = start_node("f2c_ros.dashboard.foxglove_server", "--port", "70000")
    r.wait(timeout=30)
    assert r.returncode == 2 and "--port 70000: not a TCP port" in node_output(r)


@pytest.mark.parametrize("argv", [["--help"]])
def test_help_explains_how_to_connect(argv, capsys):
    from f2c_ros.dashboard.foxglove_server import main

    with pytest.raises(SystemExit) as e:
        main(argv)
    out = capsys.readouterr().out
    assert e.value.code == 0 and "ws://127.0.0.1:8765" in out and "ros2msg" in out
