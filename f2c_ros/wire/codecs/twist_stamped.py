"""``geometry_msgs/msg/TwistStamped`` views: the axes the field names, in order (``linear.xy``, ``angular.z``,
several groups joined by ``,``: ``linear.xyz,angular.z``); float64 on the wire, float32 values."""
from __future__ import annotations

from typing import Any

import numpy as np

from f2c_ros.wire.codec import ViewCodec
from f2c_ros.wire.fields import check_vector, header, stamp_to_ns
from f2c_ros.wire.message_types import TWIST_STAMPED, AdapterError

__all__ = ["TwistStampedCodec", "twist_parts"]


def twist_parts(field: str) -> list[tuple[str, str]]:
    """``'linear.xy,angular.z'`` -> ``[('linear', 'x'), ('linear', 'y'), ('angular', 'z')]``."""
    parts: list[tuple[str, str]] = []
    for group in field.split(","):
        vec, _, axes = group.strip().partition(".")
        if vec not in ("linear", "angular") or not axes or any(a not in "xyz" for a in axes):
            raise AdapterError("wrong_type", f"TwistStamped field {field!r}: expected e.g. linear.xy, "
                               "angular.z or linear.xyz,angular.xyz")
        parts.extend((vec, a) for a in axes)
    if len(set(parts)) != len(parts):
        raise AdapterError("wrong_type", f"TwistStamped field {field!r} names an axis twice")
    return parts


class TwistStampedCodec(ViewCodec):
    type = TWIST_STAMPED
    wire_dtype = "<f8"

    def __init__(self, spec: Any, *, fast: bool = True) -> None:
        super().__init__(spec, fast=fast)
        self.parts = twist_parts(self.field)

    @classmethod
    def check_field(cls, spec: Any, field: str, what: str) -> None:
        n = len(twist_parts(field))
        if n != spec.view.size:
            raise AdapterError("wrong_type", f"{what}: field {field!r} holds {n} values, the view has {spec.view.size}")

    def to_msg(self, values: Any, stamp_ns: int) -> Any:
        x = check_vector(values, self.view.size, self.what)
        msg = self.message_class(header=header(stamp_ns, self.view.name))
        for (vec, axis), v in zip(self.parts, x.tolist()):
            setattr(getattr(msg.twist, vec), axis, float(v))
        return msg

    def from_msg(self, msg: Any) -> tuple[np.ndarray, int]:
        self._check_type(msg)
        vals = [getattr(getattr(msg.twist, vec), axis) for vec, axis in self.parts]
        return check_vector(vals, self.view.size, self.what), stamp_to_ns(msg.header.stamp)
