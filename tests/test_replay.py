"""Replay that tests missing views (issue 11): ``f2c play BAG --sensors-only --exclude VIEW``.

Without a graph: what --sensors-only replays, view names in --exclude, the excluded view's skip announcements
left out, and the clock rules (never two clocks on /clock: exit status 2 with one line). With a graph (inside
scripts/netns.sh): a lockstep-recorded bag replayed with lidar excluded through a fresh belief node gives, tick
by tick, the belief f2c_core computes offline from the same bag with lidar masked.
"""
from __future__ import annotations

import re

import numpy as np
import pytest
from rclpy.serialization import serialize_message

from f2c_ros.bags.player import BagMessage, PlayError, header_frame_id, main, plan_replay
from f2c_ros.scenario import load_scenario
from f2c_ros.wire import adapters

from .ros_helpers import (
    ROOT,
    MessageCollector,
    require_private_netns,
    start_context,
    start_node,
    stop_node,
    wait_for_output,
    wait_until,
)
from .test_graph_e2e import launch, models  # noqa: F401  (models: the fixture; launch: f2c launch --record)

SC = load_scenario()
TP = SC.topics
SENSORS = {s.topic for s in SC.sensors.values()}
RECORDED = {**dict.fromkeys(SENSORS, 70), TP.clock: 70, TP.observation: 70, TP.reward: 70, TP.episode: 2,
            TP.action: 70, TP.belief: 70, TP.diagnostics: 3, TP.skipped: 9, "/rosout": 5}


# ---------------------------------------------------------------------------------------------- no graph
def test_sensors_only_replays_the_fusions_inputs_and_the_recorded_clock():
    plan = plan_replay(RECORDED, sensors_only=True, exclude=["lidar"], scenario=SC)
    replayed = set(RECORDED) - plan.exclude
    assert replayed == SENSORS - {"/f2c/sensors/lidar"} | {TP.clock, TP.skipped, TP.episode, TP.action}
    assert plan.left_out["/f2c/sensors/lidar"] == "--exclude"
    assert {t for t, why in plan.left_out.items() if why == "--sensors-only"} == {
        TP.belief, TP.diagnostics, TP.observation, TP.reward, "/rosout"}
    assert plan.excluded_views == {"lidar"} and plan.clock == "recorded"
    # the same by topic; a dead sensor announces nothing: its skips are left out, the others' kept
    plan = plan_replay(RECORDED, sensors_only=True, exclude=["/f2c/sensors/lidar"], scenario=SC)
    assert plan.excluded_views == {"lidar"}

    def skip(view):
        return BagMessage(TP.skipped, 1, bytes(serialize_message(adapters.skip_to_msg(view, 20_000_000))))

    assert header_frame_id(skip("lidar").data) == "lidar"
    assert plan.drops(skip("lidar")) and not plan.drops(skip("angles"))
    assert not plan_replay(RECORDED, scenario=SC).drops(skip("lidar"))
    # without --sensors-only everything is replayed, the recorded /clock too
    assert plan_replay(RECORDED, scenario=SC).exclude == set()


@pytest.mark.parametrize("kw, match", [
    (dict(clock_hz=40.0), "two clocks"),                                         # README's old line (a)
    (dict(clock_hz=40.0, exclude=["/clock"]), "every view would be late"),       # (c)
    (dict(clock_hz=40.0, sensors_only=True), "two clocks"),
    (dict(sensors_only=True, exclude=["/clock"]), "no clock"),
    (dict(exclude=["nosuch"]), "nor a view"),
])
def test_two_clocks_are_refused(kw, match):
    with pytest.raises(PlayError, match=match):
        plan_replay(RECORDED, scenario=SC, **kw)


def test_sensors_only_needs_a_recorded_clock():
    no_clock = {t: n for t, n in RECORDED.items() if t != TP.clock}
    with pytest.raises(PlayError, match="has none"):
        plan_replay(no_clock, sensors_only=True, scenario=SC)
    assert plan_replay(no_clock, clock_hz=40.0, scenario=SC).clock == "generated"   # a bag without /clock


def test_a_bag_recorded_before_f2c_msgs_is_flagged(tmp_path):
    """A bag in the encodings before the f2c_msgs types (tests/test_bag_dataset.py's legacy bag): its episode events
    (std_msgs/Header) and contacts (Float32MultiArray) would not reach a fresh node, which takes
    f2c_msgs/EpisodeEvent and ViewState; the player says so (its belief, JointState then, is not replayed with
    --sensors-only, so not flagged)."""
    from f2c_ros.bags.player import Player

    from .test_bag_dataset import write_bag

    write_bag(tmp_path / "legacy", legacy=True)
    player = Player(tmp_path / "legacy", sensors_only=True, scenario=SC)
    try:
        assert player.type_mismatches == {
            TP.episode: ("std_msgs/msg/Header", adapters.EPISODE_EVENT),
            SC.sensor("contacts").topic: ("std_msgs/msg/Float32MultiArray", adapters.VIEW_STATE)}
        assert f"{TP.episode}: recorded as std_msgs/msg/Header, the scenario's nodes take " \
               f"{adapters.EPISODE_EVENT}" in player.summary()
    finally:
        player.finish()


def test_the_sample_bag_is_in_todays_format():
    """bags/sample_bipedal carries today's types (f2c_msgs Belief, EpisodeEvent, ViewState) with their definitions:
    every message reads strictly with rosbags (the bag's own schemas) and the mcap ROS 2 decoder, every message on
    the service's topics is what a stock publisher sends, and the player replays it to today's nodes as recorded."""
    from f2c_ros.bags.player import Player

    from .wire_helpers import assert_messages_canonical, read_bag_strictly

    bag = ROOT / "bags" / "sample_bipedal"
    got = read_bag_strictly(bag)
    types = {topic: msgs[0].msgtype for topic, msgs in got.items()}
    assert types[TP.belief] == adapters.BELIEF and types[TP.episode] == adapters.EPISODE_EVENT
    assert types[SC.sensor("contacts").topic] == adapters.VIEW_STATE
    assert len(got[TP.belief]) == len(got[TP.clock]) == 401 and len(got[TP.episode]) == 2
    service = [m for topic, msgs in got.items() if topic.startswith("/f2c/") or topic == TP.clock for m in msgs]
    assert assert_messages_canonical(service) == len(service)
    player = Player(bag, sensors_only=True, scenario=SC)
    try:
        assert player.type_mismatches == {}
    finally:
        player.finish()


def test_the_cli_refuses_a_second_clock_with_one_line(capsys):
    bag = ROOT / "bags" / "sample_bipedal"
    with pytest.raises(SystemExit) as e:
        main([str(bag), "--exclude", "/f2c/sensors/lidar", "--clock", "--rate", "2"])
    err = capsys.readouterr().err
    assert e.value.code == 2 and err.count("\n") == 1 and err.startswith("f2c-play: error:") and "two clocks" in err


# ---------------------------------------------------------------------------------------------- the graph
def test_replay_without_a_view_gives_the_offline_belief_with_it_masked(models, tmp_path):  # noqa: F811
    import rclpy

    from f2c_core.checkpoint import load_model
    from f2c_msgs.msg import Belief
    from f2c_ros.bags.bag_dataset import read_ticks
    from f2c_ros.belief_core import make_belief_filter

    launch(models, tmp_path)                           # lockstep, no pattern: every view at every tick
    bag = tmp_path / "bag"
    tt = read_ticks(bag)
    names = SC.view_names
    li = names.index("lidar")
    assert len(tt.episodes) == 1 and tt.masks.all()

    # offline: the model's filter over the bag's views with lidar masked, a_{t-1} = the recorded actions
    model, _ = load_model(models / "f2c.pt", expected_views=SC.views)

    def offline(masks):
        filt = make_belief_filter(model)
        filt.reset()
        prev, out = np.zeros(SC.sim.action_dim, np.float32), {}
        for i, tick in enumerate(tt.ticks.tolist()):
            views = {n: (tt.values[n][i] if masks[i, k] else None) for k, n in enumerate(names)}
            mean, _ = filt.step_views(prev, views, masks[i])
            out[tick] = np.array(mean, np.float64)
            prev = np.clip(tt.actions[i], -1.0, 1.0)
        return out

    masks = tt.masks.copy()
    masks[:, li] = False
    want, with_lidar = offline(masks), offline(tt.masks)

    # replay: a fresh belief node, the player with --sensors-only --exclude lidar, the beliefs collected
    require_private_netns()
    ctx = start_context()
    belief = start_node("f2c_ros.nodes.belief_node", "--ros-args", "-p", f"model:={models / 'f2c.pt'}",
                        log=tmp_path / "belief.log")
    try:
        wait_for_output(belief, "belief over", timeout=60)
        with MessageCollector(ctx, {TP.belief: Belief}) as col:
            assert wait_until(lambda: col.subscriptions[0].get_publisher_count() > 0, 20)
            play = start_node("f2c_ros.bags.player", str(bag), "--sensors-only", "--exclude", "lidar", "--rate", "0.5",
                              "--wait-for-subscribers", "20", log=tmp_path / "play.log")
            try:
                rc = play.wait(timeout=120)
            finally:
                stop_node(play)
            col.wait_for({TP.belief: len(tt.ticks)}, timeout=10)
            col.wait_quiet(0.5, timeout=10)
            beliefs = [adapters.belief_from_msg(m, views=SC.view_names) for m in col.messages[TP.belief]]
            got = [(b.stamp_ns, b.mean.astype(np.float64)) for b in beliefs]
    finally:
        _, log = stop_node(belief)
        rclpy.shutdown(context=ctx)
    play_out = (tmp_path / "play.log").read_text()
    assert rc == 0, play_out

    # one belief per tick of the bag (no second clock, no replayed belief), each the offline one
    stamps = [s for s, _ in got]
    assert stamps == tt.ticks.tolist(), (len(stamps), len(tt.ticks), log[-3000:])
    # the fresh node's own account: lidar never fused, every other view at every tick, one episode
    assert all(b.fused.tolist() == [v != "lidar" for v in names] for b in beliefs)
    assert {b.episode for b in beliefs} == {0} and [b.tick for b in beliefs] == list(range(len(beliefs)))
    for stamp, mean in got:
        np.testing.assert_allclose(mean, want[stamp], rtol=0, atol=1e-5, err_msg=f"belief at {stamp}\n{log[-2000:]}")
    assert max(np.abs(mean - with_lidar[s]).max() for s, mean in got) > 1e-3   # masking lidar does matter
    # the belief node's own count: lidar missing at every tick, the other views at none
    n = len(tt.ticks)
    assert re.search(rf"f2c-belief: {n} ticks", log), log[-3000:]
    missing = dict(re.findall(r"(\w+): received \d+, accepted \d+, missing ticks (\d+)", log))
    assert {k: int(v) for k, v in missing.items()} == {v: (n if v == "lidar" else 0) for v in names}, log[-3000:]
    # the player's summary says what it left out, and which clock it played
    assert "excluded: /f2c/sensors/lidar" in play_out and "left out (--sensors-only" in play_out, play_out
    assert "/f2c/belief" in play_out.split("left out (--sensors-only")[1].splitlines()[0]
    assert "clock: the recorded /clock" in play_out, play_out
