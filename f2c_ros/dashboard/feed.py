"""What the dashboard shows, built from the graph's messages (no rclpy): :class:`DashboardFeed`.

Per tick (a belief message): sim time, episode, which views were fused, the mean belief variance, and, when the belief
node publishes it (``belief.view_information``), each view's information in nats. Per episode: the return so far
(the simulator's reward topic). Per view, from ``/diagnostics``: level, rejected, late (re-filtered), inconsistent
(gated) counts. Every update is an event with an increasing sequence number; :meth:`DashboardFeed.events_since`
gives a client what it has not seen (the server streams them), :meth:`DashboardFeed.snapshot` everything kept
(the last ``history`` ticks). Thread-safe: the rclpy thread writes, the web server reads.
"""
from __future__ import annotations

import threading
from collections import deque
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["DashboardFeed"]

COUNTERS = ("rejected", "late_refiltered", "inconsistent_ticks", "missing_ticks")
"""The per-view diagnostics values the page tables (as the belief node names them)."""


class DashboardFeed:
    """The page's data (see the module docstring).

    Args:
        views: The scenario's view names, in its order.
        history: Ticks kept for a new page's snapshot.
    """

    def __init__(self, views: Sequence[str], history: int = 3000) -> None:
        self.views = list(views)
        self._lock = threading.Lock()
        self._events: deque[dict[str, Any]] = deque(maxlen=int(history) * 3)
        self._seq = 0
        self._info: dict[int, list[float]] = {}           # stamp -> information, waiting for (or after) its tick
        self._ticks: dict[int, dict[str, Any]] = {}
        self.status: dict[str, dict[str, Any]] = {v: {"level": "none", **dict.fromkeys(COUNTERS, 0)}
                                                  for v in self.views}
        self.counts = {"beliefs": 0, "information": 0, "rewards": 0, "diagnostics": 0}

    def _push(self, kind: str, data: dict[str, Any]) -> None:
        self._seq += 1
        self._events.append({"seq": self._seq, "kind": kind, **data})

    # ------------------------------------------------------------------ inputs (the rclpy thread)
    def on_belief(self, stamp_ns: int, episode: int, fused: Sequence[bool], variance: Any) -> None:
        """One belief message."""
        with self._lock:
            self.counts["beliefs"] += 1
            row = {"t": stamp_ns / 1e9, "episode": int(episode), "fused": [bool(x) for x in fused],
                   "var": float(np.mean(np.asarray(variance, np.float64)))}
            info = self._info.pop(stamp_ns, None)
            if info is not None:
                row["info"] = info
            self._ticks[stamp_ns] = row
            if len(self._ticks) > 64:                      # information comes after its belief: keep a few ticks
                self._ticks.pop(next(iter(self._ticks)))
            self._push("tick", row)

    def on_information(self, stamp_ns: int, names: Sequence[str], data: Sequence[float]) -> None:
        """One per-view information message (f2c_msgs/ViewState on topics.information)."""
        with self._lock:
            self.counts["information"] += 1
            by = dict(zip(names, (float(x) for x in data)))
            info = [by.get(v, 0.0) for v in self.views]
            self._push("info", {"t": stamp_ns / 1e9, "info": info})
            if stamp_ns in self._ticks:
                self._ticks[stamp_ns]["info"] = info
            else:
                self._info[stamp_ns] = info
                if len(self._info) > 64:
                    self._info.pop(next(iter(self._info)))

    def on_reward(self, stamp_ns: int, episode_return: float, done: bool) -> None:
        """One reward message (the return so far)."""
        with self._lock:
            self.counts["rewards"] += 1
            self._push("return", {"t": stamp_ns / 1e9, "return": float(episode_return), "done": bool(done)})

    def on_diagnostics(self, statuses: Sequence[tuple[str, str, Mapping[str, str]]]) -> None:
        """``(view, level, values)`` of the belief node's per-view statuses (other statuses are ignored)."""
        with self._lock:
            self.counts["diagnostics"] += 1
            changed = False
            for view, level, values in statuses:
                if view not in self.status:
                    continue
                st = self.status[view]
                st["level"] = level
                for key in COUNTERS:
                    try:
                        st[key] = int(values.get(key, st[key]))
                    except (TypeError, ValueError):
                        pass
                changed = True
            if changed:
                self._push("status", {"status": {v: dict(s) for v, s in self.status.items()}})

    # ------------------------------------------------------------------ outputs (the web server)
    def events_since(self, seq: int) -> list[dict[str, Any]]:
        """The kept events after sequence number ``seq`` (0: all kept), oldest first."""
        with self._lock:
            return [e for e in self._events if e["seq"] > seq]

    def snapshot(self) -> dict[str, Any]:
        """Everything kept: ``views``, ``events`` (ticks, information, returns, statuses), ``status``, ``counts``,
        ``seq`` (the last event's number: stream from there)."""
        with self._lock:
            return {"views": self.views, "events": list(self._events), "status": {v: dict(s) for v, s in
                                                                                  self.status.items()},
                    "counts": dict(self.counts), "seq": self._seq}
