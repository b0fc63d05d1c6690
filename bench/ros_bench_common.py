"""Shared pieces of the ROS 2 benchmarks (``bench_ros_latency.py``, ``bench_recorder.py``) and the small
child processes they start.

Every process here creates an rclpy context, so the benchmarks run ONLY inside the private network
namespace of ``scripts/netns.sh`` (loopback only, private ``/dev/shm``, LOCALHOST discovery); the children
inherit it. :func:`require_private_netns` refuses to run anywhere else.

Child roles (started by the benchmarks; runnable by hand inside ``scripts/netns.sh`` for debugging)::

    python bench/ros_bench_common.py chain-pub --topic /bench/chain/a --rate 50    # commands on stdin
    python bench/ros_bench_common.py relay --src /bench/chain/a --dst /bench/chain/b --executor events
    python bench/ros_bench_common.py rate-pub --topic /bench/rec/t --rate 5000 --duration 5 --msg floats8
    python bench/ros_bench_common.py raw-count --topic /bench/rec/t --executor events

MessageInfo: rclpy (Jazzy, 7.1.6 here) passes ``(msg, info)`` to a subscription callback that takes two
arguments (``Subscription.CallbackType.WithMessageInfo``; ``info`` is a dict with ``source_timestamp`` and
``received_timestamp`` in ns since the epoch, ``publication_sequence_number``). The SingleThreadedExecutor
unpacks the pair, but the EventsExecutor of the 7.1.6 wheels calls ``callback(msg_info)`` with the tuple as
ONE argument, so a two-argument callback fails there (``SystemError: null argument to internal routine``,
seen here). :func:`create_info_subscription` works with both: a ``*args`` callback, marked
``WithMessageInfo`` by hand, that accepts either form.
"""
from __future__ import annotations

import argparse
import json
import os
import queue
import signal
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
OUT_DIR = ROOT / "bench" / "out"
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

NS = 1_000_000_000
CLK_TCK = os.sysconf("SC_CLK_TCK")


# ---------------------------------------------------------------------------------------------- environment
def run_main(main: Callable[[], int], prog: str) -> int:
    """``main()`` with Ctrl-C reported as exit status 130 (a benchmark stops its children before that)."""
    try:
        return main()
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; every child process was stopped", file=sys.stderr)
        return 130


def in_private_netns() -> bool:
    """True when this process sees no network interface but loopback (inside ``scripts/netns.sh``)."""
    try:
        lines = Path("/proc/net/dev").read_text().splitlines()[2:]
    except OSError:
        return False
    return {line.split(":", 1)[0].strip() for line in lines if ":" in line} <= {"lo"}


def require_private_netns(prog: str) -> None:
    """Exit (status 2) unless running in a private network namespace: DDS traffic must stay sealed off."""
    if not in_private_netns():
        print(f"{prog}: error: run inside the private network namespace: bash scripts/netns.sh python {prog} ...",
              file=sys.stderr)
        sys.exit(2)


def child_env() -> dict[str, str]:
    """Environment for child processes: this one + LOCALHOST discovery, the venv's ament prefix, the repo."""
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    prefixes = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in prefixes:
        env["AMENT_PREFIX_PATH"] = os.pathsep.join([*prefixes, sys.prefix])
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    env["PYTHONUNBUFFERED"] = "1"
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        env.setdefault(var, "1")
    return env


def machine_info() -> dict[str, Any]:
    """CPU count and load average (the numbers mean little on a busy machine: record how busy it was)."""
    try:
        load = [float(x) for x in Path("/proc/loadavg").read_text().split()[:3]]
    except OSError:
        load = []
    return {"cpus": os.cpu_count(), "loadavg": load, "time": time.strftime("%Y-%m-%d %H:%M:%S")}


# ---------------------------------------------------------------------------------------------- child processes
class Child:
    """One child process (``python ...``), its output in a log file (or a line queue with ``pipe=True``).

    Args:
        name: Short name (log file ``<log_dir>/<name>.log``).
        argv: Arguments after ``python``.
        log_dir: Where the log goes.
        pipe: Keep stdin/stdout as pipes: :meth:`send` writes a line, :meth:`expect` waits for one
            (lines are also copied to the log).
    """

    def __init__(self, name: str, argv: Sequence[str], log_dir: Path, pipe: bool = False) -> None:
        self.name = name
        self.argv = [sys.executable, *argv]
        self.log_path = Path(log_dir) / f"{name}.log"
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self._log: IO[str] = open(self.log_path, "w+")  # noqa: SIM115 - closed in stop()
        self.lines: queue.Queue[str] = queue.Queue()
        self.proc = subprocess.Popen(
            self.argv, cwd=ROOT, env=child_env(), text=True, bufsize=1,
            stdin=subprocess.PIPE if pipe else subprocess.DEVNULL,
            stdout=subprocess.PIPE if pipe else self._log, stderr=subprocess.STDOUT)
        self._reader: threading.Thread | None = None
        if pipe:
            self._reader = threading.Thread(target=self._read, daemon=True)
            self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self._log.write(line)
            self._log.flush()
            self.lines.put(line.rstrip("\n"))

    @property
    def pid(self) -> int:
        """Process id (the venv's re-exec keeps it: ``os.execve``)."""
        return self.proc.pid

    def alive(self) -> bool:
        """Whether the process still runs."""
        return self.proc.poll() is None

    def send(self, line: str) -> None:
        """Write one command line to the child's stdin (``pipe=True`` only)."""
        assert self.proc.stdin is not None
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def expect(self, prefix: str, timeout: float, idle: Callable[[], None] | None = None) -> str:
        """Wait for an output line starting with ``prefix`` (``pipe=True`` only); ``idle()`` runs while waiting
        (e.g. spinning an executor). Raises ``RuntimeError`` on timeout or exit, with the output's tail."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=0.0 if idle else 0.05)
            except queue.Empty:
                if not self.alive() and self.lines.empty():
                    break
                if idle:
                    idle()
                continue
            if line.startswith(prefix):
                return line
        raise RuntimeError(f"{self.name} did not print {prefix!r} within {timeout} s "
                           f"(alive: {self.alive()}):\n{self.tail()}")

    def output(self) -> str:
        """Everything written to the log so far."""
        self._log.flush()
        return self.log_path.read_text(errors="replace")

    def tail(self, n: int = 30) -> str:
        """The last ``n`` lines of output."""
        return "\n".join(self.output().splitlines()[-n:])

    def cpu_seconds(self) -> float | None:
        """CPU time (user + system, all threads) so far, from /proc; None once the process is gone."""
        return cpu_seconds(self.pid) if self.alive() else None

    def stop(self, timeout: float = 10.0) -> int | None:
        """SIGINT, wait up to ``timeout`` s, then SIGKILL (this child's pid only). Returns the exit code."""
        if self.proc.stdin is not None:  # a piped child reading commands ends at EOF
            try:
                self.proc.stdin.close()
            except OSError:
                pass
        if self.alive():
            try:
                self.proc.send_signal(signal.SIGINT)
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        if self._reader is not None:
            self._reader.join(timeout=2)
        for stream in (self.proc.stdin, self.proc.stdout):
            if stream is not None:
                try:
                    stream.close()
                except OSError:
                    pass
        self._log.flush()
        return self.proc.returncode


class Children:
    """The benchmark's children; :meth:`stop_all` (also on ``with`` exit) stops them newest first."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = Path(log_dir)
        self.items: list[Child] = []

    def start(self, name: str, argv: Sequence[str], pipe: bool = False) -> Child:
        """Start a child (see :class:`Child`)."""
        child = Child(name, argv, self.log_dir, pipe=pipe)
        self.items.append(child)
        return child

    def check_alive(self) -> None:
        """Raise ``RuntimeError`` (with its output) if a child has exited."""
        for c in self.items:
            if not c.alive():
                raise RuntimeError(f"{c.name} exited with {c.proc.returncode}:\n{c.tail()}")

    def stop_all(self, timeout: float = 10.0) -> dict[str, int | None]:
        """Stop every child still running (SIGINT, then SIGKILL); returns the exit codes by name."""
        codes = {}
        for c in reversed(self.items):
            codes[c.name] = c.stop(timeout)
        return codes

    def __enter__(self) -> Children:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_all()


def cpu_seconds(pid: int) -> float | None:
    """utime + stime of a process (all its threads) in seconds, from ``/proc/<pid>/stat``."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat[stat.rindex(")") + 2:].split()  # after "pid (comm) ": field 3 (state) is fields[0]
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def install_stop_signals() -> None:
    """SIGINT raises KeyboardInterrupt and SIGTERM SystemExit in the main thread, so ``finally`` blocks stop
    the children. Call again after creating an EventsExecutor (it installs signal handling of its own)."""
    signal.signal(signal.SIGINT, signal.default_int_handler)

    def _term(signum: int, _frame: Any) -> None:
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGTERM, _term)


# ---------------------------------------------------------------------------------------------- statistics
def stats_ms(values_ms: Iterable[float]) -> dict[str, float | int | None]:
    """n, p50, p90, p99, max, mean of latencies in ms (None values when empty)."""
    x = np.asarray(list(values_ms), dtype=float)
    if x.size == 0:
        return {"n": 0, "p50": None, "p90": None, "p99": None, "max": None, "mean": None}
    p50, p90, p99 = np.percentile(x, [50, 90, 99])
    return {"n": int(x.size), "p50": float(p50), "p90": float(p90), "p99": float(p99), "max": float(x.max()),
            "mean": float(x.mean())}


def fmt(x: float | int | None, digits: int = 3) -> str:
    """A number for a table (``-`` for None)."""
    if x is None:
        return "-"
    if isinstance(x, int):
        return str(x)
    return f"{x:.{digits}f}"


def print_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    """A plain-text (Markdown-compatible) table."""
    cells = [[str(h) for h in headers]] + [[str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    line = lambda r: "| " + " | ".join(c.rjust(w) for c, w in zip(r, widths)) + " |"  # noqa: E731
    print(line(cells[0]))
    print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for r in cells[1:]:
        print(line(r))


def save_json(path: Path, data: Any) -> None:
    """Write ``data`` as indented JSON (creating the folder)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2, default=float) + "\n")


# ---------------------------------------------------------------------------------------------- rclpy helpers
def init_rclpy() -> Any:
    """``rclpy.init`` without rclpy's signal handlers (ours stop the children); returns the rclpy module."""
    from f2c_ros.wire.ros_env import ensure_ros_env

    ensure_ros_env()
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    return rclpy


def make_executor(kind: str) -> Any:
    """``events`` (EventsExecutor) or ``single`` (SingleThreadedExecutor), as the F2C nodes choose it."""
    from f2c_ros.runtime import make_executor as _make

    executor = _make(kind)
    return executor


def reliable_qos(depth: int) -> Any:
    """Reliable, volatile, keep-last ``depth``."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(depth), reliability=ReliabilityPolicy.RELIABLE)


def create_info_subscription(node: Any, msg_type: type, topic: str, callback: Callable[[Any, dict], None],
                             qos: Any, raw: bool = False) -> Any:
    """A subscription whose ``callback(msg, info)`` gets rclpy's MessageInfo dict, with either executor
    (see the module docstring for the EventsExecutor quirk this works around)."""
    from rclpy.subscription import Subscription

    def adapter(*args: Any) -> None:
        if len(args) == 1:  # EventsExecutor: the (msg, info) tuple as one argument
            args = args[0]
        callback(args[0], args[1])

    sub = node.create_subscription(msg_type, topic, adapter, qos, raw=raw)
    sub._callback_type = Subscription.CallbackType.WithMessageInfo  # the *args callback binds as MessageOnly
    return sub


_STAMP = struct.Struct("<iI")


def header_stamp_ns(cdr: bytes) -> int | None:
    """``header.stamp`` in ns of a serialized message that STARTS with a std_msgs/Header (JointState,
    TwistStamped, LaserScan, Image, ...): the 4-byte CDR encapsulation, then sec (int32), nanosec (uint32).
    None for a big-endian or too short buffer."""
    if len(cdr) < 12 or cdr[1] != 1:  # 0x0001 = CDR little endian
        return None
    sec, nsec = _STAMP.unpack_from(cdr, 4)
    return sec * NS + nsec


def spin_until(executor: Any, predicate: Callable[[], bool], timeout: float, period: float = 0.05) -> bool:
    """Spin ``executor`` until ``predicate()`` is true or ``timeout`` passed; returns the last value."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=period)
    return bool(predicate())


def spin_for(executor: Any, seconds: float, period: float = 0.02) -> None:
    """Keep spinning ``executor`` for ``seconds``."""
    end = time.monotonic() + seconds
    while (left := end - time.monotonic()) > 0:
        executor.spin_once(timeout_sec=min(period, left))


def wait_for_matches(publishers: Sequence[Any], count: int, timeout: float) -> bool:
    """Wait (sleeping; a bare publisher needs no spinning) until every publisher has ``count`` subscribers."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if all(p.get_subscription_count() >= count for p in publishers):
            return True
        time.sleep(0.02)
    return all(p.get_subscription_count() >= count for p in publishers)


# ---------------------------------------------------------------------------------------------- child roles
class _Stop:
    """SIGINT/SIGTERM set a flag (polled by the spin loops)."""

    def __init__(self) -> None:
        self.set = False
        self.install()

    def install(self) -> None:
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, self._handle)

    def _handle(self, _signum: int, _frame: Any) -> None:
        self.set = True


def _joint_state(n: int = 5) -> Any:
    from sensor_msgs.msg import JointState

    return JointState(name=[f"j{i}" for i in range(n)], position=[0.0] * n)


def role_chain_pub(args: argparse.Namespace) -> int:
    """The bare chain's source: JointState (5 joints) at ``--rate`` Hz, free-running on its own clock, in
    bursts commanded on stdin (``run K`` publishes K messages, then prints ``DONE K``; ``quit`` exits).
    ``header.stamp`` = the wall time (``time.time_ns``) just before ``publish``; position[0] = a counter."""
    stop = _Stop()
    rclpy = init_rclpy()
    stop.install()
    node = rclpy.create_node("bench_chain_pub", start_parameter_services=False)
    pub = node.create_publisher(type(_joint_state()), args.topic, reliable_qos(args.depth))
    msg = _joint_state()
    ok = wait_for_matches([pub], args.min_subs, args.wait)
    print(f"READY matched {pub.get_subscription_count()} subscribers" + ("" if ok else " (timeout)"), flush=True)
    period = 1.0 / args.rate
    seq = 0
    for line in sys.stdin:
        cmd = line.split()
        if not cmd or stop.set:
            break
        if cmd[0] == "quit":
            break
        if cmd[0] != "run":
            continue
        k = int(cmd[1])
        t0 = time.monotonic() + period
        for i in range(k):
            if stop.set:
                break
            while (left := t0 + i * period - time.monotonic()) > 0:
                time.sleep(left)
            seq += 1
            msg.position[0] = float(seq)
            now = time.time_ns()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, NS)
            pub.publish(msg)
        print(f"DONE {k}", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def role_relay(args: argparse.Namespace) -> int:
    """The bare chain's middle hop: republishes every JointState from ``--src`` on ``--dst`` on receipt
    (deserialized, like a real node), with the chosen executor."""
    stop = _Stop()
    rclpy = init_rclpy()
    node = rclpy.create_node("bench_relay", start_parameter_services=False)
    from sensor_msgs.msg import JointState

    pub = node.create_publisher(JointState, args.dst, reliable_qos(args.depth))
    count = [0]

    def on_msg(msg: Any) -> None:
        pub.publish(msg)
        count[0] += 1

    node.create_subscription(JointState, args.src, on_msg, reliable_qos(args.depth))
    executor = make_executor(args.executor)
    executor.add_node(node)
    stop.install()
    print(f"READY relay {args.src} -> {args.dst} with {type(executor).__name__}", flush=True)
    while not stop.set and rclpy.ok():
        executor.spin_once(timeout_sec=0.1)
    print(f"relayed {count[0]}", flush=True)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _rate_message(kind: str) -> tuple[Any, Callable[[Any, int], None]]:
    """A message of ``kind`` and a function that stamps/numbers it for the i-th publication."""
    if kind == "floats8":
        from std_msgs.msg import Float32MultiArray

        msg = Float32MultiArray(data=[0.0] * 8)

        def number(m: Any, i: int) -> None:
            m.data[0] = float(i)

        return msg, number
    if kind == "viewstate":                # the project's own view message (the Bipedal contacts' type)
        from f2c_msgs.msg import ViewState

        msg = ViewState(names=[f"v{i}" for i in range(8)], data=[0.0] * 8)
        msg.header.frame_id = "contacts"

        def number_vs(m: Any, i: int) -> None:
            m.data[0] = float(i)
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(time.time_ns(), NS)

        return msg, number_vs
    if kind == "belief":                   # the belief node's message (D = 24 over the 5 Bipedal views)
        from f2c_ros.wire import adapters

        msg = adapters.belief_to_msg(np.zeros(24, np.float32), np.ones(24), 0,
                                     views=["angles", "angular_speeds", "hull_velocity", "contacts", "lidar"],
                                     fused=[True] * 5, frame_id="bipedal")

        def number_belief(m: Any, i: int) -> None:
            m.tick = i
            m.mean[0] = float(i)
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(time.time_ns(), NS)

        return msg, number_belief
    if kind == "jointstate":
        msg = _joint_state()

        def number_js(m: Any, i: int) -> None:
            m.position[0] = float(i)
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(time.time_ns(), NS)

        return msg, number_js
    if kind == "image84":
        from sensor_msgs.msg import Image

        pixels = np.random.default_rng(0).integers(0, 256, size=84 * 84 * 3, dtype=np.uint8)
        msg = Image(height=84, width=84, encoding="rgb8", is_bigendian=0, step=84 * 3, data=pixels.tobytes())

        def number_img(m: Any, i: int) -> None:
            m.header.frame_id = f"cam {i}"
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(time.time_ns(), NS)

        return msg, number_img
    raise ValueError(f"unknown message kind {kind!r}")


def role_rate_pub(args: argparse.Namespace) -> int:
    """Publish ``--msg`` messages at ``--rate`` per second for ``--duration`` s (reliable, keep-last ``--depth``)
    once ``--min-subs`` subscribers matched; then wait until all are acknowledged and print
    ``PUBLISHED <n> <seconds> <achieved rate> <acked>``. Publishes in small bursts to hold the average rate."""
    stop = _Stop()
    rclpy = init_rclpy()
    stop.install()
    node = rclpy.create_node(f"bench_rate_pub_{os.getpid()}", start_parameter_services=False)
    msg, number = _rate_message(args.msg)
    pub = node.create_publisher(type(msg), args.topic, reliable_qos(args.depth))
    if not wait_for_matches([pub], args.min_subs, args.wait):
        print(f"ERROR no subscriber matched within {args.wait} s", flush=True)
        return 3
    print(f"MATCHED {pub.get_subscription_count()}", flush=True)
    time.sleep(args.settle)
    total = int(round(args.rate * args.duration))
    sent = 0
    t0 = time.monotonic()
    while sent < total and not stop.set:
        due = min(total, int((time.monotonic() - t0) * args.rate) + 1)
        while sent < due:
            number(msg, sent)
            pub.publish(msg)
            sent += 1
        time.sleep(max(0.0, min(0.0005, t0 + sent / args.rate - time.monotonic())))
    elapsed = time.monotonic() - t0
    from rclpy.duration import Duration

    acked = pub.wait_for_all_acked(Duration(seconds=args.ack_timeout))
    print(f"PUBLISHED {sent} {elapsed:.4f} {sent / max(elapsed, 1e-9):.1f} {int(bool(acked))}", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def role_raw_count(args: argparse.Namespace) -> int:
    """A bare subscriber: raw (CDR bytes, no deserialization), reliable keep-last ``--depth``, the chosen
    executor, a callback that only counts. On SIGINT prints ``RECEIVED <n>``."""
    stop = _Stop()
    rclpy = init_rclpy()
    node = rclpy.create_node(f"bench_raw_count_{os.getpid()}", start_parameter_services=False)
    from f2c_ros.wire.ros_env import get_message_class

    count = [0]

    def on_msg(_data: bytes) -> None:
        count[0] += 1

    node.create_subscription(get_message_class(args.type), args.topic, on_msg, reliable_qos(args.depth), raw=True)
    executor = make_executor(args.executor)
    executor.add_node(node)
    stop.install()
    print(f"READY raw-count {args.topic} with {type(executor).__name__}", flush=True)
    while not stop.set and rclpy.ok():
        executor.spin_once(timeout_sec=0.05)
    # drain what is still queued
    last, quiet_since = count[0], time.monotonic()
    while time.monotonic() - quiet_since < 0.2 and rclpy.ok():
        executor.spin_once(timeout_sec=0.02)
        if count[0] != last:
            last, quiet_since = count[0], time.monotonic()
    print(f"RECEIVED {count[0]}", flush=True)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def build_parser() -> argparse.ArgumentParser:
    """Command line of the child roles."""
    p = argparse.ArgumentParser(prog="ros_bench_common.py", description="Child processes of the ROS 2 benchmarks "
                                "(run inside bash scripts/netns.sh).")
    sub = p.add_subparsers(dest="role", required=True)
    a = sub.add_parser("chain-pub", help=role_chain_pub.__doc__)
    a.add_argument("--topic", required=True)
    a.add_argument("--rate", type=float, default=50.0)
    a.add_argument("--depth", type=int, default=100)
    a.add_argument("--min-subs", type=int, default=1)
    a.add_argument("--wait", type=float, default=30.0, help="seconds to wait for the subscribers")
    a = sub.add_parser("relay", help=role_relay.__doc__)
    a.add_argument("--src", required=True)
    a.add_argument("--dst", required=True)
    a.add_argument("--depth", type=int, default=100)
    a.add_argument("--executor", choices=["events", "single"], default="events")
    a = sub.add_parser("rate-pub", help=role_rate_pub.__doc__)
    a.add_argument("--topic", required=True)
    a.add_argument("--msg", choices=["floats8", "jointstate", "viewstate", "belief", "image84"], default="floats8")
    a.add_argument("--rate", type=float, required=True)
    a.add_argument("--duration", type=float, required=True)
    a.add_argument("--depth", type=int, default=1000)
    a.add_argument("--min-subs", type=int, default=1)
    a.add_argument("--wait", type=float, default=30.0)
    a.add_argument("--settle", type=float, default=0.5, help="seconds between the match and the first message")
    a.add_argument("--ack-timeout", type=float, default=10.0)
    a = sub.add_parser("raw-count", help=role_raw_count.__doc__)
    a.add_argument("--topic", required=True)
    a.add_argument("--type", default="std_msgs/msg/Float32MultiArray")
    a.add_argument("--depth", type=int, default=1000)
    a.add_argument("--executor", choices=["events", "single"], default="events")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run one child role."""
    args = build_parser().parse_args(argv)
    require_private_netns("bench/ros_bench_common.py")
    roles = {"chain-pub": role_chain_pub, "relay": role_relay, "rate-pub": role_rate_pub, "raw-count": role_raw_count}
    return roles[args.role](args)


if __name__ == "__main__":
    sys.exit(main())
