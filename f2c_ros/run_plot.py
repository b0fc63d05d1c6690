"""Plot a recorded run from its bag: episode return, which views were present, belief variance.

Read with rosbags (no rclpy). Time axis: the bag's log time (wall seconds since the first message).
A view counts as present at a belief tick if a message of its topic was logged within one tick period
before the belief message.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore


def read_run(bag: str | Path, scenario: str | Path) -> dict:
    with open(scenario) as f:
        doc = yaml.safe_load(f)
    topics, sensors = doc["topics"], doc["sensors"]
    view_topic = {v: s["topic"] for v, s in sensors.items()}
    want = {topics["reward"], topics["belief"], topics["episode"], *view_topic.values()}
    logs: dict[str, list[int]] = {t: [] for t in want}
    reward_t, ret, belief_t, var = [], [], [], []
    episodes = []
    with AnyReader([Path(bag)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic in want]
        for conn, t, raw in reader.messages(connections=conns):
            logs[conn.topic].append(t)
            if conn.topic == topics["reward"]:
                m = reader.deserialize(raw, conn.msgtype)
                reward_t.append(t)
                ret.append(m.vector.y)
            elif conn.topic == topics["belief"]:
                m = reader.deserialize(raw, conn.msgtype)
                belief_t.append(t)
                var.append(float(np.mean(m.effort)) if len(m.effort) else np.nan)
            elif conn.topic == topics["episode"]:
                m = reader.deserialize(raw, conn.msgtype)
                episodes.append((t, m.frame_id))
    t0 = min((v[0] for v in logs.values() if v), default=0)
    period = 1.0 / float(doc.get("tick_hz", 50.0))
    bt = (np.asarray(belief_t, np.int64) - t0) * 1e-9
    present = {}
    for v, topic in view_topic.items():
        lt = (np.asarray(logs[topic], np.int64) - t0) * 1e-9
        idx = np.searchsorted(lt, bt, side="right")
        last = np.where(idx > 0, lt[np.maximum(idx - 1, 0)], -np.inf) if len(lt) else np.full(len(bt), -np.inf)
        present[v] = (bt - last) <= period * 1.5
    return {"reward_t": (np.asarray(reward_t, np.int64) - t0) * 1e-9, "return": np.asarray(ret),
            "belief_t": bt, "variance": np.asarray(var), "present": present,
            "episodes": [((t - t0) * 1e-9, s) for t, s in episodes],
            "counts": {k: len(v) for k, v in logs.items()}}


def plot_run(bag: str | Path, scenario: str | Path, out: str | Path | None = None) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run = read_run(bag, scenario)
    out = Path(out) if out else Path(bag).with_name(Path(bag).name + "_run.png")
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True, gridspec_kw={"height_ratios": [2, 1.2, 1.5]})
    axes[0].plot(run["reward_t"], run["return"], lw=1.2)
    for t, s in run["episodes"]:
        if s.startswith("end"):
            axes[0].axvline(t, color="k", alpha=0.3, lw=0.8)
    axes[0].set_ylabel("episode return so far")
    names = list(run["present"])
    img = np.array([run["present"][v] for v in names], dtype=float)
    if img.size:
        axes[1].imshow(img, aspect="auto", interpolation="nearest", cmap="Greens", vmin=0, vmax=1,
                       extent=(run["belief_t"][0], run["belief_t"][-1], len(names) - 0.5, -0.5))
    axes[1].set_yticks(range(len(names)), names)
    axes[1].set_ylabel("views present")
    axes[2].semilogy(run["belief_t"], run["variance"], lw=1.0)
    axes[2].set_ylabel("belief variance (mean)")
    axes[2].set_xlabel("wall time [s]")
    fig.suptitle(f"F2C run: {Path(bag).name}")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
