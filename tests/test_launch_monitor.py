"""The launcher's episode summary (f2c_ros/launch/monitor.py), driven without a ROS graph."""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

from f2c_ros.launch.monitor import Monitor
from f2c_ros.wire import adapters

SCENARIO = Path(__file__).resolve().parent.parent / "config" / "bipedal_ros.yaml"


def _diag(mon: Monitor, missing: set[str]) -> None:
    mon._on_diagnostics(SimpleNamespace(status=[SimpleNamespace(name=f"f2c_belief: {v}", level=bytes([1 if v in missing
                                                                                                      else 0]))
                                                for v in mon.views]))


def _start(mon: Monitor, index: int) -> None:
    mon._on_episode(adapters.episode_to_msg(adapters.EpisodeEvent("start", index, 0)))


def _end(mon: Monitor, index: int, ret: float, steps: int) -> None:
    mon._on_episode(adapters.episode_to_msg(adapters.EpisodeEvent("end", index, 0, ret, steps)))


def test_summary_says_which_views_each_episode_missed(capsys) -> None:
    mon = Monitor(SCENARIO)
    _start(mon, 0)
    for missing in (set(), set(), set(), {"lidar"}):
        _diag(mon, missing)
    _end(mon, 0, 281.5, 1600)
    _start(mon, 1)
    assert mon.episode == 1
    for _ in range(5):
        _diag(mon, {"lidar"})
    _end(mon, 1, 240.25, 1288)
    _start(mon, 2)
    _diag(mon, set())
    _end(mon, 2, 12, 33)
    assert mon.summary_lines() == ["[launch] episode 0: return 281.5 in 1600 steps (lidar missing 25 % of the time)",
                                   "[launch] episode 1: return 240.2 in 1288 steps (lidar missing 100 % of the time)",
                                   "[launch] episode 2: return 12.0 in 33 steps (every view present)",
                                   "[launch] return with every view: 12.0 (episode 2); with lidar: 146.8 "
                                   "(episodes 0, 2); without lidar: 240.2 (episode 1)"]
    assert mon.returns == [281.5, 240.25, 12.0]
    assert "[monitor] episode 1 finished: return 240.2 (1288 steps)" in capsys.readouterr().out


def test_a_malformed_episode_event_is_ignored(capsys) -> None:
    mon = Monitor(SCENARIO)
    cls = adapters.get_message_class(adapters.EPISODE_EVENT)
    mon._on_episode(cls(kind=9, episode=4))
    mon._on_episode(cls(kind=cls.END, episode=4, episode_return=float("nan"), steps=3))
    assert mon.episodes == [] and mon.episode == 0
    out = capsys.readouterr().out
    assert "ignored an episode message (bad_kind)" in out and "(non_finite)" in out
