"""Recorded bags -> :class:`f2c_core.dataset.Trajectories`: the datasets of offline pretraining.

A bag of a scenario run (``f2c launch ... --record BAG``) holds the sensor topics, the action, reward,
episode and ``/clock`` topics. Conversion follows the belief node's rules so that training sees what
acting sees:

* ticks are the stamps of the simulator's reward messages (one per tick); an episode runs from its
  ``start`` event to its ``end`` event, and its rows are its ticks except the terminal one;
* a view is present at tick t iff a message of it is stamped in (t - window, t] (the scenario's
  ``belief.window_s``); the newest such message is used, otherwise the view is masked;
* headerless messages (the contacts array) are stamped with the sim time of the last ``/clock``
  logged before them, as the belief node stamps them on receipt;
* row t pairs o_t with a_t, the action stamped with tick t (the action that answered it), and r_t, the
  reward published at tick t+1; :class:`f2c_core.dataset.SequenceDataset` then feeds
  prev_action[t] = a_{t-1} to the prior, as at acting time;
* messages the adapters reject (wrong length, NaN/Inf, ...) are counted and treated as missing.

Messages are deserialised with rclpy's type support (no ROS graph or network is involved).
"""
from __future__ import annotations

from bisect import bisect_right
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from f2c_core.dataset import Trajectories

from . import adapters
from .scenario import DEFAULT_SCENARIO, Scenario, load_scenario


class BagDatasetError(ValueError):
    """The bag cannot be turned into trajectories (missing topics, no complete episode)."""


def _read(bag: Path, topics: set[str]) -> dict[str, list[tuple[int, bytes, str]]]:
    out: dict[str, list[tuple[int, bytes, str]]] = {t: [] for t in topics}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, log_ns, raw in reader.messages(connections=conns):
            out[conn.topic].append((log_ns, bytes(raw), conn.msgtype))
    return out


def _deserialize(raw: bytes, msgtype: str):
    from rclpy.serialization import deserialize_message

    return deserialize_message(raw, adapters.get_message_class(msgtype))


def trajectories_from_bag(bag: str | Path, scenario: str | Path | Scenario | None = None,
                          stats: Counter | None = None) -> Trajectories:
    """Convert one rosbag2 directory (see the module docstring). ``stats`` collects rejection counts."""
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario or DEFAULT_SCENARIO)
    bag = Path(bag)
    if not (bag / "metadata.yaml").exists() and bag.suffix != ".mcap":
        raise BagDatasetError(f"{bag}: not a rosbag2 directory (no metadata.yaml)")
    stats = stats if stats is not None else Counter()
    tp = sc.topics
    sensor_topics = {v.name: sc.sensor(v.name).topic for v in sc.views}
    msgs = _read(bag, {tp.clock, tp.reward, tp.episode, tp.action, *sensor_topics.values()})
    for name in ("reward", "episode", "action"):
        if not msgs[getattr(tp, name)]:
            raise BagDatasetError(f"{bag}: no messages on the {name} topic {getattr(tp, name)!r}; "
                                  "record the whole scenario (f2c launch --record, or f2c record --all)")
    clock_log = [(log, adapters.clock_from_msg(_deserialize(raw, t))) for log, raw, t in msgs[tp.clock]]
    clock_log.sort()
    clock_logs = [c[0] for c in clock_log]

    def sim_time_at(log_ns: int) -> int | None:
        i = bisect_right(clock_logs, log_ns)
        return clock_log[i - 1][1] if i else None

    rewards = {}
    for _, raw, t in msgs[tp.reward]:
        m = _deserialize(raw, t)
        rewards[adapters.stamp_to_ns(m.header.stamp)] = float(m.vector.x)
    actions = {}
    for _, raw, t in msgs[tp.action]:
        a, stamp = adapters.action_from_msg(_deserialize(raw, t))
        actions[stamp] = a
    events = [adapters.episode_from_msg(_deserialize(raw, t)) for _, raw, t in msgs[tp.episode]]
    starts = {e.index: e.stamp_ns for e in events if e.kind == "start"}
    ends = {e.index: e.stamp_ns for e in events if e.kind == "end"}
    # per view: sorted (stamp, values)
    per_view: dict[str, tuple[list[int], list[np.ndarray]]] = {}
    for v in sc.views:
        spec = sc.sensor(v.name)
        items = []
        for log, raw, t in msgs[sensor_topics[v.name]]:
            try:
                values, stamp = adapters.from_msg(spec, _deserialize(raw, t))
            except adapters.AdapterError as e:
                stats[f"{v.name}/{e.reason}"] += 1
                continue
            if stamp is None:
                stamp = sim_time_at(log)
                if stamp is None:
                    stats[f"{v.name}/before_clock"] += 1
                    continue
            items.append((stamp, values))
        items.sort(key=lambda x: x[0])
        per_view[v.name] = ([s for s, _ in items], [x for _, x in items])
    window = int(round(sc.belief.window_s * 1e9))
    ticks = sorted(rewards)
    rows_obs: dict[str, list[np.ndarray]] = {v.name: [] for v in sc.views}
    masks, acts, rews, ep_starts, dones = [], [], [], [], []
    A = len(next(iter(actions.values())))
    complete = 0
    for ep in sorted(starts):
        if ep not in ends:
            stats["incomplete_episodes"] += 1
            continue
        ep_ticks = [t for t in ticks if starts[ep] <= t <= ends[ep]]
        if len(ep_ticks) < 2:
            continue
        complete += 1
        for i, t in enumerate(ep_ticks[:-1]):
            m = []
            for v in sc.views:
                stamps, values = per_view[v.name]
                j = bisect_right(stamps, t) - 1
                ok = j >= 0 and stamps[j] > t - window
                m.append(ok)
                rows_obs[v.name].append(values[j] if ok else np.zeros(v.shape, np.float32))
            masks.append(m)
            a = actions.get(t)
            if a is None:
                stats["ticks_without_action"] += 1
                a = np.zeros(A, np.float32)
            acts.append(a)
            rews.append(rewards.get(ep_ticks[i + 1], 0.0))
            ep_starts.append(i == 0)
            dones.append(i == len(ep_ticks) - 2)
    if not complete:
        raise BagDatasetError(f"{bag}: no complete episode (start and end events) in the bag")
    return Trajectories(list(sc.views), {k: np.stack(v).astype(np.float32) for k, v in rows_obs.items()},
                        np.stack(acts).astype(np.float32), np.asarray(rews, np.float32), np.asarray(ep_starts),
                        np.asarray(dones), np.asarray(masks, bool))


def load_data(paths: Sequence[str | Path], views_yaml: str | Path | None = None) -> Trajectories:
    """Like :func:`f2c_core.train.load_data`, plus rosbag2 directories (``views_yaml``: the scenario YAML)."""
    from f2c_core.train import load_data as load_npz

    parts = []
    for p in paths:
        p = Path(p)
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
