"""Rate limiting for node log lines (every node of the service logs through it)."""
from __future__ import annotations

import time
from typing import Any

__all__ = ["RateLimitedLog"]


class RateLimitedLog:
    """Rate limiter for log lines: at most one line per key per ``period_s``.

    ``limit(key)`` returns None to stay quiet, else the suffix to append (how many lines were suppressed since
    the last one). The caller logs: rclpy ties a logger's severity to the calling line, so one shared
    ``log()`` call site for several severities would raise.
    """

    def __init__(self, period_s: float, clock: Any = time.monotonic) -> None:
        self.period_s, self.clock = float(period_s), clock
        self._next: dict[Any, float] = {}
        self._suppressed: dict[Any, int] = {}

    def __call__(self, key: Any) -> str | None:
        """None when a line under ``key`` was logged less than ``period_s`` ago, else the suffix to log with."""
        now = self.clock()
        if now < self._next.get(key, -1.0):
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return None
        n = self._suppressed.pop(key, 0)
        self._next[key] = now + self.period_s
        return f" ({n} more like it suppressed)" if n else ""
