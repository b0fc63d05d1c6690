"""The one ROS lifecycle of every executable of the service (the nodes, ``f2c-record``, ``f2c-play``): signals,
``rclpy.init``, the executor choice and shutdown, in one place below the nodes and the bag tools alike (so the
recorder and the player need nothing from :mod:`f2c_ros.nodes`).

* :class:`StopFlag`: set by SIGINT/SIGTERM; spin loops poll it (no rclpy work inside the signal handler).
* :func:`make_executor`: the EventsExecutor unless asked for the SingleThreadedExecutor (or it is unavailable);
  its workarounds for the 7.1.6 wheels live here: drive it with ``spin_once`` (its ``spin()`` has no timeout)
  and install the signal handlers again after making it (it may install its own).
* :class:`RosSession`: the ROS environment, the handlers, ``rclpy.init``, the executor and the shutdown order.

The node executables' entry point on top of it (``--help`` from the scenario, configuration errors as exit
status 2, the spin loop, the summary) is :mod:`f2c_ros.nodes.node_main`.
"""
from __future__ import annotations

import signal
from collections.abc import Iterable, Sequence
from types import TracebackType
from typing import Any

__all__ = ["RosSession", "StopFlag", "make_executor"]


class StopFlag:
    """Set by SIGINT/SIGTERM; a spin loop polls it (no rclpy work inside the signal handler)."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __bool__(self) -> bool:
        return self.signum is not None

    def install(self, signals: Iterable[int] = (signal.SIGINT, signal.SIGTERM)) -> None:
        """Install the handler for ``signals``."""
        for signum in signals:
            signal.signal(signum, self._handle)

    def _handle(self, signum: int, _frame: Any) -> None:
        self.signum = signum


def make_executor(kind: str = "events", context: Any = None) -> Any:
    """``rclpy.experimental.EventsExecutor`` (lower latency and much higher capacity: measured on the development
    machine, one hop at 50 Hz median ~0.5 ms against ~0.76 ms, and ~22k against ~5.6k deserialised messages/s
    per subscriber, for the SingleThreadedExecutor) unless
    ``kind == 'single'`` or it is unavailable, then ``SingleThreadedExecutor``. Drive it with
    ``spin_once(timeout_sec=...)`` in a loop (its ``spin()`` has no timeout in the 7.1.6 wheels)."""
    from rclpy.executors import SingleThreadedExecutor

    if kind == "events":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            pass
        else:
            return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


class RosSession:
    """One executable's ROS lifecycle, in one place: the ROS environment (:func:`f2c_ros.wire.ros_env.ensure_ros_env`),
    SIGINT/SIGTERM -> :attr:`stop` (a :class:`StopFlag`; rclpy's own handlers off), ``rclpy.init``, the executor
    (:meth:`executor`: :func:`make_executor`, with the handlers installed again after it, since the
    EventsExecutor may install its own), and on exit the executor's and rclpy's shutdown, in that order::

        with RosSession(ros_args) as ros:
            executor = ros.executor("events", node)
            while not ros.stop:
                executor.spin_once(timeout_sec=0.1)
    """

    def __init__(self, args: Sequence[str] | None = None) -> None:
        self.args = None if args is None else list(args)
        self.stop = StopFlag()
        self._executor: Any = None

    def __enter__(self) -> RosSession:
        from f2c_ros.wire.ros_env import ensure_ros_env

        ensure_ros_env()
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        self.stop.install()
        rclpy.init(args=self.args, signal_handler_options=SignalHandlerOptions.NO)
        return self

    def executor(self, kind: str = "events", *nodes: Any) -> Any:
        """The session's executor (made once) with ``nodes`` added."""
        if self._executor is None:
            self._executor = make_executor(kind)
            self.stop.install()   # again: the EventsExecutor may install handlers of its own
        for node in nodes:
            self._executor.add_node(node)
        return self._executor

    def close_executor(self) -> None:
        """Shut the executor down (before its nodes are destroyed); idempotent."""
        if self._executor is not None:
            executor, self._executor = self._executor, None
            executor.shutdown()

    @property
    def ok(self) -> bool:
        """Neither stopped by a signal nor rclpy shut down."""
        import rclpy

        return not self.stop and rclpy.ok()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        import rclpy

        try:
            self.close_executor()
        finally:
            if rclpy.ok():
                rclpy.shutdown()
