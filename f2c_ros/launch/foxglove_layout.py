"""A Foxglove layout for a scenario's bags (and its live graph through a Foxglove bridge), built with the
foxglove-sdk's typed layouts (``foxglove.layouts``):

    python -m f2c_ros.launch.foxglove_layout                                   # -> config/foxglove/bipedal.json
    python -m f2c_ros.launch.foxglove_layout config/sumo_ros.yaml --out config/foxglove/sumo.json

Open a bag (``bags/sample_bipedal``) in Foxglove and import the file (Layouts > Import). Panels, all on the bag's
header stamps (sim time):

* views fused per tick: a state-transition row per view (``/f2c/belief.fused[i]``);
* per-view information (``/f2c/belief/information.data[i]``, when the belief node published it);
* the belief variance of the first latent dimensions and the belief mean (``/f2c/belief.variance[i]``, ``.mean[i]``);
* the episode return so far (``/f2c/sim/reward.vector.y``) and the action (``/f2c/action.effort[j]``);
* ``/diagnostics`` (the belief node's per-view health) and the raw belief message.

Topic names come from the scenario's ``topics`` block, view and action names from its views and ``action.names``.
"""
from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

__all__ = ["build_layout", "main"]

ROOT = Path(__file__).resolve().parents[2]


def build_layout(scen, dims: int = 4) -> dict:
    """The layout of scenario ``scen`` as a JSON-able dict (``foxglove.layouts.Layout.to_json``)."""
    import foxglove.layouts as fl

    t = scen.topics
    views = scen.view_names
    stamp = {"timestamp_method": "headerStamp"}
    fused = fl.StateTransitionsPanel(title="views fused", config=fl.StateTransitionsConfig(
        paths=[fl.StateTransitionsSeries(value=f"{t.belief}.fused[{i}]", label=v, **stamp)
               for i, v in enumerate(views)], is_synced=True))
    info = fl.PlotPanel(title="information per view (KL, nats)", config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=f"{t.information}.data[{i}]", label=v, **stamp) for i, v in enumerate(views)],
        show_legend=True, is_synced=True))
    var = fl.PlotPanel(title="belief variance", config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=f"{t.belief}.variance[{d}]", label=f"var[{d}]", **stamp) for d in range(dims)],
        show_legend=True, is_synced=True))
    mean = fl.PlotPanel(title="belief mean", config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=f"{t.belief}.mean[{d}]", label=f"mean[{d}]", **stamp) for d in range(dims)],
        show_legend=True, is_synced=True))
    ret = fl.PlotPanel(title="episode return so far", config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=f"{t.reward}.vector.y", label="return", **stamp)], is_synced=True))
    action = fl.PlotPanel(title="action", config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=f"{t.action}.effort[{j}]", label=n, **stamp)
               for j, n in enumerate(scen.action.names)], show_legend=True, is_synced=True))
    diag = fl.DiagnosticsSummaryPanel(title="belief node health", config=fl.DiagnosticsSummaryConfig(
        topic_to_render=t.diagnostics, sort_by_level=True))
    raw = fl.RawMessagesPanel(title="belief", config=fl.RawMessagesConfig(topic_path=t.belief))

    def column(*panels):
        return fl.SplitContainer(direction="column", items=[fl.SplitItem(content=p) for p in panels])

    layout = fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=2, content=column(fused, info, var)),
        fl.SplitItem(proportion=2, content=column(ret, mean, action)),
        fl.SplitItem(proportion=1, content=column(diag, raw)),
    ]))
    return json.loads(layout.to_json())


def main(argv: Sequence[str] | None = None) -> int:
    from f2c_ros.launch.plan import scenario_file
    from f2c_ros.scenario import load_scenario

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", nargs="?", help="scenario YAML (default: config/bipedal_ros.yaml)")
    p.add_argument("--out", type=Path, default=None, help="layout file (default: config/foxglove/<scenario>.json)")
    p.add_argument("--dims", type=int, default=4, help="latent dimensions plotted (default 4)")
    args = p.parse_args(argv)
    scen = load_scenario(scenario_file(args.scenario, None))
    out = args.out or ROOT / "config" / "foxglove" / f"{scen.name}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(build_layout(scen, args.dims), indent=1) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
