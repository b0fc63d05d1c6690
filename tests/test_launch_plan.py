"""The launcher's plain logic: which processes, in which order, and --drop parsing (no ROS graph)."""
import pytest

from f2c_ros.launch import DEFAULT_SCENARIO, LaunchPlan, parse_timed_views


def test_plan_starts_recorder_first_and_sim_last(tmp_path):
    plan = LaunchPlan.from_scenario(DEFAULT_SCENARIO, episodes=2, record=tmp_path / "bag", pattern="random_k:2", seed=3)
    names = [p.name for p in plan.processes()]
    assert names[0] == "recorder" and names[-1] == "sim"
    assert {f"sensor:{v}" for v in ["angles", "angular_speeds", "hull_velocity", "contacts", "lidar"]} <= set(names)
    sim = plan.processes()[-1].argv
    assert "episodes:=2" in sim and "seed:=3" in sim
    lidar = next(p for p in plan.processes() if p.name == "sensor:lidar").argv
    assert "view:=lidar" in lidar and "pattern:=random_k:2" in lidar and "pattern_seed:=3" in lidar


def test_timed_views_parse_and_fail_clearly():
    views = ["angles", "lidar"]
    assert parse_timed_views(["lidar@12.5"], views, "--drop")[0].seconds == 12.5
    for bad, msg in [("lidar", "VIEW@SECONDS"), ("sonar@3", "unknown view"), ("lidar@x", "not a number"),
                     ("lidar@-1", ">= 0")]:
        with pytest.raises(ValueError, match=msg):
            parse_timed_views([bad], views, "--drop")


def test_f2c_cli_lists_ros_commands(capsys):
    from f2c_ros.cli import main
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert "launch" in out and "record" in out and "train" in out


def test_fused_policy_runs_in_the_belief_node():
    plan = LaunchPlan.from_scenario(DEFAULT_SCENARIO, policy="models/x.zip", fused_policy=True)
    names = [p.name for p in plan.processes()]
    assert "policy" not in names
    belief = next(p for p in plan.processes() if p.name == "belief").argv
    assert any(a.startswith("policy:=") and a.endswith("models/x.zip") for a in belief)
