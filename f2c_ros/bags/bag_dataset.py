"""Recorded bags -> :class:`f2c_core.dataset.Trajectories`: the datasets of offline pretraining.

A bag of a scenario run (``f2c launch ... --record BAG``) holds the sensor topics, the action, reward,
episode and ``/clock`` topics. Conversion follows the belief node's rules so that training sees what
acting sees:

* ticks are the stamps of the simulator's reward messages (one per tick); an episode runs from its
  START event to its END event (``f2c_msgs/EpisodeEvent``), and its rows are its ticks except the terminal one;
* which views are present at a tick is the belief node's rule, :class:`f2c_ros.presence.Presence`
  (the same code): the bag's ``/clock``, episode starts and sensor messages are replayed in log-time
  (arrival) order; a message is rejected as ``late``, ``duplicate``, ``future`` or ``out_of_order`` as
  the node rejects it, else it replaces its view's buffered message; a view is present at tick t iff
  its buffered stamp is in (t - window, t] (the scenario's ``belief.window_s``), and its values are
  that message's; an episode start drops the messages stamped before it;
* tick t is taken (its mask read) once the bag shows the simulator past it: at the first ``/clock``
  or reward message with a later sim time (in lockstep every message of tick t arrives before that;
  free-running, it is when the belief node's next ``/clock`` preempts a tick still waiting for a view),
  or a view message stamped s > t + ``max_future_s`` that is not from the future (the node accepts it
  only when its clock is >= s - max_future_s, so it had fused t already; this keeps a bag whose
  recorder logged the ``/clock`` late, as at start-up, in order), or at the end of the bag;
* headerless messages (a ``std_msgs/Float32MultiArray`` view) are stamped with the sim time of the last
  ``/clock`` logged before them, as the belief node stamps them on receipt;
* row t pairs o_t with a_t, the action stamped with tick t (the action that answered it), and r_t, the
  reward published at tick t+1; :class:`f2c_core.dataset.SequenceDataset` then feeds
  prev_action[t] = a_{t-1} to the prior, as at acting time; actions are read with the scenario's
  ``action.names`` and stored as the model sees them (the scenario's :class:`f2c_core.actions.ActionEncoding`: a
  continuous action's floats, a multi-discrete one's one-hots; a tick without a valid action gets zeros, counted
  in ``stats`` as ``ticks_without_action`` / ``invalid_actions``);
* views are stored as :mod:`f2c_core.dataset` stores them: float32, image views (``sensor_msgs/Image``, read by
  :mod:`f2c_ros.wire.codecs.image`) uint8 ``[C, H, W]``;
* messages the codecs reject (wrong length, NaN/Inf, ...) are counted and treated as missing; so
  are the ones the presence rule rejects (``stats``: ``<view>/<reason>``); a refused action leaves its tick
  without one (``action/<reason>``), a refused reward is no tick (``reward/<reason>``).

Every message is read by its codec (:mod:`f2c_ros.wire.codecs` for the views, :mod:`f2c_ros.wire.contract` for
the action, belief, episode, reward and clock), from the bag's raw bytes.

Messages are deserialised with rclpy's type support (no ROS graph or network is involved); the belief topic
(``f2c_msgs/Belief``) gives :attr:`TickTable.belief_stamps` / ``belief_var``.

Bags recorded before the ``f2c_msgs`` types read too (the recorded type of each topic decides): episode events as
``std_msgs/Header`` (frame_id ``start <n>`` / ``end <n> <return>``), the belief as ``sensor_msgs/JointState``
(``position`` = mean, ``effort`` = variance), and a view recorded in another supported type than the scenario
names now (the contacts as a headerless ``std_msgs/Float32MultiArray``) is read as that type.
"""
from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import ReaderError
from rosbags.typesys import Stores, get_typestore

from f2c_core.actions import InvalidAction
from f2c_core.dataset import Trajectories
from f2c_core.errors import UserError
from f2c_ros.presence import Presence, is_resent_start
from f2c_ros.scenario import DEFAULT_SCENARIO, Scenario, load_scenario
from f2c_ros.wire import codecs
from f2c_ros.wire.contract import ActionCodec, BeliefCodec, ClockCodec, EpisodeCodec, EpisodeEvent, RewardCodec
from f2c_ros.wire.fields import stamp_to_ns
from f2c_ros.wire.message_types import JOINT_STATE, AdapterError
from f2c_ros.wire.ros_env import get_message_class


class BagDatasetError(UserError, ValueError):
    """The bag cannot be turned into trajectories (not a bag, unreadable, missing topics, no complete episode)."""


def _read(bag: Path, topics: set[str]) -> tuple[dict[str, list[tuple[int, bytes, str]]], list[tuple[int, str, int]]]:
    """(topic -> [(log_ns, raw, msgtype)], [(log_ns, topic, index into that topic's list)] in log-time order)."""
    out: dict[str, list[tuple[int, bytes, str]]] = {t: [] for t in topics}
    order: list[tuple[int, str, int]] = []
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, log_ns, raw in reader.messages(connections=conns):
            order.append((log_ns, conn.topic, len(out[conn.topic])))
            out[conn.topic].append((log_ns, bytes(raw), conn.msgtype))
    order.sort(key=lambda e: e[0])   # stable: equal log times keep the bag's order
    return out, order


def _deserialize(raw: bytes, msgtype: str):
    from rclpy.serialization import deserialize_message

    return deserialize_message(raw, get_message_class(msgtype))


_LEGACY_EPISODE = "std_msgs/msg/Header"
_LEGACY_BELIEF = JOINT_STATE
_EPISODE, _BELIEF, _CLOCK, _REWARD = EpisodeCodec(), BeliefCodec(fast=False), ClockCodec(), RewardCodec()


def _episode(raw: bytes, msgtype: str) -> EpisodeEvent:
    """An episode event: ``f2c_msgs/EpisodeEvent`` (its codec), or the ``std_msgs/Header`` of bags recorded
    before it."""
    if msgtype != _LEGACY_EPISODE:
        return _EPISODE.decode(raw)[0]
    msg = _deserialize(raw, msgtype)
    parts = msg.frame_id.split()
    try:
        if len(parts) == 2 and parts[0] == "start":
            return EpisodeEvent("start", int(parts[1]), stamp_to_ns(msg.stamp))
        if len(parts) == 3 and parts[0] == "end" and math.isfinite(ret := float(parts[2])):
            return EpisodeEvent("end", int(parts[1]), stamp_to_ns(msg.stamp), ret)
    except ValueError:
        pass
    raise AdapterError("bad_frame_id", f"episode: frame_id {msg.frame_id!r} is neither 'start <n>' nor "
                       "'end <n> <return>'")


def _belief(raw: bytes, msgtype: str) -> tuple[np.ndarray, int]:
    """(variance, stamp) of a belief: ``f2c_msgs/Belief`` (its codec), or the JointState of bags recorded before
    it."""
    if msgtype != _LEGACY_BELIEF:
        b, stamp, _ = _BELIEF.decode(raw)
        return b.variance, stamp
    msg = _deserialize(raw, msgtype)
    return np.asarray(msg.effort, np.float64), stamp_to_ns(msg.header.stamp)


def _view_spec(spec: Any, msgtype: str) -> Any:
    """The sensor spec to read a view recorded as ``msgtype`` with: the scenario's, or (a bag recorded when the
    view travelled in another supported type) the same view in the recorded type, with its default field."""
    if msgtype == spec.type or msgtype not in codecs.SUPPORTED_TYPES:
        return spec
    try:
        other = replace(spec, type=msgtype, field=codecs.default_field(msgtype, spec.view))
        codecs.check_spec(other)
    except AdapterError:
        return spec
    return other


@dataclass
class TickTable:
    """Every simulator tick of a bag, in sim time: what the belief node could have fused at each tick."""

    scenario: Scenario
    ticks: np.ndarray                       # [T] tick stamps (ns), sorted
    masks: np.ndarray                       # [T, V] view present at the tick (f2c_ros.presence)
    values: dict[str, np.ndarray]           # view -> [T, *shape] (zeros where masked; float32, images uint8)
    actions: np.ndarray                     # [T, A] action stamped with the tick, as on the wire (zeros if none)
    has_action: np.ndarray                  # [T]
    rewards: np.ndarray                     # [T] reward published at the tick (for the previous step)
    returns: np.ndarray                     # [T] episode return so far
    episodes: list[tuple[int, int, int | None]]  # (index, start stamp, end stamp or None)
    belief_stamps: np.ndarray               # [N] stamps of belief messages
    belief_var: np.ndarray                  # [N] mean belief variance


def read_ticks(bag: str | Path, scenario: str | Path | Scenario | None = None,
               stats: Counter | None = None) -> TickTable:
    """Read a scenario bag into a :class:`TickTable` (see the module docstring for the rules)."""
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario or DEFAULT_SCENARIO)
    bag = Path(bag)
    if not (bag / "metadata.yaml").exists() and bag.suffix != ".mcap":
        raise BagDatasetError(f"{bag}: not a rosbag2 directory (no metadata.yaml)")
    stats = stats if stats is not None else Counter()
    tp = sc.topics
    sensor_topics = {v.name: sc.sensor(v.name).topic for v in sc.views}
    try:
        msgs, order = _read(bag, {tp.clock, tp.reward, tp.episode, tp.action, tp.belief, *sensor_topics.values()})
    except (AnyReaderError, ReaderError) as e:
        raise BagDatasetError(f"{bag}: unreadable bag ({e})") from e
    for name in ("reward", "episode"):
        if not msgs[getattr(tp, name)]:
            raise BagDatasetError(f"{bag}: no messages on the {name} topic {getattr(tp, name)!r}; "
                                  "record the whole scenario (f2c launch --record, or f2c record --all)")
    rewards: dict[int, tuple[float, float]] = {}
    reward_stamps: list[int | None] = []
    for _, raw, _t in msgs[tp.reward]:
        try:
            r, stamp, _ = _REWARD.decode(raw)
        except AdapterError as e:
            stats[f"reward/{e.reason}"] += 1
            reward_stamps.append(None)         # no tick
            continue
        reward_stamps.append(stamp)
        rewards[stamp] = (r.reward, r.episode_return)
    actions: dict[int, np.ndarray] = {}
    action_codec = ActionCodec.for_spec(sc.action)   # a multi-discrete action as sent: checked before any cast
    for _, raw, _t in msgs[tp.action]:
        try:
            a, stamp, _ = action_codec.decode(raw)
        except AdapterError as e:
            stats[f"action/{e.reason}"] += 1
            continue
        actions[stamp] = a
    events = [_episode(raw, t) for _, raw, t in msgs[tp.episode]]
    ends = {e.index: e.stamp_ns for e in events if e.kind == "end"}
    episodes = []
    for e in events:
        if e.kind == "start" and (not episodes or episodes[-1][:2] != (e.index, e.stamp_ns)):  # (a re-sent tick 0)
            episodes.append((e.index, e.stamp_ns, ends.get(e.index)))
    ticks = np.asarray(sorted(rewards), np.int64)
    masks, values = _replay_presence(sc, msgs, order, ticks, reward_stamps, events, stats)
    acts = np.zeros((len(ticks), sc.action.size), np.float32)
    has = np.zeros(len(ticks), bool)
    for i, t in enumerate(ticks):
        a = actions.get(int(t))
        if a is not None:
            acts[i], has[i] = a, True
    bel = []
    for _, raw, t in msgs[tp.belief]:
        var, stamp = _belief(raw, t)
        bel.append((stamp, float(np.mean(var))))
    bel.sort()
    return TickTable(sc, ticks, masks, values, acts, has, np.asarray([rewards[int(t)][0] for t in ticks]),
                     np.asarray([rewards[int(t)][1] for t in ticks]), episodes,
                     np.asarray([b[0] for b in bel], np.int64), np.asarray([b[1] for b in bel]))


def _replay_presence(sc: Scenario, msgs: dict[str, list[tuple[int, bytes, str]]], order: list[tuple[int, str, int]],
                     ticks: np.ndarray, reward_stamps: list[int | None], episode_events: list,
                     stats: Counter) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The belief node's presence at every tick of ``ticks`` (sorted): the bag's messages in arrival order
    through :class:`f2c_ros.presence.Presence` (module docstring) -> (masks [T, V], view -> values [T, *shape])."""
    tp = sc.topics
    views = list(sc.views)
    presence = Presence(len(views), sc.belief.window_s, sc.belief.max_future_s, sc.belief.history_s)
    view_of = {sc.sensor(v.name).topic: k for k, v in enumerate(views)}
    specs = [sc.sensor(v.name) for v in views]
    read_as: dict[tuple[int, str], Any] = {}   # (view, recorded type) -> the codec that reads it (_view_spec)
    masks = np.zeros((len(ticks), len(views)), bool)
    values = {v.name: np.zeros((len(ticks), *v.shape), np.uint8 if v.kind == "image" else np.float32)
              for v in views}
    buf: list[np.ndarray | None] = [None] * len(views)
    used = np.full((len(ticks), len(views)), -1, np.int64)   # stamp of the message each tick took per view
    tick_list = ticks.tolist()
    nxt = 0                          # index of the next tick to take
    now: int | None = None           # sim time: the latest /clock
    last_start: tuple[int, int] | None = None

    def take_ticks_before(sim_ns: int | None) -> None:
        """Take every tick not taken yet that the simulator is past (all of them for None: the bag's end)."""
        nonlocal nxt
        while nxt < len(tick_list) and (sim_ns is None or tick_list[nxt] < sim_ns):
            row = presence.tick(tick_list[nxt], masks[nxt])
            for k in np.flatnonzero(row):
                values[views[k].name][nxt] = buf[k]
                used[nxt, k] = presence.stamps[k]
            nxt += 1

    def refilter(k: int, vals: Any, stamp: int) -> None:
        """belief.history_s: a message for ticks already taken goes into each kept tick whose window holds it and
        that took no newer message of the view (BeliefCore re-filters them: the belief after it knew it)."""
        lo = presence.last_tick_ns - presence.history_ns - presence.window_ns
        j = nxt - 1
        while j >= 0 and tick_list[j] > lo:
            t = tick_list[j]
            if t - presence.window_ns < stamp <= t and used[j, k] < stamp:
                masks[j, k] = True
                values[views[k].name][j] = vals
                used[j, k] = stamp
                stats[f"{views[k].name}/refiltered"] += 1
            j -= 1

    for _log, topic, j in order:
        if topic == tp.clock:
            try:
                t = _CLOCK.decode(msgs[topic][j][1])[0]
            except AdapterError as e:
                stats[f"clock/{e.reason}"] += 1
                continue
            take_ticks_before(t)
            if now is not None and t < now:
                presence.time_jump()     # the belief node forgets the old time line (BeliefCore.time_jump)
            now = t
        elif topic == tp.reward:
            if reward_stamps[j] is not None:
                take_ticks_before(reward_stamps[j])
        elif topic == tp.episode:
            ev = episode_events[j]
            if ev.kind != "start":
                continue
            if is_resent_start((ev.stamp_ns, ev.index), last_start, now):
                continue                 # a copy of the start (the simulator re-sent tick 0), as the belief node
            last_start = (ev.stamp_ns, ev.index)
            if presence.last_tick_ns is None or presence.last_tick_ns < ev.stamp_ns:
                presence.start_episode(ev.stamp_ns)   # BeliefCore.reset(start_ns); a start after its tick
                                                     # was fused keeps the buffers (start_after_fused)
        elif topic in view_of:
            k = view_of[topic]
            raw, msgtype = msgs[topic][j][1:]
            if (codec := read_as.get((k, msgtype))) is None:
                codec = read_as[k, msgtype] = codecs.codec_for(_view_spec(specs[k], msgtype))
            try:
                vals, stamp, _ = codec.decode(raw)
            except AdapterError as e:
                stats[f"{views[k].name}/{e.reason}"] += 1
                continue
            if stamp is not None and (now is None or stamp <= now + presence.max_future_ns):
                # not from the future: the sim clock was >= stamp - max_future when it arrived, so the belief
                # node had fused every tick before that (its /clock preempts them), even when the bag logged
                # that /clock later (a recorder that matched the clock topic late, or stalled)
                take_ticks_before(stamp - presence.max_future_ns)
            reason, stamp = presence.offer(k, stamp, now)
            if reason is not None:
                stats[f"{views[k].name}/{reason}"] += 1
                continue
            if presence.history_ns and presence.last_tick_ns is not None and stamp <= presence.last_tick_ns:
                refilter(k, vals, stamp)
            buf[k] = vals
    take_ticks_before(None)
    return masks, values


def trajectories_from_bag(bag: str | Path, scenario: str | Path | Scenario | None = None,
                          stats: Counter | None = None) -> Trajectories:
    """Convert one rosbag2 directory (see the module docstring). ``stats`` collects rejection counts."""
    stats = stats if stats is not None else Counter()
    tt = read_ticks(bag, scenario, stats)
    if not tt.has_action.any():
        raise BagDatasetError(f"{bag}: no messages on the action topic {tt.scenario.topics.action!r}")
    rows: list[int] = []
    ep_starts, dones = [], []
    for _, start, end in tt.episodes:
        if end is None:
            stats["incomplete_episodes"] += 1
            continue
        idx = np.flatnonzero((tt.ticks >= start) & (tt.ticks <= end))
        if len(idx) < 2:
            continue
        rows.extend(idx[:-1].tolist())   # the terminal tick's observation is never acted on
        ep_starts.extend([True] + [False] * (len(idx) - 2))
        dones.extend([False] * (len(idx) - 2) + [True])
    if not rows:
        raise BagDatasetError(f"{bag}: no complete episode (start and end events) in the bag")
    r = np.asarray(rows)
    stats["ticks_without_action"] += int((~tt.has_action[r]).sum())
    enc = tt.scenario.action.encoding()
    actions = np.zeros((len(r), enc.dim), np.float32)
    for i in np.flatnonzero(tt.has_action[r]):
        try:
            actions[i] = enc.encode(enc.check(tt.actions[r[i]]))
        except InvalidAction:
            stats["invalid_actions"] += 1
    return Trajectories(list(tt.scenario.views), {k: v[r] for k, v in tt.values.items()}, actions,
                        tt.rewards[r + 1].astype(np.float32), np.asarray(ep_starts), np.asarray(dones),
                        tt.masks[r])


def load_data(paths: Sequence[str | Path], views_yaml: str | Path | None = None) -> Trajectories:
    """Like :func:`f2c_core.train.load_data`, plus rosbag2 directories (``views_yaml``: the scenario YAML).
    The data loader of ``f2c train`` and ``f2c evaluate``; bad input raises :class:`f2c_core.errors.UserError`."""
    from f2c_core.train import load_data as load_npz

    parts = []
    for p in paths:
        p = Path(p)
        if not p.exists():
            raise BagDatasetError(f"{p}: no such file or directory")
        if p.is_dir() or p.suffix == ".mcap":
            stats: Counter = Counter()
            traj = trajectories_from_bag(p, views_yaml, stats)
            note = f", skipped: {dict(stats)}" if stats else ""
            print(f"[bag] {p}: {len(traj.episodes())} episodes, {len(traj)} steps, views present "
                  f"{np.round(traj.masks.mean(0), 3).tolist()}{note}")
            parts.append(traj)
        else:
            parts.append(load_npz([p]))
    return Trajectories.concatenate(parts)
