"""The Foxglove layouts (config/foxglove/*.json): what the generator builds from the scenarios, and every message
path they plot resolves in a recorded bag (bags/sample_bipedal; the information topic in a bag recorded with it)."""
from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from f2c_ros.launch.foxglove_layout import build_layout
from f2c_ros.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", ["bipedal", "sumo"])
def test_committed_layouts_are_the_generated_ones(name):
    scen = load_scenario(ROOT / "config" / f"{name}_ros.yaml")
    assert json.loads((ROOT / "config" / "foxglove" / f"{name}.json").read_text()) == build_layout(scen)


def _paths(node) -> list[str]:
    out = []
    if isinstance(node, dict):
        for k, v in node.items():
            if k in ("value", "topicPath", "topicToRender") and isinstance(v, str):
                out.append(v)
            else:
                out += _paths(v)
    elif isinstance(node, list):
        for v in node:
            out += _paths(v)
    return out


def test_every_path_resolves_in_a_bag():
    layout = json.loads((ROOT / "config" / "foxglove" / "bipedal.json").read_text())
    paths = _paths(layout)
    assert len(paths) > 20
    scen = load_scenario(ROOT / "config" / "bipedal_ros.yaml")
    with AnyReader([ROOT / "bags" / "sample_bipedal"]) as reader:
        first = {}
        for c, _t, raw in reader.messages():
            if c.topic not in first:
                first[c.topic] = reader.deserialize(raw, c.msgtype)
    checked = 0
    for path in paths:
        topic = max((t for t in first if path == t or path.startswith(t + ".")), key=len, default=None)
        if topic is None:
            assert path.startswith(scen.topics.information), path   # only in bags of view_information runs
            continue
        value = first[topic]
        for part in filter(None, path[len(topic):].split(".")):
            m = re.fullmatch(r"(\w+)(?:\[(\d+)\])?", part)
            value = getattr(value, m.group(1))
            if m.group(2) is not None:
                value = value[int(m.group(2))]
        checked += 1
    assert checked >= 20
