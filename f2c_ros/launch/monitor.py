"""The launcher's live status: a small rclpy node on a background thread that prints, once a second,
the sim time, the episode and its return so far, and which views the belief node currently sees (from
its /diagnostics), plus a line per finished episode (from the simulator's ``f2c_msgs/EpisodeEvent`` END:
its return and length)."""
from __future__ import annotations

import threading
import time
from pathlib import Path

from f2c_ros.scenario import load_scenario
from f2c_ros.wire.contract import ClockCodec, EpisodeCodec, RewardCodec
from f2c_ros.wire.message_types import AdapterError


class Monitor:
    def __init__(self, scenario: Path, period_s: float = 1.0):
        scen = load_scenario(scenario)
        t = scen.topics
        self.topics = {"clock": t.clock, "reward": t.reward, "episode": t.episode, "diagnostics": t.diagnostics}
        self.views = list(scen.sensors)
        self.period = period_s
        self.sim_time = 0.0
        self.episode = 0
        self.ret = 0.0
        self.present: dict[str, bool] = {}
        self.returns: list[float] = []
        self.episodes: list[dict] = []          # per finished episode: number, return, fraction missing per view
        self._diag_updates = 0                  # /diagnostics messages of the running episode ...
        self._missing = dict.fromkeys(self.views, 0)   # ... and in how many of them each view was not OK
        self.clock_codec, self.reward_codec, self.episode_codec = ClockCodec(), RewardCodec(), EpisodeCodec()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)

    # callbacks ------------------------------------------------------------------------------
    def _on_clock(self, msg) -> None:
        try:
            self.sim_time = self.clock_codec.decode(msg)[0] * 1e-9
        except AdapterError:
            pass                                # refused (counted by the codec): the status keeps the last time

    def _on_reward(self, msg) -> None:
        try:
            self.ret = self.reward_codec.decode(msg)[0].episode_return
        except AdapterError:
            pass                                # refused (counted by the codec)

    def _on_episode(self, msg) -> None:
        try:
            ev, _, _ = self.episode_codec.decode(msg)
        except AdapterError as err:
            print(f"[monitor] ignored an episode message ({err.reason}): {err}", flush=True)
            return
        if ev.kind == "start":
            self.episode = ev.index
            self._diag_updates, self._missing = 0, dict.fromkeys(self.views, 0)
        else:
            self.returns.append(float(ev.episode_return))
            n = max(self._diag_updates, 1)
            self.episodes.append({"episode": ev.index, "return": float(ev.episode_return), "steps": ev.steps,
                                  "missing": {v: c / n for v, c in self._missing.items()}})
            print(f"[monitor] episode {ev.index} finished: return {ev.episode_return:.1f} ({ev.steps} steps)",
                  flush=True)

    def _on_diagnostics(self, msg) -> None:
        seen = False
        for st in msg.status:
            for v in self.views:
                if st.name.endswith(v) or st.name == v:
                    level = st.level[0] if isinstance(st.level, (bytes, bytearray)) else int(st.level)
                    self.present[v] = level == 0  # DiagnosticStatus.OK
                    seen = True
        if seen:
            self._diag_updates += 1
            for v in self.views:
                self._missing[v] += not self.present.get(v, False)

    def summary_lines(self) -> list[str]:
        """One line per finished episode (its return and which views were missing for how much of it), then the
        mean return with every view present (no view missing more than 10 % of the episode) and, for each view
        missing for at least half of some episode, with it (missing less than half) and without it: the demo's
        "with and without lidar"."""
        out = []
        for e in self.episodes:
            gone = [f"{v} missing {100 * f:.0f} % of the time" for v, f in e["missing"].items() if f > 0]
            out.append(f"[launch] episode {e['episode']}: return {e['return']:.1f} in {e['steps']} steps "
                       f"({', '.join(gone) if gone else 'every view present'})")
        groups = {"with every view": [e for e in self.episodes if max(e["missing"].values(), default=0) <= 0.1]}
        for v in self.views:
            without = [e for e in self.episodes if e["missing"].get(v, 0) >= 0.5]
            if without:
                groups[f"with {v}"] = [e for e in self.episodes if e["missing"].get(v, 0) < 0.5]
                groups[f"without {v}"] = without
        parts = [f"{name}: {sum(e['return'] for e in eps) / len(eps):.1f} (episode{'s' if len(eps) > 1 else ''} "
                 f"{', '.join(str(e['episode']) for e in eps)})" for name, eps in groups.items() if eps]
        if parts:
            out.append("[launch] return " + "; ".join(parts))
        return out

    def status_line(self) -> str:
        views = " ".join(f"{v}:{'ok' if self.present.get(v) else '--'}" for v in self.views)
        return f"[monitor] t_sim={self.sim_time:7.2f}s episode {self.episode} return {self.ret:8.1f} | {views}"

    def _run(self) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import qos_profile_sensor_data

        ctx = rclpy.Context()
        rclpy.init(context=ctx)
        node = rclpy.create_node("f2c_launch_monitor", context=ctx)
        node.create_subscription(self.clock_codec.message_class, self.topics["clock"], self._on_clock,
                                 qos_profile_sensor_data)
        node.create_subscription(self.reward_codec.message_class, self.topics["reward"], self._on_reward, 100)
        node.create_subscription(self.episode_codec.message_class, self.topics["episode"], self._on_episode, 100)
        node.create_subscription(DiagnosticArray, self.topics["diagnostics"], self._on_diagnostics, 10)
        from rclpy.executors import SingleThreadedExecutor
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        last = time.monotonic()
        try:
            while not self._stop.is_set():
                ex.spin_once(timeout_sec=0.1)
                if time.monotonic() - last >= self.period:
                    last = time.monotonic()
                    print(self.status_line(), flush=True)
        finally:
            ex.shutdown()
            node.destroy_node()
            rclpy.shutdown(context=ctx)
