"""``f2c launch``: start a scenario's ROS 2 graph as separate processes, supervise it, report live.

    f2c launch config/bipedal_ros.yaml --episodes 2 --drop lidar@20 --record bags/run1
    f2c launch --scenario sumo --model M --policy P --drop junction_2@600    # config/sumo_ros.yaml
    f2c launch --scenario metaworld --model M --policy P --sim-param task:=hammer-v3   # config/metaworld_ros.yaml

Processes (one each): the simulator, one sensor per view, the belief node, the policy node and, with
``--record``, the recorder (started first, so it discovers every topic). The simulator is the scenario's
``sim.module`` (``python -m MODULE``: ``sim_bridges.bipedal.node``, ``sim_bridges.sumo.node``,
``sim_bridges.metaworld.node``; by default ``sim_bridges.sim_node``, which runs the views YAML's gymnasium env);
a camera's sensor reads the simulator's ground-truth frames of its view. ``--drop VIEW@SECONDS`` stops
that sensor process (SIGINT) when the simulator's clock reaches SECONDS of sim time, ``--restore
VIEW@SECONDS`` starts it again (with --no-monitor: wall seconds after the simulator started).
The launcher's own small rclpy node prints a status line every second
(sim time, episode, return so far, which views the belief node sees) and each finished episode's return.
When the simulator has run its episodes everything is stopped cleanly (the recorder last), and with
``--record`` a plot of the run is written next to the bag (:mod:`f2c_ros.launch.run_plot`).

Discovery defaults to localhost (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) unless already set.
The plain logic (:class:`LaunchPlan`, :func:`parse_timed_views`) needs no ROS graph.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import yaml

from f2c_core.config_files import config_path, config_search_path
from f2c_core.errors import UserError, require_paths, run_command

DEFAULT_SCENARIO = config_path("bipedal_ros.yaml")
SCENARIO_SUFFIX = "_ros.yaml"
"""``--scenario NAME`` is the config file ``NAME_ros.yaml``."""


class LaunchError(UserError, ValueError):
    """Bad ``f2c launch`` input (a timed view, a scenario file, an existing bag directory)."""


@dataclass(frozen=True)
class ProcessSpec:
    name: str
    argv: list[str]


@dataclass(frozen=True)
class TimedView:
    view: str
    seconds: float


def parse_timed_views(items: Sequence[str], views: Sequence[str], flag: str) -> list[TimedView]:
    """``["lidar@20", ...]`` -> TimedView list; unknown views or bad times fail naming the problem."""
    out = []
    for item in items:
        name, sep, t = item.partition("@")
        if not sep:
            raise LaunchError(f"{flag} {item!r}: expected VIEW@SECONDS, e.g. lidar@20")
        if name not in views:
            raise LaunchError(f"{flag} {item!r}: unknown view {name!r}; views: {list(views)}")
        try:
            seconds = float(t)
        except ValueError:
            raise LaunchError(f"{flag} {item!r}: {t!r} is not a number of seconds") from None
        if seconds < 0:
            raise LaunchError(f"{flag} {item!r}: seconds must be >= 0")
        out.append(TimedView(name, seconds))
    return out


@dataclass
class LaunchPlan:
    """Which processes to start, in which order, with which arguments (no ROS needed)."""

    scenario: Path
    views: list[str]
    episodes: int = 1
    mode: str | None = None
    seed: int | None = None
    model: str | None = None
    policy: str | None = None
    pattern: str | None = None
    record: Path | None = None
    extra_sim: list[str] = field(default_factory=list)
    extra_belief: list[str] = field(default_factory=list)
    """Extra ``-p NAME:=VALUE`` arguments of the belief node."""
    extra_sensor: dict[str, list[str]] = field(default_factory=dict)
    """Per view, extra ``-p NAME:=VALUE`` arguments of its sensor (e.g. an injected ``fault``)."""
    fused_policy: bool = False
    sim_module: str = "sim_bridges.sim_node"
    """The simulator node's module (the scenario's ``sim.module``)."""
    image_views: list[str] = field(default_factory=list)
    """The views that are images (cameras): their sensors read the simulator's ground-truth frames of the view
    (``topics.camera/<view>``), not the observation."""
    monitor: bool = False
    """The launcher's monitor node runs (:func:`run` sets it): it subscribes to /clock and the episode topic too."""

    @classmethod
    def from_scenario(cls, scenario: str | Path, **kw) -> LaunchPlan:
        """The plan of a scenario file: its views (``sensors``) and its simulator (``sim.module``, validated by
        :func:`f2c_ros.scenario.load_scenario`)."""
        path = Path(scenario).resolve()
        if not path.is_file():
            raise LaunchError(f"{scenario}: no such scenario file")
        try:
            with open(path) as f:
                doc = yaml.safe_load(f)
        except yaml.YAMLError as e:
            raise LaunchError(f"{path}: not a YAML file ({type(e).__name__})") from e
        if not isinstance(doc, dict) or "sensors" not in doc:
            raise LaunchError(f"{path}: not a scenario file (no 'sensors' block)")
        from f2c_ros.scenario import load_scenario

        scen = load_scenario(path)
        return cls(scenario=path, views=scen.view_names, sim_module=scen.sim.module,
                   image_views=[v.name for v in scen.views if v.kind == "image"], **kw)

    def processes(self) -> list[ProcessSpec]:
        py = [sys.executable, "-m"]
        sc = ["-p", f"scenario:={self.scenario}"]
        procs: list[ProcessSpec] = []
        if self.record is not None:
            procs.append(ProcessSpec("recorder", py + ["f2c_ros.bags.recorder", "-o", str(self.record), "--all"]))
        belief = py + ["f2c_ros.nodes.belief_node", "--ros-args"] + sc
        if self.model:
            belief += ["-p", f"model:={Path(self.model).resolve()}"]
        if self.fused_policy:
            belief += ["-p", f"policy:={Path(self.policy_path()).resolve()}"]
        procs.append(ProcessSpec("belief", belief + self.extra_belief))
        if not self.fused_policy:
            policy = py + ["f2c_ros.nodes.policy_node", "--ros-args"] + sc
            if self.policy:
                policy += ["-p", f"policy:={Path(self.policy).resolve()}"]
            procs.append(ProcessSpec("policy", policy))
        for v in self.views:
            procs.append(ProcessSpec(f"sensor:{v}", self.sensor_argv(v)))
        sim = py + [self.sim_module, "--ros-args"] + sc + ["-p", f"episodes:={self.episodes}"]
        # tick 0 waits for every launched sensor on the observation topic (a camera sensor: on its view's
        # ground-truth frames); the recorder subscribes to all of them too
        rec = 1 if self.record is not None else 0
        cameras = [v for v in self.views if v in self.image_views]
        sim += ["-p", f"min_subscribers:={len(self.views) - len(cameras) + rec}"]
        if cameras:
            sim += ["-p", f"min_camera_subscribers:={1 + rec}"]
        # and for the belief node (+ recorder, + the monitor) on /clock and the episode topic: else it can miss tick 0
        # and START (without counting the monitor, a free-running simulator started before a slow belief node)
        sim += ["-p", f"min_clock_subscribers:={1 + rec + int(self.monitor)}"]
        if self.record is not None:   # and for the recorder on the topics others publish (it finds them in rounds)
            sim += ["-p", f"recorder_topics:={','.join(self.recorded_topics())}"]
        if self.mode:
            sim += ["-p", f"mode:={self.mode}"]
        if self.seed is not None:
            sim += ["-p", f"seed:={self.seed}"]
        procs.append(ProcessSpec("sim", sim + self.extra_sim))
        return procs

    def recorded_topics(self) -> list[str]:
        """The topics the simulator waits for the recorder on before tick 0, beyond its own: the belief, the action,
        each launched sensor's topic and, with a pattern, the skipped topic."""
        from f2c_ros.scenario import load_scenario

        scen = load_scenario(self.scenario)
        t = scen.topics
        return [t.belief, t.action] + [scen.sensor(v).topic for v in self.views] + ([t.skipped] if self.pattern else [])

    def policy_path(self) -> str:
        if self.policy:
            return self.policy
        from f2c_ros.scenario import load_scenario

        policy = load_scenario(self.scenario).policy
        if policy is None:
            raise LaunchError(f"{self.scenario}: no `policy` to run (give one with --policy)")
        return str(policy)

    def sensor_argv(self, view: str) -> list[str]:
        argv = [sys.executable, "-m", "f2c_ros.nodes.sensor", "--ros-args", "-p", f"scenario:={self.scenario}",
                "-p", f"view:={view}"]
        if self.pattern:
            argv += ["-p", f"pattern:={self.pattern}", "-p", f"pattern_seed:={self.seed or 0}"]
        return argv + self.extra_sensor.get(view, [])


class Supervisor:
    """Starts processes, forwards their output with a [name] prefix, stops them in reverse order."""

    def __init__(self, quiet: Sequence[str] = ()):
        self.procs: dict[str, subprocess.Popen] = {}
        self.quiet = set(quiet)
        self._lock = threading.Lock()

    def start(self, spec: ProcessSpec) -> subprocess.Popen:
        p = subprocess.Popen(spec.argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1,
                             env=os.environ.copy())
        self.procs[spec.name] = p
        threading.Thread(target=self._pump, args=(spec.name, p), daemon=True).start()
        return p

    def _pump(self, name: str, p: subprocess.Popen) -> None:
        assert p.stdout is not None
        for line in p.stdout:
            if name not in self.quiet or "error" in line.lower() or "warn" in line.lower():
                with self._lock:
                    print(f"[{name}] {line.rstrip()}", flush=True)

    def stop(self, name: str, timeout: float = 10.0) -> int | None:
        p = self.procs.get(name)
        if p is None or p.poll() is not None:
            return None if p is None else p.returncode
        p.send_signal(signal.SIGINT)
        try:
            return p.wait(timeout)
        except subprocess.TimeoutExpired:
            p.terminate()
            try:
                return p.wait(3)
            except subprocess.TimeoutExpired:
                p.kill()
                return p.wait()

    def stop_all(self, last: str | None = None) -> None:
        for name in reversed(list(self.procs)):
            if name != last:
                self.stop(name)
        if last:
            self.stop(last, timeout=30.0)


def run(plan: LaunchPlan, drops: Sequence[TimedView] = (), restores: Sequence[TimedView] = (),
        max_seconds: float = 0.0, monitor: bool = True, plot: bool = True) -> int:
    """Start the graph, apply drops/restores, wait for the simulator to finish, stop everything."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    plan = replace(plan, monitor=monitor)
    sup = Supervisor(quiet=[s.name for s in plan.processes() if s.name.startswith("sensor:")])
    specs = {s.name: s for s in plan.processes()}
    mon = None
    if monitor:
        from f2c_ros.launch.monitor import Monitor  # rclpy only here
        mon = Monitor(plan.scenario)
        mon.start()
    try:
        for name, spec in specs.items():
            if name != "sim":
                sup.start(spec)
        time.sleep(3.0)  # let discovery settle before the first tick (Fast DDS needs ~1-2.5 s here)
        sim = sup.start(specs["sim"])
        t0 = time.monotonic()
        events = sorted([(d.seconds, "drop", d.view) for d in drops] + [(r.seconds, "restore", r.view)
                                                                       for r in restores])
        while sim.poll() is None:
            now = mon.sim_time if mon is not None else time.monotonic() - t0
            while events and events[0][0] <= now:
                _, what, view = events.pop(0)
                if what == "drop":
                    print(f"[launch] t_sim={now:.1f}s: stopping sensor {view!r} (dropping its topic)", flush=True)
                    sup.stop(f"sensor:{view}")
                else:
                    print(f"[launch] t_sim={now:.1f}s: restarting sensor {view!r}", flush=True)
                    sup.start(ProcessSpec(f"sensor:{view}", plan.sensor_argv(view)))
            if max_seconds and time.monotonic() - t0 > max_seconds:
                print(f"[launch] {max_seconds:.0f} s limit reached, stopping", flush=True)
                sup.stop("sim")
                break
            time.sleep(0.1)
        rc = sim.wait()
    except KeyboardInterrupt:
        print("[launch] interrupted, stopping the graph", flush=True)
        rc = 130
    finally:
        sup.stop_all(last="recorder" if plan.record else None)
        if mon is not None:
            mon.stop()
    if mon is not None:
        for line in mon.summary_lines():
            print(line, flush=True)
    if plan.record is not None and plot:
        from f2c_ros.launch.run_plot import plot_run
        out = plot_run(plan.record, plan.scenario)
        print(f"[launch] bag: {plan.record}\n[launch] plot: {out}", flush=True)
    return rc


def scenario_file(path: str | None, name: str | None) -> Path:
    """The scenario of ``f2c launch``: the path given, the named one (``--scenario NAME`` =
    ``config/NAME_ros.yaml``) or :data:`DEFAULT_SCENARIO`."""
    if path and name:
        raise LaunchError(f"give a scenario file ({path}) or --scenario {name}, not both")
    if not name:
        return Path(path) if path else DEFAULT_SCENARIO
    found = config_path(name + SCENARIO_SUFFIX)
    if not found.is_file():
        known = sorted({f.name.removesuffix(SCENARIO_SUFFIX) for d in config_search_path() if d.is_dir()
                        for f in d.glob("*" + SCENARIO_SUFFIX)})
        raise LaunchError(f"--scenario {name}: no {name}{SCENARIO_SUFFIX} among the configs; known: {known}")
    return found


def build_parser(p: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    p = p or argparse.ArgumentParser(prog="f2c launch", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", nargs="?", help=f"scenario YAML (default: {DEFAULT_SCENARIO.name})")
    p.add_argument("--scenario", dest="scenario_name", metavar="NAME",
                   help=f"the repository's scenario NAME (config/NAME{SCENARIO_SUFFIX}: bipedal, sumo, metaworld) "
                        "instead of a path")
    p.add_argument("--episodes", type=int, default=1, help="episodes the simulator runs (0 = until Ctrl-C)")
    p.add_argument("--mode", choices=["lockstep", "free"], help="simulator mode (default: the scenario's)")
    p.add_argument("--seed", type=int, help="simulator seed (default: the scenario's)")
    p.add_argument("--model", help="MV-SSM checkpoint (default: the scenario's)")
    p.add_argument("--policy", help="latent policy (default: the scenario's)")
    p.add_argument("--pattern", help="seeded missing-view pattern applied by the sensors, e.g. random_k:2")
    p.add_argument("--drop", action="append", default=[], metavar="VIEW@SECONDS",
                   help="stop that sensor process when the sim clock reaches SECONDS")
    p.add_argument("--restore", action="append", default=[], metavar="VIEW@SECONDS",
                   help="start that sensor again when the sim clock reaches SECONDS")
    p.add_argument("--fused-policy", action="store_true",
                   help="run the policy inside the belief node (one DDS hop less) instead of its own process")
    p.add_argument("--record", metavar="BAG_DIR", help="record every topic into this rosbag2 directory")
    p.add_argument("--sim-param", action="append", default=[], metavar="NAME:=VALUE",
                   help="extra simulator parameter, e.g. max_episode_steps:=200 (see f2c-sim --help)")
    p.add_argument("--belief-param", action="append", default=[], metavar="NAME:=VALUE",
                   help="extra belief-node parameter, e.g. virtual_views:=lidar or gating:=false "
                        "(see f2c-belief --help)")
    p.add_argument("--sensor-param", action="append", default=[], metavar="VIEW:NAME:=VALUE",
                   help="extra parameter of one sensor, e.g. lidar:fault:=stuck or lidar:latency_s:=0.04 "
                        "(see f2c-sensor --help)")
    p.add_argument("--max-seconds", type=float, default=0.0, help="stop after this many wall seconds (0 = no limit)")
    p.add_argument("--no-monitor", action="store_true", help="no live status lines")
    return p


def main(argv: Sequence[str] | None = None, args: argparse.Namespace | None = None) -> int:
    """Given ``args`` (parsed by ``f2c``, which reports user errors itself) bad input raises
    :class:`f2c_core.errors.UserError`; given ``argv``, it is one stderr line and exit status 2."""
    if args is None:
        parser = build_parser()
        return run_command(parser, main, None, parser.parse_args(argv))
    require_paths("--model", [args.model])
    require_paths("--policy", [args.policy])
    plan = LaunchPlan.from_scenario(scenario_file(args.scenario, args.scenario_name), episodes=args.episodes,
                                    mode=args.mode, seed=args.seed, model=args.model, policy=args.policy,
                                    pattern=args.pattern, record=Path(args.record) if args.record else None,
                                    extra_sim=[x for kv in args.sim_param for x in ("-p", kv)],
                                    extra_belief=[x for kv in args.belief_param for x in ("-p", kv)],
                                    fused_policy=args.fused_policy)
    for item in args.sensor_param:
        view, sep, kv = item.partition(":")
        if not sep or ":=" not in kv or view not in plan.views:
            raise LaunchError(f"--sensor-param {item!r}: expected VIEW:NAME:=VALUE with VIEW one of {plan.views}")
        plan.extra_sensor.setdefault(view, []).extend(["-p", kv])
    if plan.record is not None and plan.record.exists():
        raise LaunchError(f"--record {plan.record} exists; choose a new bag directory")
    drops = parse_timed_views(args.drop, plan.views, "--drop")
    restores = parse_timed_views(args.restore, plan.views, "--restore")
    return run(plan, drops, restores, args.max_seconds, monitor=not args.no_monitor)


if __name__ == "__main__":
    sys.exit(main())
