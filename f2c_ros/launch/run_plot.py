"""Plot a recorded run from its bag: episode return, which views were present, belief variance, and, when the
belief node published it (``view_information``), what each view added to the belief.

Everything is on the simulator's time axis and follows the belief node's window rule
(:func:`f2c_ros.bags.bag_dataset.read_ticks`): a view is present at a tick iff one of its messages is stamped
within the window before it.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from f2c_ros.bags.bag_dataset import read_ticks


def plot_run(bag: str | Path, scenario: str | Path | None = None, out: str | Path | None = None) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tt = read_ticks(bag, scenario)
    out = Path(out) if out else Path(bag).with_name(Path(bag).name + "_run.png")
    t = tt.ticks * 1e-9
    info = view_information(bag, tt.scenario.topics.information)
    rows = 4 if info is not None else 3
    fig, axes = plt.subplots(rows, 1, figsize=(9, 7 + 1.8 * (rows - 3)), sharex=True,
                             gridspec_kw={"height_ratios": [2, 1.2, 1.5, 1.5][:rows]})
    axes[0].plot(t, tt.returns, lw=1.2)
    for idx, start, end in tt.episodes:
        axes[0].axvline(start * 1e-9, color="g", alpha=0.3, lw=0.8)
        if end is not None:
            i = np.searchsorted(tt.ticks, end)
            r = tt.returns[min(i, len(t) - 1)]
            axes[0].annotate(f"ep {idx}: {r:.4g}", (end * 1e-9, r), fontsize=8, ha="right", va="bottom")
    axes[0].set_ylabel("episode return so far")
    names = [v.name for v in tt.scenario.views]
    if len(t):
        axes[1].imshow(tt.masks.T.astype(float), aspect="auto", interpolation="nearest", cmap="Greens", vmin=0,
                       vmax=1.3, extent=(t[0], t[-1], len(names) - 0.5, -0.5))
    axes[1].set_yticks(range(len(names)), names)
    axes[1].set_ylabel("views present")
    if len(tt.belief_stamps):
        axes[2].semilogy(tt.belief_stamps * 1e-9, tt.belief_var, lw=1.0)
    axes[2].set_ylabel("belief variance (mean)")
    if info is not None:
        stamps, names_i, data = info
        for j, n in enumerate(names_i):
            axes[3].plot(stamps * 1e-9, data[:, j], lw=0.9, label=n)
        axes[3].set_ylabel("view information\n(KL, nats)")
        axes[3].legend(fontsize=7, ncol=min(5, len(names_i)), loc="upper right")
    axes[-1].set_xlabel("sim time [s]")
    fig.suptitle(f"F2C run: {Path(bag).name}")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def view_information(bag: str | Path, topic: str) -> tuple[np.ndarray, list[str], np.ndarray] | None:
    """The belief node's per-view information messages (f2c_msgs/ViewState on ``topic``) in the bag: (stamps ns [T],
    view names, nats [T, V]); None when the bag has none."""
    from rosbags.highlevel import AnyReader

    with AnyReader([Path(bag)]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            return None
        rows = []
        for c, _t, raw in reader.messages(connections=conns):
            m = reader.deserialize(raw, c.msgtype)
            rows.append((m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec, list(m.names),
                         np.asarray(m.data, np.float64)))
    if not rows:
        return None
    rows.sort(key=lambda r: r[0])
    return np.array([r[0] for r in rows]), rows[0][1], np.stack([r[2] for r in rows])
