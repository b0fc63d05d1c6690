"""Helpers for tests that use a real ROS 2 graph (rclpy + Fast DDS).

Every process that starts rclpy must run inside a private network namespace with a private
/dev/shm: run the tests through ``scripts/netns.sh``. (Fast DDS discovers peers by multicast on every
interface, and DDS traffic must not leave this machine; it also moves data through shared-memory files
in /dev/shm, which a network namespace does not separate, so two runs at once could hear each other.)
:func:`require_private_netns` skips a test module when that is not the case, so a stray ``pytest`` on
the host can never put DDS traffic on a real network.

Typical use::

    ctx = start_context()                       # in-process rclpy context for the test itself
    proc = start_node("f2c_ros.bags.recorder", "-o", str(bag), "--topics", "/js")
    with MessageCollector(ctx, {"/js": JointState}) as col:
        ...
        col.wait_for({"/js": 100}, timeout=10)
    stop_node(proc)                             # SIGINT, wait, return (rc, output)
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parent.parent


def in_private_netns() -> bool:
    """True when this process sees no network interface but loopback (a private namespace).

    Reads /proc/net/dev (the network namespace of this process; /sys/class/net shows the one
    sysfs was mounted in).
    """
    try:
        lines = Path("/proc/net/dev").read_text().splitlines()[2:]
    except OSError:
        return False
    interfaces = {line.split(":", 1)[0].strip() for line in lines if ":" in line}
    return interfaces <= {"lo"}


def require_private_netns() -> None:
    """Skip the calling test module unless it runs inside ``scripts/netns.sh``."""
    if not in_private_netns():
        pytest.skip(
            "ROS graph tests must run in a private network namespace: "
            "bash scripts/netns.sh python -m pytest ...",
            allow_module_level=True,
        )


def ros_env(extra: Mapping[str, str] | None = None) -> dict[str, str]:
    """Environment for a node subprocess: this one, plus localhost discovery and the repo on the path."""
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    prefixes = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in prefixes:
        env["AMENT_PREFIX_PATH"] = os.pathsep.join([*prefixes, sys.prefix])
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    env["PYTHONUNBUFFERED"] = "1"
    env.update(extra or {})
    return env


def start_node(module: str, *args: str, env: Mapping[str, str] | None = None,
               log: Path | None = None) -> subprocess.Popen[str]:
    """Start ``python -m module args...`` in the repository root; stdout+stderr go to ``log``
    (a temporary file next to nothing when omitted) so a chatty node never blocks on a full pipe."""
    out: Any
    if log is None:
        import tempfile

        out = tempfile.TemporaryFile(mode="w+")
    else:
        out = open(log, "w+")  # noqa: SIM115 - owned by the Popen object below
    proc = subprocess.Popen(
        [sys.executable, "-m", module, *args],
        cwd=ROOT, env=ros_env(env), stdout=out, stderr=subprocess.STDOUT, text=True,
    )
    proc._f2c_log = out  # type: ignore[attr-defined]
    return proc


def node_output(proc: subprocess.Popen[str]) -> str:
    """Everything the node printed so far."""
    out = proc._f2c_log  # type: ignore[attr-defined]
    out.flush()
    out.seek(0)
    return out.read()


def wait_for_output(proc: subprocess.Popen[str], text: str, timeout: float = 10.0) -> str:
    """Wait until the node printed ``text``; raises ``TimeoutError`` (with its output) if not."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        output = node_output(proc)
        if text in output:
            return output
        if proc.poll() is not None:
            raise RuntimeError(f"node exited with {proc.returncode} before printing {text!r}:\n{output}")
        time.sleep(0.05)
    raise TimeoutError(f"node did not print {text!r} within {timeout} s:\n{node_output(proc)}")


def stop_node(proc: subprocess.Popen[str], sig: int = signal.SIGINT, timeout: float = 10.0) -> tuple[int, str]:
    """Send ``sig`` (SIGINT by default), wait for the exit, and return (returncode, output).

    Kills the process (SIGKILL, by its pid) if it does not exit within ``timeout``.
    """
    if proc.poll() is None:
        proc.send_signal(sig)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)
    return proc.returncode, node_output(proc)


def wait_until(predicate: Callable[[], bool], timeout: float = 10.0, period: float = 0.02) -> bool:
    """Poll ``predicate`` until it is true or ``timeout`` passed; returns its last value."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(period)
    return bool(predicate())


def start_context() -> Any:
    """A fresh, initialised rclpy context for the test process (signal handlers left alone)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from f2c_ros.wire.ros_env import ensure_ros_env

    ensure_ros_env()
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    return context


def wait_for_topics(node: Any, topics: Iterable[str], timeout: float = 10.0) -> bool:
    """Wait until every name in ``topics`` appears in ``node``'s view of the graph."""
    wanted = set(topics)
    return wait_until(lambda: wanted <= {name for name, _ in node.get_topic_names_and_types()}, timeout)


def wait_for_subscribers(publishers: Sequence[Any], timeout: float = 10.0, count: int = 1) -> bool:
    """Wait until every publisher has at least ``count`` matched subscriptions."""
    return wait_until(lambda: all(p.get_subscription_count() >= count for p in publishers), timeout)


class MessageCollector:
    """Subscribe to topics in a background-spun node and keep what arrives (thread safe).

    Args:
        context: rclpy context from :func:`start_context`.
        topics: Topic name -> message class.
        qos: QoS profile or depth for every subscription (reliable, keep-last 1000 by default).
        raw: Keep raw CDR bytes instead of deserialised messages.
    """

    def __init__(self, context: Any, topics: Mapping[str, type], qos: Any = None, raw: bool = False,
                 node_name: str = "test_collector") -> None:
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        self.context = context
        self.node = Node(node_name, context=context, start_parameter_services=False)
        self.messages: dict[str, list[Any]] = {t: [] for t in topics}
        self.receive_times: dict[str, list[float]] = {t: [] for t in topics}
        self._lock = threading.Lock()
        qos = qos if qos is not None else QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.subscriptions = [
            self.node.create_subscription(cls, topic, self._callback(topic), qos, raw=raw)
            for topic, cls in topics.items()
        ]
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)

    def _callback(self, topic: str) -> Callable[[Any], None]:
        def callback(msg: Any) -> None:
            with self._lock:
                self.messages[topic].append(msg)
                self.receive_times[topic].append(time.monotonic())

        return callback

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def __enter__(self) -> MessageCollector:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop spinning and destroy the node."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()

    def counts(self) -> dict[str, int]:
        """Messages received per topic so far."""
        with self._lock:
            return {t: len(v) for t, v in self.messages.items()}

    def wait_for(self, counts: Mapping[str, int], timeout: float = 10.0) -> bool:
        """Wait until at least ``counts[topic]`` messages arrived on each topic."""
        return wait_until(lambda: all(self.counts()[t] >= n for t, n in counts.items()), timeout)

    def wait_quiet(self, quiet: float = 0.3, timeout: float = 10.0) -> None:
        """Wait until nothing arrived for ``quiet`` seconds."""
        deadline = time.monotonic() + timeout
        last = self.counts()
        last_change = time.monotonic()
        while time.monotonic() < deadline and time.monotonic() - last_change < quiet:
            time.sleep(0.02)
            now = self.counts()
            if now != last:
                last, last_change = now, time.monotonic()


def random_belief(rng: Any, dim: int) -> tuple[Any, Any, int]:
    """A belief as the belief node sends it: (mean float32 [dim], variance float64 = exp of a float32 log-variance,
    stamp ns)."""
    import numpy as np

    mean = rng.normal(0, 2, dim).astype(np.float32)
    var = np.exp(rng.uniform(-8, 4, dim).astype(np.float32).astype(np.float64))
    stamp = int(rng.integers(0, 2**31 - 1)) * 1_000_000_000 + int(rng.integers(0, 1_000_000_000))
    return mean, var, stamp


def killed_view_disagreement(recorded: Any, fused: Any) -> int | None:
    """Where the bag and the belief node may disagree on a view whose sensor process was killed.

    ``recorded`` (the bag's presence of the view) and ``fused`` (the beliefs' fused flag of it) are bool per tick,
    over the same ticks. Every message but a killed publisher's final one reaches both subscribers (reliable QoS,
    the writer is alive to resend), but the final one can reach one of the recorder and the belief node and not the
    other: the process can die between its sends to them. So the two agree at every tick except, at most, the last
    tick either has the view. Asserts that, and returns that tick's index when they disagree there (else None).
    """
    import numpy as np

    recorded, fused = np.asarray(recorded, bool), np.asarray(fused, bool)
    assert recorded.shape == fused.shape, (recorded.shape, fused.shape)
    differ = np.flatnonzero(recorded != fused)
    if len(differ) == 0:
        return None
    last = int(np.flatnonzero(recorded | fused)[-1])
    assert differ.tolist() == [last], (f"bag and beliefs disagree on the killed view at ticks {differ.tolist()}, "
                                       f"not only at its final message (tick {last})")
    return last
