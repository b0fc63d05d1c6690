"""``f2c_msgs/msg/ViewState`` views (the project's own message for readings no standard message fits: binary
contacts, ...): ``data`` float32, ``names`` = the spec's names (a permutation reorders, as for JointState), header
``frame_id`` = the view name (another view's: ``wrong_label``)."""
from __future__ import annotations

from typing import Any

import numpy as np

from f2c_ros.wire.codec import DataFieldCodec
from f2c_ros.wire.fields import check_vector, f32_array, header, ordered, stamp_to_ns
from f2c_ros.wire.message_types import VIEW_STATE, AdapterError

__all__ = ["ViewStateCodec"]


class ViewStateCodec(DataFieldCodec):
    type = VIEW_STATE
    wire_dtype = "<f4"

    def to_msg(self, values: Any, stamp_ns: int) -> Any:
        x = check_vector(values, self.view.size, self.what)
        return self.message_class(header=header(stamp_ns, self.view.name), names=list(self.names), data=f32_array(x))

    def from_msg(self, msg: Any) -> tuple[np.ndarray, int]:
        self._check_type(msg)
        frame = msg.header.frame_id
        if frame and frame != self.view.name:
            raise AdapterError("wrong_label", f"{self.what}: frame_id {frame!r}, expected {self.view.name!r}")
        x = check_vector(np.asarray(msg.data, dtype=np.float32), self.view.size, self.what)
        return ordered(x, msg.names, self.names, self.what), stamp_to_ns(msg.header.stamp)
