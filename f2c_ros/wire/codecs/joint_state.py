"""``sensor_msgs/msg/JointState`` views: one of ``position``, ``velocity``, ``effort`` (float64 on the wire, float32
values), ``name`` = the spec's names (a permutation of them reorders)."""
from __future__ import annotations

from typing import Any

import numpy as np

from f2c_ros.wire.codec import ViewCodec
from f2c_ros.wire.fields import check_vector, f64_array, header, ordered, stamp_to_ns
from f2c_ros.wire.message_types import JOINT_STATE, AdapterError

__all__ = ["JOINT_FIELDS", "JointStateCodec"]

JOINT_FIELDS = ("position", "velocity", "effort")


class JointStateCodec(ViewCodec):
    type = JOINT_STATE
    wire_dtype = "<f8"

    @classmethod
    def check_field(cls, spec: Any, field: str, what: str) -> None:
        if field not in JOINT_FIELDS:
            raise AdapterError("wrong_type", f"{what}: JointState field must be one of {JOINT_FIELDS}, got {field!r}")
        if len(spec.names) != spec.view.size:
            raise AdapterError("wrong_type", f"{what}: JointState needs {spec.view.size} names, got "
                               f"{list(spec.names)}")

    def to_msg(self, values: Any, stamp_ns: int) -> Any:
        x = check_vector(values, self.view.size, self.what)
        msg = self.message_class(header=header(stamp_ns, self.view.name), name=list(self.names))
        setattr(msg, self.field, f64_array(x))
        return msg

    def from_msg(self, msg: Any) -> tuple[np.ndarray, int]:
        self._check_type(msg)
        x = check_vector(np.asarray(getattr(msg, self.field), dtype=np.float32), self.view.size, self.what)
        return ordered(x, msg.name, self.names, self.what), stamp_to_ns(msg.header.stamp)
