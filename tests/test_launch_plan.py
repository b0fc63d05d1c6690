"""The launcher's plain logic: which processes, in which order, and --drop parsing (no ROS graph)."""
import pytest

from f2c_ros.launch.plan import DEFAULT_SCENARIO, LaunchPlan, parse_timed_views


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


def test_ros2_launch_file_uses_this_packages_executables_and_arguments():
    """launch/bipedal.launch.py cannot run here (no ros2 launch wheels): check it statically instead: it
    parses, every executable it starts is a console_script of setup.py, every node gets the scenario, and
    every LaunchConfiguration it reads is declared."""
    import ast
    import re

    from .ros_helpers import ROOT

    src = (ROOT / "launch" / "bipedal.launch.py").read_text()
    tree = ast.parse(src)
    scripts = set(re.findall(r'"(f2c[\w-]*) = ', (ROOT / "setup.py").read_text()))
    used, configs, declared = set(), set(), set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            name = getattr(node.func, "id", getattr(node.func, "attr", ""))
            for kw in node.keywords:
                if kw.arg == "executable" and isinstance(kw.value, ast.Constant):
                    used.add(kw.value.value)
                if kw.arg == "cmd" and isinstance(kw.value, ast.List) and isinstance(kw.value.elts[0], ast.Constant):
                    used.add(kw.value.elts[0].value)
            if name == "LaunchConfiguration" and node.args and isinstance(node.args[0], ast.Constant):
                configs.add(node.args[0].value)
            if name == "DeclareLaunchArgument" and node.args and isinstance(node.args[0], ast.Constant):
                declared.add(node.args[0].value)
    assert {"f2c-sim", "f2c-sensor", "f2c-belief", "f2c-policy", "f2c-record"} <= used, used
    assert used <= scripts, used - scripts
    assert configs and configs <= declared, configs - declared
    assert src.count('parameters=[') >= 4



def test_the_simulator_waits_for_every_sensor_and_the_recorder(tmp_path):
    """Tick 0 waits until the observation topic has one subscriber per launched sensor, plus the recorder when
    recording (it subscribes to every topic): else the graph can start before the last sensor is up; and until
    /clock and the episode topic have the belief node (+ the recorder): else the belief node can miss tick 0
    and the episode's START (it did once in CI: 70 of 71 ticks, no reset, the return off by 0.03)."""
    for record, views, want in ((None, None, 5), (tmp_path / "bag", None, 6), (tmp_path / "bag", ["lidar"], 2)):
        plan = LaunchPlan.from_scenario(DEFAULT_SCENARIO, record=record)
        if views is not None:
            plan.views = views
        sim = next(p for p in plan.processes() if p.name == "sim").argv
        assert f"min_subscribers:={want}" in sim, sim
        assert f"min_clock_subscribers:={2 if record else 1}" in sim, sim   # the belief node (+ the recorder)
