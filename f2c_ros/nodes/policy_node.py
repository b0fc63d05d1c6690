"""``f2c-policy``: the latent policy node: belief in, action out, one action per belief message.

    python -m f2c_ros.nodes.policy_node --ros-args -p policy:=models/bipedal_latent_ppo.zip

Loads an SB3 PPO policy trained on the frozen MV-SSM belief (``experiments/bipedal/policy.py``; paper 5.1)
with its VecNormalize statistics when there are any (``<zip stem>_vecnormalize.pkl`` beside the zip by
default), subscribes to the belief (``f2c_msgs/Belief``: ``mean``, ``variance``; tick, episode, views and
fused are not needed here) and publishes the action (``sensor_msgs/JointState``: ``name`` = the scenario's
``action.names``, ``effort`` = the action, header.stamp = the belief's stamp, i.e. the tick it answers): for a
Box policy the commands (Bipedal: hip1 knee1 hip2 knee2 in [-1, 1]), for a MultiDiscrete policy each
component's category index as a float (SUMO: junctions 1 2 5 6, the next green phase 0-3). The policy's action
space must be the scenario's (checked at start). Deterministic actions by default.

The policy input is EXACTLY what :class:`sim_bridges.bipedal.env.BeliefObservation` gives the policy in
gym: the mean as float32 (as sent), or ``[mean, logvar]`` with ``use_variance`` (logvar = log(variance) in
float64, then float32: exact because the belief node publishes the variance as float64 exp(logvar)); then
VecNormalize's ``normalize_obs``.
So a graph run and a gym run of the same policy on the same beliefs act identically.

The logic is :class:`LatentPolicy` (no rclpy); :class:`PolicyNode` only wires it to topics, through the
messages' codecs (:class:`~f2c_ros.wire.contract.BeliefCodec`: any belief layout, read straight from its CDR bytes
after the first belief of a layout; :class:`~f2c_ros.wire.contract.ActionCodec`: the action as CDR bytes).
"""
from __future__ import annotations

import argparse
import sys
import time
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np
from rclpy.node import Node

from f2c_ros.latent_policy import LatentPolicy, PolicyError
from f2c_ros.nodes.node_main import node_parser, run_node
from f2c_ros.nodes.rate_limited_log import RateLimitedLog
from f2c_ros.runtime import StopFlag
from f2c_ros.scenario import SCENARIO_DOC, Scenario, declare_scenario_parameters
from f2c_ros.wire.contract import ActionCodec, BeliefCodec
from f2c_ros.wire.message_types import AdapterError
from f2c_ros.wire.qos import qos_profile

__all__ = ["LatentPolicy", "PolicyError", "PolicyNode", "main", "parameter_table"]   # (LatentPolicy and
# PolicyError live in f2c_ros.latent_policy; re-exported here)


def parameter_table(scen: Scenario) -> list[tuple[str, Any, str]]:
    """``(name, default, description)`` of every ROS parameter of the policy node; defaults from ``scen``."""
    return [
        ("scenario", str(scen.path), SCENARIO_DOC),
        ("policy", str(scen.policy or ""), "SB3 PPO zip of the latent policy"),
        ("vecnormalize", "", "VecNormalize statistics: '' = <zip stem>_vecnormalize.pkl when it exists, 'none' = "
                             "no normalisation, else a .pkl path"),
        ("use_variance", "auto", "feed [mean, logvar] (true), the mean (false) or decide from the policy's input "
                                 "size (auto)"),
        ("deterministic", True, "deterministic actions (false: sample from the policy)"),
        ("raw_belief", True, "read canonical belief messages straight from their CDR bytes and publish the action "
                             "as CDR bytes (the belief's and the action's codecs, f2c_ros.wire.contract); any other "
                             "belief message is deserialised as usual"),
        ("log_every_s", 5.0, "at most one log line per rejection reason per this many wall seconds"),
        ("executor", "events", "rclpy executor: events (EventsExecutor) or single (SingleThreadedExecutor)"),
    ]


def _parse_use_variance(value: str) -> bool | None:
    v = str(value).strip().lower()
    if v == "auto":
        return None
    if v in ("true", "1", "yes"):
        return True
    if v in ("false", "0", "no"):
        return False
    raise ValueError(f"parameter use_variance must be auto, true or false, got {value!r}")


class PolicyNode(Node):
    """Thin rclpy node around :class:`LatentPolicy`: belief subscription, action publisher.

    Args:
        node_name: ROS node name.
        context: rclpy context (the default one when ``None``).
    """

    def __init__(self, node_name: str = "f2c_policy", context: Any = None) -> None:
        super().__init__(node_name, context=context)
        scen, p = declare_scenario_parameters(self, parameter_table)
        self.scenario, self.params = scen, p
        if not p["policy"]:
            raise FileNotFoundError(f"no policy: pass -p policy:=<zip> (the scenario {scen.path} names none)")
        import torch

        torch.set_num_threads(1)
        self.policy = LatentPolicy.load(p["policy"], p["vecnormalize"] or None,
                                        _parse_use_variance(p["use_variance"]), bool(p["deterministic"]))
        self.policy.check_action(scen.action.names, scen.action.nvec, p["policy"])
        self.limit = RateLimitedLog(p["log_every_s"])
        reliable = qos_profile("reliable")
        self._raw = bool(p["raw_belief"])
        # the action: CDR bytes from its template (raw_belief), else message objects
        self.action_codec = ActionCodec(scen.action.names, fast=self._raw)
        self.action_pub = self.create_publisher(self.action_codec.message_class, scen.topics.action, reliable)
        # any belief layout (size, view names, frame id); the raw read is built for the layout of the first belief
        # of a size the policy can act on, read the slow way
        obs = self.policy.obs_dim
        self.belief_codec = BeliefCodec(fast=self._raw, learn_dims=(obs, obs // 2))
        self.belief_sub = self.create_subscription(self.belief_codec.message_class, scen.topics.belief,
                                                   self._on_belief, reliable, raw=self.belief_codec.decodes_raw)
        self.answered = 0
        self.rejected: dict[str, int] = {}
        self.latency_us: deque[float] = deque(maxlen=1000)
        vn = "none" if self.policy.vecnormalize is None else "VecNormalize"
        self.get_logger().info(f"policy {p['policy']} ({self.policy.obs_dim} inputs, {vn}, "
                               f"{'deterministic' if self.policy.deterministic else 'stochastic'}): "
                               f"{scen.topics.belief} -> {scen.topics.action}")

    @property
    def slow_reads(self) -> int:
        """Raw belief messages that missed the fast path (deserialised)."""
        return self.belief_codec.slow_decodes

    def _read_belief(self, msg: Any) -> tuple[np.ndarray, np.ndarray, int]:
        """(mean, variance, stamp ns) as sent (float64), by the belief codec (raw bytes or a message object).

        Raises:
            PolicyError: the codec's reason (``wrong_length``, ``non_finite``, ``bad_stamp``, ...), ``malformed``
                (raw bytes rclpy cannot deserialise).
        """
        try:
            belief, stamp, _ = self.belief_codec.decode(msg)
        except AdapterError as err:
            raise PolicyError(err.reason, str(err)) from None
        except Exception as err:  # noqa: BLE001 - bytes rclpy cannot deserialise: counted, never a crash
            raise PolicyError("malformed", f"belief: {type(err).__name__}: {err}") from None
        return np.asarray(belief.mean, np.float64), belief.variance, stamp

    def _on_belief(self, msg: Any) -> None:
        start = time.perf_counter()
        stamp = None
        try:
            mean, var, stamp = self._read_belief(msg)
            action = self.policy.act(mean, var)
            sent = self.action_codec.encode(action, stamp)   # stamp: the tick answered
        except (PolicyError, AdapterError) as err:
            self.rejected[err.reason] = self.rejected.get(err.reason, 0) + 1
            if (more := self.limit(err.reason)) is not None:
                when = "?" if stamp is None else f"{stamp // 1_000_000_000}.{stamp % 1_000_000_000:09d}"
                self.get_logger().warning(f"no action for the belief stamped {when} ({err.reason}): {err}{more}")
            return
        self.action_pub.publish(sent)
        self.answered += 1
        self.latency_us.append((time.perf_counter() - start) * 1e6)

    def run(self, executor: Any, stop: StopFlag) -> None:
        """Spin until ``stop`` is set (or rclpy shuts down)."""
        import rclpy

        while not stop and rclpy.ok(context=self.context):
            executor.spin_once(timeout_sec=0.05)

    def summary(self) -> str:
        """Counters and the belief -> action latency, for the log at exit."""
        lat = np.fromiter(self.latency_us, float) if self.latency_us else None
        timing = "" if lat is None else f"; belief -> action p50 {np.median(lat):.0f} us max {lat.max():.0f} us"
        raw = f"; deserialised (not the raw fast path) {self.slow_reads}" if self._raw else ""
        return f"f2c-policy: answered {self.answered} beliefs, rejected {self.rejected or 'none'}{timing}{raw}"


# ---------------------------------------------------------------------------------------------- command line
def build_parser(ros_argv: Sequence[str]) -> argparse.ArgumentParser:
    """``--help``: what the node does and its ROS parameters with their defaults."""
    return node_parser(
        "f2c-policy",
        "F2C latent policy node: answers every belief message with an action (SB3 PPO on the belief mean, or "
        "mean and log-variance), stamped with the belief's tick.",
        "f2c-policy --ros-args -p policy:=models/bipedal_latent_ppo.zip -p deterministic:=false",
        parameter_table, ros_argv)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``f2c-policy``; returns the exit status (2 on a configuration error)."""
    return run_node("f2c-policy", lambda ros_argv: PolicyNode(), build_parser, argv)


if __name__ == "__main__":
    sys.exit(main())
