"""``f2c``: the project's command line. The model-side subcommands come from :mod:`f2c_core.cli`
(synth, train, evaluate, demo); this adds the ROS ones:

  f2c launch    start a scenario's ROS 2 graph (sim, sensors, belief, policy, recorder), --drop a sensor
  f2c record    record topics into a rosbag2 (MCAP) bag        (same as f2c-record)
  f2c play      replay a bag; --sensors-only --exclude VIEW: through fresh nodes, a view dead (f2c-play)
  f2c dashboard a live web page of the running graph on loopback (f2c-dashboard)
  f2c foxglove  serve the graph's topics live to Foxglove (WebSocket, loopback; f2c-foxglove)
"""
from __future__ import annotations

import sys
from collections.abc import Sequence

from f2c_core import cli as core_cli


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["record"]:
        from f2c_ros.bags.recorder import main as record_main
        return int(record_main(argv[1:]) or 0)
    if argv[:1] == ["dashboard"]:
        from f2c_ros.dashboard.node import main as dashboard_main
        return int(dashboard_main(argv[1:]) or 0)
    if argv[:1] == ["foxglove"]:
        from f2c_ros.dashboard.foxglove_server import main as foxglove_main
        return int(foxglove_main(argv[1:]) or 0)
    if argv[:1] == ["play"]:
        from f2c_ros.bags.player import main as play_main
        return int(play_main(argv[1:]) or 0)
    model_cmds = core_cli.__doc__.split("\n\n", 1)[1]
    ros_cmds = __doc__.split("this adds the ROS ones:")[1]
    parser, sub = core_cli.build_parser("f2c: the F2C-ROS command line.\n\n" + model_cmds.rstrip() + ros_cmds)
    from f2c_ros.launch import plan

    lp = sub.add_parser("launch", help="start a scenario's ROS 2 graph", description=plan.__doc__,
                        formatter_class=core_cli.argparse.RawDescriptionHelpFormatter)
    plan.build_parser(lp)
    lp.set_defaults(fn=lambda a: plan.main(args=a))
    sub.add_parser("record", help="record topics into a bag (f2c record --help)", add_help=False)
    sub.add_parser("play", help="replay a bag (f2c play --help)", add_help=False)
    sub.add_parser("dashboard", help="a live web page of the running graph (f2c dashboard --help)", add_help=False)
    sub.add_parser("foxglove", help="serve the graph's topics live to Foxglove (f2c foxglove --help)", add_help=False)
    from f2c_core import train as train_mod
    from f2c_ros.bags.bag_dataset import load_data

    sub.choices["train"].set_defaults(fn=lambda a: train_mod.main(args=a, loader=load_data))
    sub.choices["evaluate"].set_defaults(fn=lambda a: core_cli._cmd_evaluate(a, loader=load_data))
    return core_cli.run_parsed(parser, sub, argv)


if __name__ == "__main__":
    sys.exit(main())
