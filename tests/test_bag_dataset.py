"""Bags -> trajectories for offline pretraining, on a bag written directly (no ROS graph needed)."""
from collections import Counter
from dataclasses import replace

import numpy as np
import pytest
from rclpy.serialization import serialize_message

from f2c_ros.bags.bag_dataset import BagDatasetError, read_ticks, trajectories_from_bag
from f2c_ros.bags.bag_writer import BagWriter
from f2c_ros.scenario import load_scenario
from f2c_ros.wire import adapters
from f2c_ros.wire.codecs import codec_for

SC = load_scenario()
TICK = SC.stamp_ns(1)


def _legacy_episode(ev):
    """The episode event as bags recorded before f2c_msgs hold it: std_msgs/Header, frame_id start/end."""
    from std_msgs.msg import Header

    frame = f"start {ev.index}" if ev.kind == "start" else f"end {ev.index} {ev.episode_return!r}"
    return Header(stamp=adapters.ns_to_stamp(ev.stamp_ns), frame_id=frame)


def _joint_state_belief(mean, var, stamp):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header

    return JointState(header=Header(stamp=adapters.ns_to_stamp(stamp)), name=[f"s{i}" for i in range(len(mean))],
                      position=np.asarray(mean, np.float64).tolist(), effort=np.asarray(var, np.float64).tolist())


def write_bag(path, episodes=((0, 6), (1, 5)), drop=None, malformed=None, legacy=False):
    """Each episode (index, n_ticks); views carry value = tick number; drop/malformed: {(view, tick)}. A belief per
    tick (variance = tick + 1). ``legacy``: the encodings of bags recorded before f2c_msgs (episodes as
    std_msgs/Header, the belief as JointState, the contacts as a headerless Float32MultiArray)."""
    drop, malformed = drop or set(), malformed or set()
    w = BagWriter(path).open()
    tp = SC.topics
    types = {tp.clock: "rosgraph_msgs/msg/Clock", tp.reward: "geometry_msgs/msg/Vector3Stamped",
             tp.episode: "std_msgs/msg/Header" if legacy else adapters.EPISODE_EVENT,
             tp.action: "sensor_msgs/msg/JointState",
             tp.belief: adapters.JOINT_STATE if legacy else adapters.BELIEF}
    specs = {v.name: SC.sensor(v.name) for v in SC.views}
    if legacy:
        specs["contacts"] = replace(specs["contacts"], type=adapters.FLOAT32_MULTI_ARRAY)
    for v in SC.views:
        types[specs[v.name].topic] = specs[v.name].type
    for topic, t in types.items():
        w.add_topic(topic, t)
    episode_msg = _legacy_episode if legacy else adapters.episode_to_msg
    tick, log = 0, 10**9
    truth = []
    for ep, n in episodes:
        ret = 0.0
        for i in range(n):
            stamp = SC.stamp_ns(tick)
            log += 1000
            w.write(tp.clock, log, serialize_message(adapters.clock_to_msg(stamp)))
            if i == 0:
                w.write(tp.episode, log, serialize_message(episode_msg(adapters.EpisodeEvent("start", ep, stamp))))
            for v in SC.views:
                if (v.name, tick) in drop:
                    continue
                spec = specs[v.name]
                vals = np.full(v.size, float(tick), np.float32)
                msg = codec_for(spec).to_msg(vals, stamp)
                if (v.name, tick) in malformed:
                    msg.ranges = [float("nan")] * v.size
                log += 10
                w.write(spec.topic, log, serialize_message(msg))
            r = 0.5 * tick
            ret += r if i else 0.0
            w.write(tp.reward, log, serialize_message(adapters.reward_to_msg(r if i else 0.0, ret, i == n - 1, stamp)))
            if i == n - 1:
                w.write(tp.episode, log, serialize_message(episode_msg(
                    adapters.EpisodeEvent("end", ep, stamp, ret, n - 1))))
            else:
                truth.append(tick)
            mean, var = np.zeros(3, np.float32), np.full(3, tick + 1.0)
            belief = (_joint_state_belief(mean, var, stamp) if legacy else
                      adapters.belief_to_msg(mean, var, stamp, tick=tick, episode=ep, views=SC.view_names,
                                             fused=[True] * 5, frame_id=SC.name))
            w.write(tp.belief, log + 3, serialize_message(belief))
            w.write(tp.action, log + 5, serialize_message(adapters.action_to_msg(np.full(4, tick / 100, np.float32),
                                                                                   stamp)))
            tick += 1
    w.close()
    return truth


def test_bag_rows_masks_actions_and_rewards(tmp_path):
    truth = write_bag(tmp_path / "b", drop={("lidar", 2), ("contacts", 3)}, malformed={("lidar", 4)})
    stats = Counter()
    traj = trajectories_from_bag(tmp_path / "b", SC, stats)
    assert [b - a for a, b in traj.episodes()] == [5, 4]          # terminal ticks are not rows
    assert len(traj) == len(truth)
    names = [v.name for v in SC.views]
    li, ci = names.index("lidar"), names.index("contacts")
    rows = {t: i for i, t in enumerate(truth)}
    assert not traj.masks[rows[2], li] and not traj.masks[rows[3], ci] and not traj.masks[rows[4], li]
    assert traj.masks.sum() == len(truth) * 5 - 3
    assert stats["lidar/non_finite"] == 1
    for t, i in rows.items():                                       # value = tick: aligned to the right tick
        for v in SC.views:
            if traj.masks[i, names.index(v.name)]:
                assert np.all(traj.obs[v.name][i] == t), (v.name, t)
        assert np.allclose(traj.actions[i], t / 100)                # a_t answers tick t
        assert np.isclose(traj.rewards[i], 0.5 * (t + 1))           # r_t arrives with tick t+1
    assert traj.dones[[b - 1 for _, b in traj.episodes()]].all()


def test_bags_recorded_before_f2c_msgs_read_the_same(tmp_path):
    """A bag of the old encodings (episodes as std_msgs/Header, the belief as JointState, the contacts as a
    headerless Float32MultiArray, stamped at the last /clock) gives the same trajectories, ticks and beliefs."""
    kw = dict(drop={("lidar", 2), ("contacts", 3)}, malformed={("lidar", 4)})
    write_bag(tmp_path / "new", **kw)
    write_bag(tmp_path / "old", legacy=True, **kw)
    (new_stats, old_stats) = Counter(), Counter()
    new, old = trajectories_from_bag(tmp_path / "new", SC, new_stats), trajectories_from_bag(tmp_path / "old", SC,
                                                                                            old_stats)
    assert new_stats == old_stats and len(new) == len(old) > 0
    np.testing.assert_array_equal(new.masks, old.masks)
    for name in SC.view_names:
        np.testing.assert_array_equal(new.obs[name], old.obs[name])
    np.testing.assert_array_equal(new.actions, old.actions)
    np.testing.assert_array_equal(new.rewards, old.rewards)
    a, b = read_ticks(tmp_path / "new", SC), read_ticks(tmp_path / "old", SC)
    assert a.episodes == b.episodes == [(0, 0, SC.stamp_ns(5)), (1, SC.stamp_ns(6), SC.stamp_ns(10))]
    np.testing.assert_array_equal(a.belief_stamps, b.belief_stamps)
    np.testing.assert_array_equal(a.belief_var, np.arange(1, 12, dtype=np.float64))
    np.testing.assert_array_equal(a.belief_var, b.belief_var)


def test_bag_trains_with_the_f2c_command(tmp_path):
    write_bag(tmp_path / "b", episodes=((0, 14), (1, 12), (2, 13)))
    from f2c_ros.cli import main
    assert main(["train", "--data", str(tmp_path / "b"), "--out", str(tmp_path / "run"), "--preset", "smoke",
                 "--no-progress", "--set", "seq_len=4"]) == 0
    assert (tmp_path / "run" / "best.pt").exists()


def test_bag_errors_are_clear(tmp_path):
    with pytest.raises(BagDatasetError, match="not a rosbag2"):
        trajectories_from_bag(tmp_path, SC)
    w = BagWriter(tmp_path / "empty").open()
    w.add_topic(SC.topics.clock, "rosgraph_msgs/msg/Clock")
    w.close()
    with pytest.raises(BagDatasetError, match="reward topic"):
        trajectories_from_bag(tmp_path / "empty", SC)
