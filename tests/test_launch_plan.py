"""The launcher's plain logic: which processes, in which order, and --drop parsing (no ROS graph); the ros2 launch
files, statically and with stand-ins for ros2 launch."""
import sys
from pathlib import Path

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


def _launch_file_names(src):
    """(executables started, LaunchConfigurations read, launch arguments declared, SIM_EXECUTABLES) of a launch
    file's source, from its syntax tree."""
    import ast

    tree = ast.parse(src)
    used, configs, declared, sim_exes = set(), set(), set(), {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and [getattr(t, "id", None) for t in node.targets] == ["SIM_EXECUTABLES"]:
            sim_exes = ast.literal_eval(node.value)
            used |= set(sim_exes.values())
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
    return used, configs, declared, sim_exes


def test_ros2_launch_file_uses_this_packages_executables_and_arguments():
    """launch/bipedal.launch.py cannot run here (no ros2 launch wheels): check it statically instead: it
    parses, every executable it starts is a console_script of setup.py, every node gets the scenario, and
    every LaunchConfiguration it reads is declared; the simulator is the scenario's sim.module: SIM_EXECUTABLES
    names each simulator module's console script (setup.py: ``exe = module:main``; f2c-sim, the generic node
    with the Bipedal default, also runs sim_bridges.sim_node), and every shipped ROS scenario's module is in it."""
    import re

    from f2c_ros.scenario import load_scenario

    from .ros_helpers import ROOT

    src = (ROOT / "launch" / "bipedal.launch.py").read_text()
    entry_points = dict(re.findall(r'"(f2c[\w-]*) = ([\w.]+):main"', (ROOT / "setup.py").read_text()))
    used, configs, declared, sim_exes = _launch_file_names(src)
    assert {"f2c-sim", "f2c-sim-sumo", "f2c-sensor", "f2c-belief", "f2c-policy", "f2c-record"} <= used, used
    assert used <= set(entry_points), used - set(entry_points)
    assert configs and configs <= declared, configs - declared
    assert src.count('parameters=[') >= 4
    for module, exe in sim_exes.items():
        assert entry_points[exe] == module or (module == "sim_bridges.sim_node" and exe == "f2c-sim"), (module, exe)
    for scen in sorted((ROOT / "config").glob("*_ros.yaml")):
        assert load_scenario(scen).sim.module in sim_exes, scen


class _Action:
    """Stand-in for every ros2 launch action: keeps its arguments."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def _load_launch_file(monkeypatch, name):
    """Import launch/NAME with stand-ins for the ros2 launch modules (the package's share directory = the
    repository root, whose config/ and launch/ are the installed ones)."""
    import importlib.util
    import types

    from .ros_helpers import ROOT

    class LaunchConfiguration:
        def __init__(self, key):
            self.key = key

        def perform(self, context):
            return context[self.key]

    stubs = {
        "ament_index_python": {}, "launch_ros": {}, "launch.events.process": {"ShutdownProcess": _Action},
        "ament_index_python.packages": {"get_package_share_directory": lambda pkg: str(ROOT)},
        "launch": {"LaunchDescription": list},
        "launch.actions": {n: type(n, (_Action,), {}) for n in (
            "DeclareLaunchArgument", "EmitEvent", "ExecuteProcess", "OpaqueFunction", "RegisterEventHandler",
            "Shutdown", "TimerAction", "IncludeLaunchDescription")},
        "launch.event_handlers": {"OnProcessExit": _Action},
        "launch.events": {"matches_action": lambda action: action},
        "launch.substitutions": {"LaunchConfiguration": LaunchConfiguration},
        "launch.launch_description_sources": {"PythonLaunchDescriptionSource": _Action},
        "launch_ros.actions": {"Node": type("Node", (_Action,), {})},
    }
    for mod, attrs in stubs.items():
        m = types.ModuleType(mod)
        m.__dict__.update(attrs)
        monkeypatch.setitem(sys.modules, mod, m)
    spec = importlib.util.spec_from_file_location(f"_launch_{name.split('.')[0]}", ROOT / "launch" / name)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _run_graph(module, **args):
    """The actions of a launch file's graph with these launch arguments (the rest at their declared defaults)."""
    desc = module.generate_launch_description()
    context = {a.args[0]: a.kwargs["default_value"] for a in desc if type(a).__name__ == "DeclareLaunchArgument"}
    context.update(args)
    graph = next(a for a in desc if type(a).__name__ == "OpaqueFunction")
    return graph.kwargs["function"](context)


def test_ros2_launch_file_starts_any_scenarios_simulator_and_sensors(monkeypatch, tmp_path):
    """bipedal.launch.py run with stand-ins for ros2 launch: scenario:= sumo_ros.yaml starts f2c-sim-sumo (the
    scenario's sim.module) and one sensor per junction, every node with the scenario; the default is Bipedal's
    f2c-sim; mode:= empty is the scenario's sim.mode; a sim.module without a console script runs as python -m."""
    from f2c_core.config_files import config_path

    mod = _load_launch_file(monkeypatch, "bipedal.launch.py")
    for scenario, sim_exe, views in (
            ("", "f2c-sim", ["angles", "angular_speeds", "hull_velocity", "contacts", "lidar"]),
            (str(config_path("sumo_ros.yaml")), "f2c-sim-sumo", [f"junction_{j}" for j in (1, 2, 5, 6)])):
        want = str(config_path("sumo_ros.yaml" if scenario else "bipedal_ros.yaml").resolve())
        actions = _run_graph(mod, scenario=scenario, record=str(tmp_path / "bag"), mode="")
        nodes = {a.kwargs["name"]: a.kwargs for a in actions if type(a).__name__ == "Node"}
        assert nodes["f2c_sim"]["executable"] == sim_exe
        sim = nodes["f2c_sim"]["parameters"][0]
        assert sim["scenario"] == want and sim["mode"] == "lockstep" and sim["episodes"] == 2
        assert sim["min_subscribers"] == len(views) + 1 and sim["min_clock_subscribers"] == 2
        assert [n["parameters"][0]["view"] for k, n in nodes.items() if k.startswith("f2c_sensor_")] == views
        assert all(n["parameters"][0]["scenario"] == want for n in nodes.values())
        assert {n["executable"] for n in nodes.values()} == {sim_exe, "f2c-sensor", "f2c-belief", "f2c-policy"}
        recorder = next(a for a in actions if type(a).__name__ == "ExecuteProcess")
        assert recorder.kwargs["cmd"][:3] == ["f2c-record", "-o", str(tmp_path / "bag")]
    sim = next(a for a in _run_graph(mod, scenario=str(config_path("sumo_ros.yaml")))
               if a.kwargs.get("name") == "f2c_sim")
    assert sim.kwargs["parameters"][0]["mode"] == "free"            # the launch argument's default
    other = mod._sim("my_sims.node", {"scenario": "s.yaml", "episodes": 2})
    assert type(other).__name__ == "ExecuteProcess"
    assert other.kwargs["cmd"] == [sys.executable, "-m", "my_sims.node", "--ros-args", "-r", "__node:=f2c_sim",
                                   "-p", "scenario:=s.yaml", "-p", "episodes:=2"]


def test_sumo_launch_file_is_the_generic_one_with_the_sumo_scenario(monkeypatch):
    """launch/sumo.launch.py = bipedal.launch.py included with scenario defaulting to the package's
    config/sumo_ros.yaml (declared before the include, so it wins over the included file's empty default)."""
    from .ros_helpers import ROOT

    used, configs, declared, _ = _launch_file_names((ROOT / "launch" / "sumo.launch.py").read_text())
    assert not used and not configs and declared == {"scenario"}
    desc = _load_launch_file(monkeypatch, "sumo.launch.py").generate_launch_description()
    assert [type(a).__name__ for a in desc] == ["DeclareLaunchArgument", "IncludeLaunchDescription"]
    assert desc[0].args == ("scenario",) and desc[0].kwargs["default_value"] == str(ROOT / "config" / "sumo_ros.yaml")
    source = desc[1].args[0]
    assert source.args == (str(ROOT / "launch" / "bipedal.launch.py"),) and Path(source.args[0]).is_file()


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
        # and, recording, until the recorder is on the topics the other nodes publish (it finds topics in rounds:
        # it once started on the belief topic 15 lockstep ticks late, and the bag lacked tick 0's beliefs)
        topics = [a.split(":=", 1)[1] for a in sim if a.startswith("recorder_topics:=")]
        if record is None:
            assert topics == [], sim
        else:
            want_topics = ["/f2c/belief", "/f2c/action"] + [f"/f2c/sensors/{v}" for v in (views or plan.views)]
            assert topics == [",".join(want_topics)], topics
