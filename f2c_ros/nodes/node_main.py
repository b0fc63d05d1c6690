"""The shared entry point of the project's nodes (f2c-sim, f2c-sensor, f2c-belief, f2c-policy), on the one ROS
lifecycle every executable uses (:mod:`f2c_ros.runtime`: :class:`~f2c_ros.runtime.RosSession`, also f2c-record's
and f2c-play's).

Every node executable parses ``--help`` itself (before ``--ros-args``: what the node does and its ROS
parameters with their scenario defaults), then starts rclpy with its own signal handling (SIGINT/SIGTERM
set a :class:`~f2c_ros.runtime.StopFlag`, so a node finishes its work and prints its summary;
:func:`~f2c_ros.runtime.make_executor` picks the executor), builds the node (configuration errors exit with
status 2 and a one-line message), spins it on the chosen executor and shuts everything down in order (executor,
node, rclpy). ``StopFlag`` is re-exported here for the one importer of the old path left
(``f2c_ros/nodes/belief_node.py``; import it from :mod:`f2c_ros.runtime`).
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from f2c_ros.runtime import RosSession, StopFlag
from f2c_ros.scenario import DEFAULT_SCENARIO, ScenarioError, load_scenario, parameter_help

__all__ = ["StopFlag", "node_parser", "param_from_argv", "run_node", "scenario_from_argv"]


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
