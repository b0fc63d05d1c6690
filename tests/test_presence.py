"""One rule for presence (issue 11): the belief core and bag_dataset see the same views at every tick.

The same stream of (view, stamp, arrival) events, with late, duplicate, future, out-of-order and headerless
messages and episode starts, goes (a) through :class:`f2c_ros.belief_core.BeliefCore` driven as the belief
node drives it (a tick is fused when the next /clock preempts it) and (b) into a bag (log time = arrival)
read by :func:`f2c_ros.bags.bag_dataset.read_ticks`: masks, values and rejection counts must be equal.
No ROS graph (rclpy only serialises).
"""
from __future__ import annotations

import dataclasses
from collections import Counter

import numpy as np
import pytest
from rclpy.serialization import serialize_message

from f2c_ros.bags.bag_dataset import read_ticks
from f2c_ros.bags.bag_writer import BagWriter
from f2c_ros.belief_core import BeliefCore
from f2c_ros.presence import STAMP_REASONS, Presence
from f2c_ros.scenario import load_scenario
from f2c_ros.wire import adapters
from f2c_ros.wire.codecs import codec_for

_SC = load_scenario()
SC0 = dataclasses.replace(_SC, sensors={**_SC.sensors, "contacts": dataclasses.replace(
    _SC.sensor("contacts"), type=adapters.FLOAT32_MULTI_ARRAY)})
"""The scenario with its contacts as a headerless std_msgs/Float32MultiArray (the type a scenario may still give a
view; the Bipedal one sends an f2c_msgs/ViewState now): the stream keeps a view stamped on receipt."""
NAMES = SC0.view_names
MS = 1_000_000
TICKS = 12
START1 = 7          # episode 1 starts at this tick


def _t(tick: int) -> int:
    return SC0.stamp_ns(tick)


def event_stream() -> list[tuple]:
    """Events in arrival order: ("clock", t), ("reward", t), ("start", index, t), ("view", name, stamp or None,
    values). Views carry value = tick + tag / 4 (tag 1: a second copy, 2: a late or early one)."""
    ev: list[tuple] = []

    def view(name, tick, stamp=None, tag=0):
        size = SC0.sensor(name).view.size
        stamp = _t(tick) if stamp is None else stamp
        ev.append(("view", name, None if name == "contacts" else stamp, np.full(size, tick + tag / 4, np.float32)))

    dropped = {("lidar", 1), ("hull_velocity", 8), ("contacts", 6), ("lidar", START1)}
    for tick in range(TICKS):
        t = _t(tick)
        ev.append(("clock", t))
        ev.append(("reward", t))
        if tick in (0, START1):
            ev.append(("start", int(tick == START1), t))
        if tick == START1:
            view("contacts", 6, tag=2)                  # headerless, arrives after the next /clock: stamped t7
        for name in NAMES:
            if (name, tick) in dropped:
                continue
            if name == "angular_speeds" and tick == 9:
                view(name, 9, stamp=t + 4 * MS, tag=2)  # early, inside max_future_s: accepted, outside the window
                view(name, 9)                           # then the tick's own: out_of_order
                continue
            view(name, tick)
            if name == "angles" and tick == 4:
                view(name, 4, tag=1)                    # the same stamp again: duplicate (the first one counts)
        if tick == 5:
            view("hull_velocity", 8, tag=2)             # 3 ticks ahead: future
        if tick == 6:
            view("lidar", 1, tag=2)                     # tick 1's lidar, 5 ticks late: late
    return ev


def through_the_core(sc, events):
    """Drive BeliefCore as BeliefNode does (``_on_clock`` / ``_on_episode`` / view callbacks); a tick is fused when
    the next /clock preempts it, the last one at the end. -> (ticks, masks, values handed to the filter, core)."""
    steps = []

    class RecordingFilter:
        view_names, latent_dim, action_dim = NAMES, 1, sc.sim.action_dim

        def reset(self):
            pass

        def step_views(self, prev_action, views, mask):
            steps.append({n: (None if x is None else np.array(x)) for n, x in views.items()})
            return np.zeros(1, np.float32), np.zeros(1, np.float32)

    core = BeliefCore(sc.views, RecordingFilter(), sc.belief.window_s, sc.belief.max_future_s)
    now = pending = None
    ticks, masks = [], []

    def fuse(t):
        ticks.append(t)
        masks.append(core.tick(t)[2])

    for receive, ev in enumerate(events):
        if ev[0] == "clock":
            now = ev[1]
            if pending is not None and now > pending:
                fuse(pending)
                pending = None
            if core.last_tick_ns is None or now > core.last_tick_ns:
                pending = now
        elif ev[0] == "start":
            if core.last_tick_ns is not None and core.last_tick_ns >= ev[2]:
                core.start_after_fused(ev[2])
            else:
                core.reset(start_ns=ev[2])
        elif ev[0] == "view":
            core.on_view(ev[1], ev[3], ev[2], receive_ns=receive, now_sim_ns=now)
    if pending is not None:
        fuse(pending)
    return np.array(ticks), np.array(masks), steps, core


def write_bag(path, sc, events):
    """The stream as a recorder logs it: one message per event, log time = arrival order."""
    tp = sc.topics
    w = BagWriter(path).open()
    types = {tp.clock: "rosgraph_msgs/msg/Clock", tp.reward: "geometry_msgs/msg/Vector3Stamped",
             tp.episode: adapters.EPISODE_EVENT, tp.action: "sensor_msgs/msg/JointState"}
    for name in NAMES:
        types[sc.sensor(name).topic] = sc.sensor(name).type
    for topic, typ in types.items():
        w.add_topic(topic, typ)
    log = 10**9
    for ev in events:
        log += 1000
        if ev[0] == "clock":
            w.write(tp.clock, log, serialize_message(adapters.clock_to_msg(ev[1])))
        elif ev[0] == "reward":
            w.write(tp.reward, log, serialize_message(adapters.reward_to_msg(0.0, 0.0, False, ev[1])))
        elif ev[0] == "start":
            w.write(tp.episode, log, serialize_message(adapters.episode_to_msg(
                adapters.EpisodeEvent("start", ev[1], ev[2]))))
        else:
            spec = sc.sensor(ev[1])
            w.write(spec.topic, log, serialize_message(codec_for(spec).to_msg(ev[3], 0 if ev[2] is None else ev[2])))
    w.close()


@pytest.mark.parametrize("window_s", [0.015, 0.045])     # below one tick (the scenario's) and over two ticks
def test_the_belief_core_and_bag_dataset_see_the_same_views(tmp_path, window_s):
    sc = dataclasses.replace(SC0, belief=dataclasses.replace(SC0.belief, window_s=window_s))
    events = event_stream()
    ticks, masks, steps, core = through_the_core(sc, events)
    write_bag(tmp_path / "b", sc, events)
    stats = Counter()
    tt = read_ticks(tmp_path / "b", sc, stats)

    np.testing.assert_array_equal(tt.ticks, ticks)
    np.testing.assert_array_equal(tt.masks, masks)
    for i, step in enumerate(steps):
        for k, name in enumerate(NAMES):
            if masks[i, k]:
                np.testing.assert_array_equal(tt.values[name][i], step[name], err_msg=f"{name} at tick {i}")
            else:
                assert step[name] is None and not tt.values[name][i].any()
    rejected = Counter({f"{n}/{r}": c for n, h in core.health.items() for r, c in h.rejected.items()})
    assert stats == rejected
    # the stream exercises every stamp check that can happen with a clock, and what they mean for the masks
    li, hv, av, ang, co = (NAMES.index(n) for n in ("lidar", "hull_velocity", "angular_speeds", "angles", "contacts"))
    assert {"angles/duplicate", "contacts/duplicate", "hull_velocity/future", "lidar/late",
            "angular_speeds/out_of_order"} <= set(stats), stats
    assert masks[8, hv] == (window_s > 0.02)           # its own message came early (future): rejected,
    assert (tt.values["hull_velocity"][8] == 7 * masks[8, hv]).all()   # tick 7's is inside a wide window
    assert not masks[9, av]                            # its buffered message is 4 ms ahead of the tick
    assert (tt.values["angles"][4] == 4).all()         # the first of the duplicates
    assert masks[START1, co] and (tt.values["contacts"][START1] == 6.5).all()   # stamped at arrival (tick 7)
    assert not masks[1, li] if window_s < 0.02 else masks[1, li]   # tick 1's own lidar came too late for it
    assert not masks[START1, li]                       # the start of episode 1 dropped tick 6's lidar
    assert masks.sum() == masks.size - (5 if window_s < 0.02 else 2)


def test_a_recorder_that_logged_the_clock_late_changes_nothing(tmp_path):
    """At start-up the recorder may match the clock topic after the sensor topics: the first ticks' /clock,
    reward and episode messages are logged after their views. The views are still taken at their ticks (a
    stamped view shows the sim was past the earlier ticks); only the headerless contacts cannot be stamped."""
    events = event_stream()
    burst = 3
    first = next(i for i, ev in enumerate(events) if ev == ("clock", _t(burst)))
    late = [ev for ev in events[:first] if ev[0] != "view"]
    logged = [ev for ev in events[:first] if ev[0] == "view"] + late + events[first:]
    ticks, masks, steps, _ = through_the_core(SC0, events)          # what the belief node received
    write_bag(tmp_path / "b", SC0, logged)                          # what the recorder logged
    stats = Counter()
    tt = read_ticks(tmp_path / "b", SC0, stats)
    co = NAMES.index("contacts")
    np.testing.assert_array_equal(tt.ticks, ticks)
    np.testing.assert_array_equal(np.delete(tt.masks, co, 1), np.delete(masks, co, 1))
    np.testing.assert_array_equal(tt.masks[burst:, co], masks[burst:, co])
    assert not tt.masks[:burst, co].any() and stats["contacts/no_clock"] == burst


def test_presence_rule_in_order():
    p = Presence(2, 0.015, 0.005)
    assert STAMP_REASONS == ("no_clock", "bad_stamp", "future", "duplicate", "late", "out_of_order")
    assert p.offer(0, None, None) == ("no_clock", None)
    assert p.offer(0, -1, None) == ("bad_stamp", None)
    assert p.offer(0, 100 * MS, None) == (None, 100 * MS)      # no future check without a clock
    assert p.offer(0, 126 * MS, 120 * MS) == ("future", None)
    assert p.offer(0, 100 * MS, 120 * MS) == ("duplicate", None)
    assert p.offer(0, 90 * MS, 120 * MS) == ("out_of_order", None)
    assert p.offer(1, None, 120 * MS) == (None, 120 * MS)      # headerless: the sim time at arrival
    assert p.tick(120 * MS).tolist() == [False, True]           # (105, 120]: 100 is outside
    assert p.offer(0, 105 * MS, 120 * MS) == ("late", None)     # <= 120 - 15: late, before out_of_order
    assert p.offer(0, 106 * MS, 120 * MS) == (None, 106 * MS)
    assert p.mask(120 * MS).tolist() == [True, True] and p.mask(121 * MS).tolist() == [False, True]
    assert p.start_episode(121 * MS) == [0, 1] and p.stamps == [None, None]
    assert p.offer(0, 106 * MS, 125 * MS) == ("duplicate", None)   # the last accepted stamps are kept
    p.time_jump()
    assert p.offer(0, 0, 0) == (None, 0) and p.last_tick_ns is None
    with pytest.raises(ValueError, match="window_s"):
        Presence(1, 0.0, 0.0)
