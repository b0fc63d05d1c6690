"""``sensor_msgs/msg/Image`` views: uint8 ``[C, H, W]`` values, encoding ``rgb8`` (C = 3) or ``mono8`` (C = 1; the
default field follows the view's channels).

On the wire (:meth:`ImageCodec.to_msg`, what a stock publisher of the message sends): ``height`` H, ``width`` W,
``encoding`` the field, ``is_bigendian`` 0, ``step`` = W C (rows not padded), ``data`` = the view transposed to
HWC (row-major, channels interleaved), ``header.stamp`` = the tick, ``header.frame_id`` = the view. Values given
as uint8 (or any integer type: pixel levels, clipped to 0..255) go out as they are; floats are taken as [0, 1]
and scaled to 0..255 (rounded, clipped).

Reading (:meth:`ImageCodec.from_msg`) refuses, with the reason counted by the codec (and by the belief node, which
counts a refused message under the codec's reason as it counts any other rejection):

====================  =======================================================================================
reason                when
====================  =======================================================================================
``wrong_type``        not a ``sensor_msgs/msg/Image``
``wrong_encoding``    another encoding than the view's (``bgr8``, ``rgba8``, ``mono8`` for an rgb8 view, ...)
``wrong_size``        ``height`` or ``width`` not the view's, or ``step`` shorter than a row (W C bytes)
``wrong_length``      ``data`` not exactly ``step * height`` bytes (truncated or overlong)
====================  =======================================================================================

Rows padded by the sender (``step`` > W C, ``data`` = ``step * height`` bytes) are accepted: the padding is
dropped. ``is_bigendian`` does not matter for 8-bit encodings and is not checked.

No raw-CDR fast path: the templates of :mod:`f2c_ros.wire.cdr_patch` locate float and uint fields by marker
values, which a uint8 pixel array cannot hold uniquely, and the message path is cheap next to the rest of a camera
tick (84 x 84 rgb8 here: ``to_msg`` ~60 us, ``decode`` of the raw bytes ~90 us; a render is ~10 ms, the belief's
image encoders a few ms), so every encode builds the message (counted in ``slow_encodes``) and raw bytes are
deserialised (``slow_decodes``)."""
from __future__ import annotations

from typing import Any

import numpy as np

from f2c_ros.wire.codec import ViewCodec
from f2c_ros.wire.fields import header, stamp_to_ns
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
        if x.dtype.kind in "iu" and x.dtype != np.uint8:         # pixel levels
            x = np.clip(x, 0, 255).astype(np.uint8)
        elif x.dtype != np.uint8:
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
            raise AdapterError("wrong_size", f"{w}: {msg.height}x{msg.width} pixels, expected {H}x{W}")
        row, step, n = W * C, int(msg.step), len(msg.data)
        if step < row:
            raise AdapterError("wrong_size", f"{w}: step {step} bytes, shorter than a row of {W} x {C} = {row}")
        if n != step * H:
            what = "truncated" if n < step * H else "overlong"
            raise AdapterError("wrong_length", f"{w}: data of {n} bytes, {what} (step {step} x height {H} = "
                                               f"{step * H})")
        buf = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(H, step)
        if step != row:
            buf = buf[:, :row]                                    # padded rows: drop the padding
        return np.ascontiguousarray(buf.reshape(H, W, C).transpose(2, 0, 1)), stamp_to_ns(msg.header.stamp)
