"""The f2c_msgs interface package (f2c_msgs/, built into the venv by scripts/build_msgs.sh): each message survives
rclpy's CDR round trip, rosbags decodes rclpy's bytes from the installed .msg text (what the bag writer embeds), and
the installed .msg files are the ones in the source tree (a stale build is caught). No node, no DDS."""

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

try:
    from f2c_msgs.msg import Belief, EpisodeEvent, ViewState
except ImportError as e:  # pragma: no cover - the message says how to get it
    raise ImportError(f"f2c_msgs is not installed in this venv ({e}): run `bash scripts/build_msgs.sh`") from e

ROOT = Path(__file__).resolve().parent.parent
SRC_MSG = ROOT / "f2c_msgs" / "msg"
NAMES = ("Belief", "EpisodeEvent", "ViewState")


def installed_share() -> Path:
    """share/f2c_msgs of this venv's install (scripts/build_msgs.sh installs into the venv's prefix)."""
    return Path(sys.prefix) / "share" / "f2c_msgs"


def header(msg, sec, nanosec, frame_id):
    msg.header.stamp.sec = sec
    msg.header.stamp.nanosec = nanosec
    msg.header.frame_id = frame_id
    return msg


def samples():
    """One message of each type with every field set (floats exact in float32)."""
    belief = header(Belief(tick=2**40 + 3, episode=7, mean=[0.5, -1.25, 3.0], variance=[0.125, 2.0, 1e-3],
                           views=["angles", "lidar", "contacts"], fused=[True, False, True]), 12, 500_000_000,
                    "bipedal")
    start = header(EpisodeEvent(kind=EpisodeEvent.START, episode=4), 3, 0, "")
    end = header(EpisodeEvent(kind=EpisodeEvent.END, episode=4, episode_return=-112.75, steps=1600), 35, 20, "")
    view = header(ViewState(names=["left", "right"], data=[1.0, 0.0]), 12, 500_000_000, "contacts")
    empty = ViewState(data=[0.25, -4.0])
    return [belief, start, end, view, empty]


def type_name(msg) -> str:
    return f"f2c_msgs/msg/{type(msg).__name__}"


def test_constants():
    assert (EpisodeEvent.START, EpisodeEvent.END) == (0, 1)
    assert EpisodeEvent().kind == EpisodeEvent.START


@pytest.mark.parametrize("msg", samples(), ids=lambda m: type(m).__name__)
def test_rclpy_round_trip(msg):
    data = serialize_message(msg)
    back = deserialize_message(data, type(msg))
    assert back == msg


def test_installed_msg_files_match_source():
    share = installed_share() / "msg"
    for name in NAMES:
        installed = share / f"{name}.msg"
        assert installed.is_file(), f"{installed} missing: run `bash scripts/build_msgs.sh`"
        assert installed.read_text() == (SRC_MSG / f"{name}.msg").read_text(), (
            f"{installed} differs from f2c_msgs/msg/{name}.msg: stale build, run `bash scripts/build_msgs.sh`")
    assert sorted(p.stem for p in SRC_MSG.glob("*.msg")) == sorted(NAMES)


def test_ament_index_finds_the_install(monkeypatch):
    from ament_index_python.packages import get_package_share_directory

    monkeypatch.setenv("AMENT_PREFIX_PATH", sys.prefix)  # what scripts/env.sh sets
    assert Path(get_package_share_directory("f2c_msgs")) == installed_share()


@pytest.fixture(scope="module")
def typestore():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name in NAMES:
        text = (installed_share() / "msg" / f"{name}.msg").read_text()
        types.update(get_types_from_msg(text, f"f2c_msgs/msg/{name}"))
    store.register(types)
    return store


def as_plain(value):
    """rosbags' message (numpy arrays, nested dataclasses) or rclpy's (array.array, nested messages) as plain data."""
    if hasattr(value, "get_fields_and_field_types"):  # rclpy message
        return {k: as_plain(getattr(value, k)) for k in value.get_fields_and_field_types()}
    if hasattr(value, "__msgtype__"):  # rosbags dataclass
        return {f.name: as_plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if not f.name.startswith("__") and not f.name.isupper()}  # not __msgtype__, not the constants
    if isinstance(value, str):
        return value
    if isinstance(value, (list, tuple, np.ndarray)) or type(value).__name__ == "array":
        return [as_plain(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    return float(value)


@pytest.mark.parametrize("msg", samples(), ids=lambda m: type(m).__name__)
def test_rosbags_decodes_rclpy_bytes(typestore, msg):
    decoded = typestore.deserialize_cdr(bytes(serialize_message(msg)), type_name(msg))
    assert as_plain(decoded) == as_plain(msg)


def test_rosbags_constants(typestore):
    cls = typestore.types["f2c_msgs/msg/EpisodeEvent"]
    assert (cls.START, cls.END) == (EpisodeEvent.START, EpisodeEvent.END)
