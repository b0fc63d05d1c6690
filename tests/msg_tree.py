"""A decoded ROS message as nested plain Python, whoever decoded it (rclpy, rosbags, mcap_ros2). Imports nothing of
the project: the process that reads bags without the project installed (tests/wire_helpers.py) uses it too."""
from __future__ import annotations

import array
import dataclasses
from typing import Any

import numpy as np

__all__ = ["msg_tree"]


def msg_tree(obj: Any) -> Any:
    """A message as nested plain Python (dicts of fields, lists of numbers), whoever decoded it: rclpy,
    rosbags or mcap_ros2. Two decodings of the same bytes give equal trees."""
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    if isinstance(obj, (np.generic,)):
        return obj.item()
    if isinstance(obj, (bytes, bytearray, memoryview)):
        return list(bytes(obj))
    if isinstance(obj, (np.ndarray, array.array)):
        return np.asarray(obj).tolist()
    if isinstance(obj, (list, tuple)):
        return [msg_tree(x) for x in obj]
    if hasattr(type(obj), "get_fields_and_field_types"):          # rclpy (an octet field is bytes of 1)
        types = obj.get_fields_and_field_types()
        return {n: (getattr(obj, n)[0] if t == "octet" else msg_tree(getattr(obj, n))) for n, t in types.items()}
    if dataclasses.is_dataclass(obj):                                # rosbags (constants are fields too)
        names = [f.name for f in dataclasses.fields(obj) if not f.name.startswith("_") and not f.name.isupper()]
    else:                                                            # mcap_ros2 (dynamic classes with slots)
        names = [s for s in getattr(type(obj), "__slots__", ()) if not s.startswith("_") and not s.isupper()]
        if not names:
            names = [k for k in vars(obj) if not k.startswith("_") and not k.isupper()]
    return {n: msg_tree(getattr(obj, n)) for n in names}
