"""``python -m tests.wire_publisher N``: publishes, from a process of its own, what the service's template paths
send and, for each such message, what a stock rclpy publisher sends for the same message object.

Each kind (every sensor view, the belief (``f2c_msgs/Belief``), the action) gets two topics,
``/wire/<kind>/service`` and ``/wire/<kind>/stock``. The views go through the sensor node itself
(:class:`f2c_ros.nodes.sensor.SensorNode`, its ``_send``: CDR bytes from its view codec's template);
the belief and the action through the codecs the belief and policy nodes publish with
(:class:`~f2c_ros.wire.contract.BeliefCodec`, :class:`~f2c_ros.wire.contract.ActionCodec`: ``publisher.publish(
codec.encode(...))``, CDR bytes from their templates). The
stock message is the service's bytes deserialised, published as a message object. Everything is reliable, so
the test (another process: the bytes cross a real transport) receives each message once, in order.
Used by tests/test_cdr_template.py.
"""
from __future__ import annotations

import functools
import sys
import time

import numpy as np

NS = 1_000_000_000
BELIEF_DIM = 24


def kinds() -> list[str]:
    from f2c_ros.scenario import load_scenario

    return [*load_scenario().sensors, "belief", "action"]


def belief_views() -> list[str]:
    from f2c_ros.scenario import load_scenario

    return load_scenario().view_names


def belief_fields(x: np.ndarray, stamp: int) -> tuple[int, int, np.ndarray, np.ndarray, np.ndarray]:
    """(tick, episode, mean, variance, fused) of the belief whose values are ``x`` (mean then variance), stamped
    ``stamp``: the tick counter, episode and fused flags drawn from the stamp (what ``encode_fields`` takes)."""
    rng = np.random.default_rng(stamp)
    fused = rng.random(len(belief_views())) < 0.5
    return (int(rng.integers(0, 2**63)), int(rng.integers(0, 2**32)), x[:BELIEF_DIM].astype(np.float32),
            x[BELIEF_DIM:], fused)


def belief_message(x: np.ndarray, stamp: int, frame_id: str = "bipedal") -> object:
    """The belief message the service means for ``x`` at ``stamp`` (:func:`belief_fields`)."""
    from f2c_ros.wire import adapters

    tick, episode, mean, var, fused = belief_fields(x, stamp)
    return adapters.belief_to_msg(mean, var, stamp, tick=tick, episode=episode, views=belief_views(), fused=fused,
                                  frame_id=frame_id)


def wire_values(kind: str, k: int) -> tuple[np.ndarray, int]:
    """The values (float32; the belief: mean float32 then variance float64) and stamp of message ``k``."""
    rng = np.random.default_rng([k, len(kind)])
    stamp = int(rng.integers(0, 2**31 - 1)) * NS + int(rng.integers(0, NS))
    if kind == "belief":
        mean = rng.normal(0, 2, BELIEF_DIM).astype(np.float32).astype(np.float64)
        var = np.exp(rng.uniform(-8, 4, BELIEF_DIM).astype(np.float32).astype(np.float64))
        return np.concatenate([mean, var]), stamp
    if kind == "action":
        return rng.uniform(-1, 1, 4).astype(np.float32), stamp
    from f2c_ros.scenario import load_scenario

    spec = load_scenario().sensor(kind)
    x = rng.normal(0, 3, spec.view.size).astype(np.float32)
    if spec.view.kind == "binary":
        x = (x > 0).astype(np.float32)
    return x, stamp


def stock_message(kind: str, x: np.ndarray, stamp: int) -> object:
    """The message object the service means (what it publishes with its template path off)."""
    from f2c_ros.scenario import load_scenario
    from f2c_ros.wire import adapters
    from f2c_ros.wire.codecs import codec_for

    if kind == "belief":
        return belief_message(x, stamp)
    if kind == "action":
        return adapters.action_to_msg(x, stamp)
    return codec_for(load_scenario().sensor(kind)).to_msg(x, stamp)


def _publish_encoded(pub: object, codec: object, x: np.ndarray, stamp: int) -> None:
    pub.publish(codec.encode(x, stamp))      # what PolicyNode._on_belief does


def _publish_belief(pub: object, codec: object, x: np.ndarray, stamp: int) -> None:
    tick, episode, mean, var, fused = belief_fields(x, stamp)
    pub.publish(codec.encode(mean, var, stamp, tick=tick, episode=episode, fused=fused))     # BeliefNode.fuse


def _sensor_send(sensor: object, reading: type, x: np.ndarray, stamp: int) -> None:
    sensor._send([reading(x, stamp)])


def main(argv: list[str]) -> int:
    import rclpy
    from rclpy.duration import Duration
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from f2c_msgs.msg import Belief
    from f2c_ros.nodes.sensor import Reading, SensorNode
    from f2c_ros.scenario import load_scenario
    from f2c_ros.wire.codecs import codec_for
    from f2c_ros.wire.contract import ActionCodec, BeliefCodec
    from f2c_ros.wire.ros_env import ensure_ros_env

    n = int(argv[0]) if argv else 5
    ensure_ros_env()
    rclpy.init()
    scen = load_scenario()
    reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    node = Node("wire_publisher")
    service, stock, send, classes = {}, {}, {}, {}
    for view, spec in scen.sensors.items():
        sensor = SensorNode(node_name=f"wire_sensor_{view}", view=view)
        assert sensor.codec.encodes_raw, f"{view}: the sensor node has no template"
        classes[view] = codec_for(spec).message_class
        service[view] = node.create_publisher(classes[view], f"/wire/{view}/service", reliable)
        sensor.destroy_publisher(sensor.pub)
        sensor.pub = service[view]           # what the node sends (SensorNode._send) goes out on /wire/<view>/service
        send[view] = functools.partial(_sensor_send, sensor, Reading)
    belief_codec, action_codec = BeliefCodec(BELIEF_DIM, scen.view_names, scen.name), ActionCodec()
    assert belief_codec.encodes_raw and action_codec.encodes_raw
    for kind, cls, codec, publish in (("belief", Belief, belief_codec, _publish_belief),       # as BeliefNode.fuse,
                                      ("action", JointState, action_codec, _publish_encoded)):  # PolicyNode._on_belief
        classes[kind] = cls
        service[kind] = node.create_publisher(cls, f"/wire/{kind}/service", reliable)
        send[kind] = functools.partial(publish, service[kind], codec)
    for kind, cls in classes.items():
        stock[kind] = node.create_publisher(cls, f"/wire/{kind}/stock", reliable)

    pubs = [*service.values(), *stock.values()]
    deadline = time.monotonic() + 30
    while any(p.get_subscription_count() < 1 for p in pubs):
        if time.monotonic() > deadline:
            print("no subscriber", file=sys.stderr, flush=True)
            return 2
        time.sleep(0.05)
    for k in range(n):
        for kind in classes:
            x, t = wire_values(kind, k)
            send[kind](x, t)
            stock[kind].publish(stock_message(kind, x, t))
        time.sleep(0.01)
    ok = all(p.wait_for_all_acked(Duration(seconds=10)) for p in pubs)
    print(f"published {n} per kind: {list(classes)}; acked {ok}", flush=True)
    rclpy.shutdown()
    return 0 if ok else 3


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
