"""``std_msgs/msg/Float32MultiArray`` views: ``data``, one layout dim labelled with the view name (another label:
``wrong_label``); headerless, so values decode with stamp ``None``."""
from __future__ import annotations

from typing import Any

import numpy as np

from f2c_ros.wire.codec import DataFieldCodec
from f2c_ros.wire.fields import check_vector, f32_array
from f2c_ros.wire.message_types import FLOAT32_MULTI_ARRAY, AdapterError

__all__ = ["Float32MultiArrayCodec"]


class Float32MultiArrayCodec(DataFieldCodec):
    type = FLOAT32_MULTI_ARRAY
    stamped = False
    wire_dtype = "<f4"

    def to_msg(self, values: Any, stamp_ns: int) -> Any:
        from std_msgs.msg import MultiArrayDimension, MultiArrayLayout

        x = check_vector(values, self.view.size, self.what)
        view = self.view
        layout = MultiArrayLayout(dim=[MultiArrayDimension(label=view.name, size=view.size, stride=view.size)],
                                  data_offset=0)
        return self.message_class(layout=layout, data=f32_array(x))

    def from_msg(self, msg: Any) -> tuple[np.ndarray, None]:
        self._check_type(msg)
        dims = list(msg.layout.dim)
        if dims and dims[0].label and dims[0].label != self.view.name:
            raise AdapterError("wrong_label", f"{self.what}: layout label {dims[0].label!r}, expected "
                               f"{self.view.name!r}")
        data = np.asarray(msg.data, dtype=np.float32)[int(msg.layout.data_offset):]
        return check_vector(data, self.view.size, self.what), None
