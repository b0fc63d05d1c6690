"""``sensor_msgs/msg/LaserScan`` views: ``ranges`` (float32), BipedalWalker lidar geometry: ray ``i`` at angle
``i * 1.5 / n``, range in [0, 1]."""
from __future__ import annotations

from typing import Any

import numpy as np

from f2c_ros.wire.codec import ViewCodec
from f2c_ros.wire.fields import check_vector, f32_array, header, stamp_to_ns
from f2c_ros.wire.message_types import LASER_SCAN, AdapterError

__all__ = ["LaserScanCodec"]

LIDAR_SPAN_RAD = 1.5  # BipedalWalker: ray i at angle 1.5 * i / n


class LaserScanCodec(ViewCodec):
    type = LASER_SCAN
    wire_dtype = "<f4"

    @classmethod
    def default_field(cls, view: Any) -> str:
        return "ranges"

    @classmethod
    def check_field(cls, spec: Any, field: str, what: str) -> None:
        if field != "ranges":
            raise AdapterError("wrong_type", f"{what}: LaserScan field must be 'ranges', got {field!r}")

    def to_msg(self, values: Any, stamp_ns: int) -> Any:
        x = check_vector(values, self.view.size, self.what)
        n = self.view.size
        inc = LIDAR_SPAN_RAD / n
        return self.message_class(header=header(stamp_ns, self.view.name), angle_min=0.0, angle_max=inc * (n - 1),
                                  angle_increment=inc, time_increment=0.0, scan_time=0.0, range_min=0.0,
                                  range_max=1.0, ranges=f32_array(x))

    def from_msg(self, msg: Any) -> tuple[np.ndarray, int]:
        self._check_type(msg)
        x = check_vector(np.asarray(msg.ranges, dtype=np.float32), self.view.size, self.what)
        return x, stamp_to_ns(msg.header.stamp)
