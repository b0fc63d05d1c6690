"""The shared entry point of the project's nodes (f2c-sim, f2c-sensor, f2c-belief, f2c-policy) and the one ROS
lifecycle every executable uses (:class:`RosSession`: the nodes, f2c-record and f2c-play).

Every node executable parses ``--help`` itself (before ``--ros-args``: what the node does and its ROS
parameters with their scenario defaults), then starts rclpy with its own signal handling (SIGINT/SIGTERM
set a :class:`StopFlag`, so a node finishes its work and prints its summary; :func:`make_executor` picks
the executor), builds the node
(configuration errors exit with status 2 and a one-line message), spins it on the chosen executor and
shuts everything down in order (executor, node, rclpy).
"""
from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

from f2c_ros.scenario import DEFAULT_SCENARIO, ScenarioError, load_scenario, parameter_help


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


def param_from_argv(ros_argv: Sequence[str], name: str) -> str | None:
    """The value of ``-p name:=value`` in a ``--ros-args`` list, if given."""
    for i, a in enumerate(ros_argv):
        if a in ("-p", "--param") and i + 1 < len(ros_argv) and ros_argv[i + 1].startswith(f"{name}:="):
            return ros_argv[i + 1].split(":=", 1)[1]
    return None


def scenario_from_argv(ros_argv: Sequence[str], default: str | Path = DEFAULT_SCENARIO) -> str:
    """The ``scenario`` parameter of a ``--ros-args`` list, else ``default``."""
    return param_from_argv(ros_argv, "scenario") or str(default)


def node_parser(prog: str, description: str, example: str,
                parameter_table: Callable[[Any], Iterable[tuple[str, Any, str]]],
                ros_argv: Sequence[str], default_scenario: str | Path = DEFAULT_SCENARIO) -> argparse.ArgumentParser:
    """``--help``: the node's description and its ROS parameters with their defaults from the scenario (the one
    given with ``-p scenario:=``, else ``default_scenario``)."""
    scen_path = scenario_from_argv(ros_argv, default_scenario)
    try:
        table = parameter_help(parameter_table(load_scenario(scen_path)))
    except (OSError, ScenarioError) as err:
        table = f"  (cannot read the scenario {scen_path}: {err})"
    return argparse.ArgumentParser(
        prog=prog, formatter_class=argparse.RawDescriptionHelpFormatter, description=description,
        epilog="ROS parameters (--ros-args -p name:=value):\n" + table + f"\n\nexample: {example}")


def run_node(prog: str, make_node: Callable[[list[str]], Any],
             make_parser: Callable[[list[str]], argparse.ArgumentParser],
             argv: Sequence[str] | None = None) -> int:
    """Run a node executable: parse, init rclpy, build, spin until stopped, summarise, shut down.

    ``make_node(ros_argv)`` builds the node; a node with ``run(executor, stop)`` drives itself, otherwise it
    is spun until stopped; ``summary()`` (if any) is printed at the end and ``close()`` (if any) called.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_at = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    ros_argv = argv[ros_at:]
    make_parser(ros_argv).parse_args(argv[:ros_at])

    node = None
    with RosSession([prog, *ros_argv]) as ros:
        try:
            try:
                node = make_node(ros_argv)
            except (ScenarioError, ValueError, FileNotFoundError) as err:
                print(f"{prog}: error: {err}", file=sys.stderr)
                return 2
            executor = ros.executor(str(node.params["executor"]), node)
            print(f"{prog}: running with {type(executor).__name__}", flush=True)
            if hasattr(node, "run"):
                node.run(executor, ros.stop)
            else:
                while ros.ok:
                    executor.spin_once(timeout_sec=0.1)
            if hasattr(node, "summary"):
                print(node.summary(), flush=True)
        finally:
            ros.close_executor()
            if node is not None:
                if hasattr(node, "close"):
                    node.close()
                node.destroy_node()
    return 0
