"""``sensor_msgs/msg/Image`` views: uint8 ``[C, H, W]`` values (floats in [0, 1] are scaled to 0..255 on the way
out), encoding ``rgb8`` (C = 3) or ``mono8`` (C = 1; the default field follows the view's channels); rows may be
padded (``step``). No template: every encode builds the message."""
from __future__ import annotations

from typing import Any

import numpy as np

from f2c_ros.wire.adapters import header, stamp_to_ns
from f2c_ros.wire.codec import ViewCodec
from f2c_ros.wire.message_types import IMAGE, AdapterError

__all__ = ["ENCODINGS", "ImageCodec"]

ENCODINGS = {"rgb8": 3, "mono8": 1}
"""Image encodings a view may use, and their channels."""


class ImageCodec(ViewCodec):
    type = IMAGE
    view_kind = "image"

    @classmethod
    def default_field(cls, view: Any) -> str:
        return "rgb8" if tuple(view.shape)[:1] == (3,) else "mono8"

    @classmethod
    def check_field(cls, spec: Any, field: str, what: str) -> None:
        if field not in ENCODINGS:
            raise AdapterError("wrong_type", f"{what}: Image field must be an encoding of {list(ENCODINGS)}, got "
                               f"{field!r}")
        if spec.view.shape[0] != ENCODINGS[field]:
            raise AdapterError("wrong_type", f"{what}: encoding {field} has {ENCODINGS[field]} channels, view shape "
                               f"{list(spec.view.shape)}")

    def to_msg(self, values: Any, stamp_ns: int) -> Any:
        view = self.view
        C, H, W = (int(s) for s in view.shape)
        x = np.asarray(values)
        if x.size != C * H * W:
            raise AdapterError("wrong_size", f"image view {view.name!r}: {x.size} values, expected {C}x{H}x{W}")
        x = x.reshape(C, H, W)
        if x.dtype != np.uint8:
            if not np.isfinite(x).all():
                raise AdapterError("non_finite", f"image view {view.name!r}: NaN/Inf pixels")
            x = np.clip(np.rint(np.asarray(x, np.float64) * 255.0), 0, 255).astype(np.uint8)
        hwc = np.ascontiguousarray(x.transpose(1, 2, 0))
        return self.message_class(header=header(stamp_ns, view.name), height=H, width=W, encoding=self.field,
                                  is_bigendian=0, step=W * C, data=hwc.tobytes())

    def from_msg(self, msg: Any) -> tuple[np.ndarray, int]:
        self._check_type(msg)
        view = self.view
        C, H, W = (int(s) for s in view.shape)
        w = f"image view {view.name!r}"
        if msg.encoding != self.field:
            raise AdapterError("wrong_encoding", f"{w}: encoding {msg.encoding!r}, expected {self.field!r}")
        if (msg.height, msg.width) != (H, W):
            raise AdapterError("wrong_size", f"{w}: {msg.height}x{msg.width}, expected {H}x{W}")
        if msg.step < W * C or len(msg.data) < msg.step * H:
            raise AdapterError("wrong_size", f"{w}: step {msg.step}, {len(msg.data)} bytes for {H} rows of {W * C}")
        buf = np.frombuffer(bytes(msg.data), dtype=np.uint8)[: msg.step * H].reshape(H, msg.step)[:, : W * C]
        return np.ascontiguousarray(buf.reshape(H, W, C).transpose(2, 0, 1)), stamp_to_ns(msg.header.stamp)
