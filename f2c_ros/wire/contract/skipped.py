"""The skipped topic: ``std_msgs/msg/Header``, a sensor's announcement that it sends nothing for a tick: the
header the view's message at that tick would have carried (stamp = the tick, ``frame_id`` = the view name; its
view codec's ``to_msg``). A sensor encodes it (one codec per sensor: :attr:`SkipCodec.view`), the belief node
decodes it (any view) into ``(view name, stamp_ns)``. No raw fast path.
"""
from __future__ import annotations

from typing import Any

from f2c_ros.wire.codec import MessageCodec
from f2c_ros.wire.fields import header, time_to_ns
from f2c_ros.wire.message_types import HEADER, AdapterError

__all__ = ["SkipCodec"]


class SkipCodec(MessageCodec):
    """Skip announcements.

    Args:
        view: The view announced (encoding; '' for a reader, which takes any view's).
        fast: No effect (the type has no raw path).
    """

    type = HEADER

    def __init__(self, view: str = "", *, fast: bool = True) -> None:
        super().__init__("skipped", fast=fast)
        self.view = str(view)

    def to_msg(self, stamp_ns: int) -> Any:
        """The announcement of :attr:`view` for the tick ``stamp_ns``.

        Raises:
            AdapterError: no view (``bad_frame_id``).
        """
        if not self.view:
            raise AdapterError("bad_frame_id", "skipped: the frame_id must name the view (a codec without view)")
        return header(stamp_ns, self.view)

    def from_msg(self, msg: Any) -> tuple[str, int]:
        """``(view name, stamp_ns)`` of an announcement.

        Raises:
            AdapterError: not a Header (``wrong_type``), an empty frame_id (``bad_frame_id``), a stamp before 0 or
                with nanosec >= 1e9 (``bad_stamp``).
        """
        self._check_type(msg)
        if not msg.frame_id:
            raise AdapterError("bad_frame_id", "skipped: the frame_id must name the view")
        return msg.frame_id, time_to_ns(int(msg.stamp.sec), int(msg.stamp.nanosec), self.what)

    def encode(self, stamp_ns: int) -> Any:
        """The message to publish (built: counted in :attr:`slow_encodes`).

        Raises:
            AdapterError: as :meth:`to_msg`; ``bad_stamp`` for a stamp outside [0, 2**31 s).
        """
        try:
            self._check_stamp(stamp_ns)
            self.slow_encodes += 1
            return self.to_msg(stamp_ns)
        except AdapterError as err:
            self._reject(err)
            raise
