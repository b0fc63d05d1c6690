"""One rule for presence: whether a view counts at a tick (no rclpy, no model; plain integers).

Used by the belief node (:class:`f2c_ros.belief_core.BeliefCore`) when it acts and by
:mod:`f2c_ros.bags.bag_dataset` when it turns a bag into training data, so that training sees exactly the
views acting saw. :class:`Presence` follows the messages of one stream in ARRIVAL order (the order the
belief node receives them; a bag's log time) and holds, per view, the stamp of its newest ACCEPTED message
(at most one buffered message per view).

At a tick ``t`` (sim time, integer ns) a view is PRESENT iff its buffered stamp lies in the window
``(t - window, t]``. A message is accepted unless its stamp fails one of these checks, in this order (the
first failing one is the reason):

==================  =================================================================================
reason              when
==================  =================================================================================
``no_clock``        a headerless message before any sim time is known (it cannot be stamped)
``bad_stamp``       a negative stamp
``future``          the stamp is more than ``max_future`` ahead of the sim clock at arrival
``duplicate``       the same stamp as the view's last accepted message
``late``            stamp <= last tick - window - history: it can never be inside a later tick's window
                    (with ``history`` > 0 a message stamped inside a fused tick's window no longer than
                    ``history`` ago is accepted: :meth:`Presence.is_late` tells it belongs to a past tick,
                    which the belief node re-filters)
``out_of_order``    older than the view's last accepted message
==================  =================================================================================

A headerless message (``stamp_ns=None``) is stamped with the sim time at its arrival (the latest
``/clock``). ``future`` is not checked while the sim time is unknown. An episode starting at tick ``s``
(:meth:`Presence.start_episode`) drops the buffered messages stamped before ``s`` (the last accepted stamps
are kept for the duplicate and order checks); sim time going back (:meth:`Presence.time_jump`) forgets
everything. A tick before the last one is such a jump.

The caller decides WHEN a tick is taken relative to the arrivals; what is present then is this rule, nothing
else. Message contents (length, NaN, encoding) are checked before, by the caller.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["STAMP_REASONS", "Presence", "is_resent_start"]

STAMP_REASONS = ("no_clock", "bad_stamp", "future", "duplicate", "late", "out_of_order")
"""The rejection reasons of the stamp checks, in the order they are checked."""

_NS = 1_000_000_000



def is_resent_start(start: tuple[int, int], last: tuple[int, int] | None, now_ns: int | None) -> bool:
    """Whether the episode start ``start`` = (stamp, index) is a copy of ``last``, the latest start taken, that a
    lockstep simulator re-sent with its unanswered tick 0 (``SimDriver.resend``), and not a restart: the same
    start while the sim clock (``now_ns``, None when unknown) has not moved past it. The belief node and a bag's
    replay (:mod:`f2c_ros.bags.bag_dataset`) both skip such copies."""
    return start == last and (now_ns is None or now_ns <= start[0])

class Presence:
    """The presence rule over ``n_views`` views (indices 0..n-1) of one stream: see the module docstring.

    Args:
        n_views: Number of views.
        window_s: A view is present at tick t iff its buffered stamp is in (t - window_s, t] (sim seconds).
        max_future_s: Stamps more than this ahead of the sim clock at arrival are rejected (``future``).
        history_s: Accept messages up to this much older than the last tick's window (for re-filtering).

    Attributes:
        stamps: Per view, the stamp of the buffered (newest accepted) message; None = nothing buffered.
        last_stamps: Per view, the last accepted stamp (kept by :meth:`start_episode`).
        last_tick_ns: The last tick taken (:meth:`tick`), None before any and after a :meth:`time_jump`.
    """

    __slots__ = ("window_ns", "max_future_ns", "history_ns", "stamps", "last_stamps", "last_tick_ns")

    def __init__(self, n_views: int, window_s: float, max_future_s: float, history_s: float = 0.0) -> None:
        if not (window_s > 0 and math.isfinite(window_s)):
            raise ValueError(f"window_s must be a positive number of seconds, got {window_s}")
        if not (max_future_s >= 0 and math.isfinite(max_future_s)):
            raise ValueError(f"max_future_s must be >= 0, got {max_future_s}")
        self.window_ns = int(round(window_s * _NS))
        self.max_future_ns = int(round(max_future_s * _NS))
        if not (history_s >= 0 and math.isfinite(history_s)):
            raise ValueError(f"history_s must be >= 0, got {history_s}")
        self.history_ns = int(round(history_s * _NS))
        self.stamps: list[int | None] = [None] * int(n_views)
        self.last_stamps: list[int | None] = [None] * int(n_views)
        self.last_tick_ns: int | None = None

    # ------------------------------------------------------------------ messages
    def check(self, i: int, stamp_ns: int | None, now_sim_ns: int | None) -> tuple[str | None, int | None]:
        """(rejection reason or None, the message's stamp) for a message of view ``i`` arriving at sim time
        ``now_sim_ns`` (None: unknown); changes nothing."""
        if stamp_ns is None:
            if now_sim_ns is None:
                return "no_clock", None
            stamp = int(now_sim_ns)
        else:
            stamp = int(stamp_ns)
            if stamp < 0:
                return "bad_stamp", None
            if now_sim_ns is not None and stamp > now_sim_ns + self.max_future_ns:
                return "future", None
        last = self.last_stamps[i]
        if last is not None and stamp == last:
            return "duplicate", None
        if self.last_tick_ns is not None and stamp <= self.last_tick_ns - self.window_ns - self.history_ns:
            return "late", None
        if last is not None and stamp < last:
            return "out_of_order", None
        return None, stamp

    def is_late(self, stamp: int) -> bool:
        """Whether an accepted ``stamp`` lies at or before the last tick's window: it can only count at ticks
        already taken (re-filtering, ``history_s``), never at a coming one."""
        return self.last_tick_ns is not None and stamp <= self.last_tick_ns - self.window_ns

    def accept(self, i: int, stamp: int) -> None:
        """Buffer view ``i``'s message stamped ``stamp`` (a stamp :meth:`check` passed)."""
        self.stamps[i] = self.last_stamps[i] = stamp

    def offer(self, i: int, stamp_ns: int | None, now_sim_ns: int | None) -> tuple[str | None, int | None]:
        """:meth:`check`, then :meth:`accept` when it passed; returns what :meth:`check` returned."""
        reason, stamp = self.check(i, stamp_ns, now_sim_ns)
        if reason is None:
            self.stamps[i] = self.last_stamps[i] = stamp
        return reason, stamp

    def check_skip(self, stamp_ns: int | None, now_sim_ns: int | None) -> tuple[str | None, int | None]:
        """The stamp checks that apply to a skip announcement (``no_clock``, ``bad_stamp``, ``future``,
        ``late``; a skip is no message, so never ``duplicate`` or ``out_of_order``)."""
        if stamp_ns is None:
            if now_sim_ns is None:
                return "no_clock", None
            stamp_ns = now_sim_ns
        stamp = int(stamp_ns)
        if stamp < 0:
            return "bad_stamp", None
        if now_sim_ns is not None and stamp > now_sim_ns + self.max_future_ns:
            return "future", None
        if self.last_tick_ns is not None and stamp <= self.last_tick_ns - self.window_ns:
            return "late", None
        return None, stamp

    # ------------------------------------------------------------------ ticks
    def inside(self, stamp: int | None, t_ns: int) -> bool:
        """Whether ``stamp`` lies in tick ``t_ns``'s window (t - window, t]."""
        return stamp is not None and t_ns - self.window_ns < stamp <= t_ns

    def mask(self, t_ns: int, out: np.ndarray | None = None) -> np.ndarray:
        """Mask [V] bool: which buffered messages lie inside tick ``t_ns``'s window (written into ``out`` when
        given, which is returned); changes nothing."""
        out = np.zeros(len(self.stamps), bool) if out is None else out
        lo = t_ns - self.window_ns
        for i, s in enumerate(self.stamps):
            out[i] = s is not None and lo < s <= t_ns
        return out

    def tick(self, t_ns: int, out: np.ndarray | None = None) -> np.ndarray:
        """Take tick ``t_ns``: its :meth:`mask`; it becomes the last tick (a tick before the last one is a
        :meth:`time_jump` first)."""
        t_ns = int(t_ns)
        if self.last_tick_ns is not None and t_ns < self.last_tick_ns:
            self.time_jump()
        mask = self.mask(t_ns, out)
        self.last_tick_ns = t_ns
        return mask

    def start_episode(self, start_ns: int) -> list[int]:
        """An episode starts at tick ``start_ns``: drop the buffered messages stamped before it (a start
        before the last tick is a :meth:`time_jump` first). Returns the views whose message was dropped."""
        start_ns = int(start_ns)
        if self.last_tick_ns is not None and start_ns < self.last_tick_ns:
            self.time_jump()
        dropped = [i for i, s in enumerate(self.stamps) if s is not None and s < start_ns]
        for i in dropped:
            self.stamps[i] = None
        return dropped

    def time_jump(self) -> None:
        """Sim time went back (a restarted simulator or bag): forget every buffered and accepted stamp and the
        last tick, so the new time line is not rejected as late or out of order."""
        n = len(self.stamps)
        self.stamps[:] = [None] * n
        self.last_stamps[:] = [None] * n
        self.last_tick_ns = None
