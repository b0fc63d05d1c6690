"""The old home of :class:`CdrTemplate`, kept for the importers not switched to the codecs yet
(``f2c_ros/nodes/belief_node.py``: ``CdrTemplate.for_belief``, ``CdrTemplate.for_action``). Delete once none is
left.

The template machinery is :mod:`f2c_ros.wire.cdr_patch`; a message's template is its codec's
(:attr:`f2c_ros.wire.codec.MessageCodec.template`): the contract's messages' :mod:`f2c_ros.wire.contract`
(:class:`~f2c_ros.wire.contract.ActionCodec`, :class:`~f2c_ros.wire.contract.BeliefCodec`,
:class:`~f2c_ros.wire.contract.ObservationCodec`), the views' :mod:`f2c_ros.wire.codecs`.
"""
from __future__ import annotations

from collections.abc import Sequence

from f2c_ros.wire import cdr_patch
from f2c_ros.wire.cdr_patch import TemplateField
from f2c_ros.wire.contract import ActionCodec, BeliefCodec, ObservationCodec
from f2c_ros.wire.message_types import ACTION_NAMES

__all__ = ["CdrTemplate", "TemplateField"]


class CdrTemplate(cdr_patch.CdrTemplate):
    """:class:`f2c_ros.wire.cdr_patch.CdrTemplate` plus the old constructors of the contract's templates, each
    the template of the message's codec."""

    @classmethod
    def for_action(cls, names: Sequence[str] = ACTION_NAMES) -> cdr_patch.CdrTemplate | None:
        """``ActionCodec(names).template``: the action JointState's (``effort`` float64) for the joint names
        ``names``; ``encode(action, stamp_ns)``."""
        return ActionCodec(names).template

    @classmethod
    def for_observation(cls, size: int) -> cdr_patch.CdrTemplate | None:
        """``ObservationCodec(size).template``: the simulator observation's (JointState without names,
        ``position`` float64); ``encode(observation, stamp_ns)``."""
        return ObservationCodec(size).template

    @classmethod
    def for_belief(cls, dim: int, views: Sequence[str] = (), frame_id: str = "") -> cdr_patch.CdrTemplate | None:
        """``BeliefCodec(dim, views, frame_id).template``: the belief's (``f2c_msgs/msg/Belief``), fields tick,
        episode, mean, variance, fused: ``encode_fields(stamp_ns, tick, episode, mean, variance, fused)``."""
        return BeliefCodec(dim, views, frame_id).template
