"""The launcher's episode summary (f2c_ros/launch_monitor.py), driven without a ROS graph."""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

from f2c_ros.launch_monitor import Monitor

SCENARIO = Path(__file__).resolve().parent.parent / "config" / "bipedal_ros.yaml"


def _diag(mon: Monitor, missing: set[str]) -> None:
    mon._on_diagnostics(SimpleNamespace(status=[SimpleNamespace(name=f"f2c_belief: {v}", level=bytes([1 if v in missing
                                                                                                      else 0]))
                                                for v in mon.views]))


def test_summary_says_which_views_each_episode_missed() -> None:
    mon = Monitor(SCENARIO)
    mon._on_episode(SimpleNamespace(frame_id="start 0"))
    for missing in (set(), set(), set(), {"lidar"}):
        _diag(mon, missing)
    mon._on_episode(SimpleNamespace(frame_id="end 0 281.5"))
    mon._on_episode(SimpleNamespace(frame_id="start 1"))
    for _ in range(5):
        _diag(mon, {"lidar"})
    mon._on_episode(SimpleNamespace(frame_id="end 1 240.25"))
    mon._on_episode(SimpleNamespace(frame_id="start 2"))
    _diag(mon, set())
    mon._on_episode(SimpleNamespace(frame_id="end 2 12"))
    assert mon.summary_lines() == ["[launch] episode 0: return 281.5 (lidar missing 25 % of the time)",
                                   "[launch] episode 1: return 240.2 (lidar missing 100 % of the time)",
                                   "[launch] episode 2: return 12.0 (every view present)"]
    assert mon.returns == [281.5, 240.25, 12.0]
