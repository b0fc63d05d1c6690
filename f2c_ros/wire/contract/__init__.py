"""The codecs of the scenario contract's non-view topics, one module per role
(:class:`f2c_ros.wire.codec.MessageCodec` subclasses; the view topics' codecs are :mod:`f2c_ros.wire.codecs`):

===========  =====================================  ==========================================  ====================
role         type                                   codec (module)                              raw fast path
===========  =====================================  ==========================================  ====================
action       ``sensor_msgs/msg/JointState``         :class:`ActionCodec` (:mod:`.action`)       template + reader
belief       ``f2c_msgs/msg/Belief``                :class:`BeliefCodec` (:mod:`.belief`)       template + reader
observation  ``sensor_msgs/msg/JointState``         :class:`ObservationCodec`                   template + reader
                                                    (:mod:`.observation`)
episode      ``f2c_msgs/msg/EpisodeEvent``          :class:`EpisodeCodec` (:mod:`.episode`)     none
reward       ``geometry_msgs/msg/Vector3Stamped``   :class:`RewardCodec` (:mod:`.reward`)       none
skipped      ``std_msgs/msg/Header``                :class:`SkipCodec` (:mod:`.skipped`)        none
clock        ``rosgraph_msgs/msg/Clock``            :class:`ClockCodec` (:mod:`.clock`)         none
===========  =====================================  ==========================================  ====================

Each has ``to_msg`` / ``from_msg``, ``encode`` (bytes from its template where it has one, else the message,
counted in ``slow_encodes``) and ``decode`` (raw bytes or a message object -> ``(values, stamp_ns, checked)``;
raw bytes off the fast path are deserialised, counted in ``slow_decodes``); refusals raise
:class:`~f2c_ros.wire.message_types.AdapterError` and are counted by reason in ``rejected``. Received stamps
before 0 or with ``nanosec`` >= 10**9 are refused (``bad_stamp``), as are outgoing ones outside [0, 2**31 s).
Each module has its test (``tests/test_contract_<role>.py``).
"""
from __future__ import annotations

from f2c_ros.wire.contract.action import ACTION_NAMES, ActionCodec
from f2c_ros.wire.contract.belief import BeliefCodec, BeliefSample
from f2c_ros.wire.contract.clock import ClockCodec
from f2c_ros.wire.contract.episode import EpisodeCodec, EpisodeEvent
from f2c_ros.wire.contract.observation import ObservationCodec
from f2c_ros.wire.contract.reward import RewardCodec, RewardSample
from f2c_ros.wire.contract.skipped import SkipCodec

__all__ = ["ACTION_NAMES", "ActionCodec", "BeliefCodec", "BeliefSample", "ClockCodec", "EpisodeCodec", "EpisodeEvent",
           "ObservationCodec", "RewardCodec", "RewardSample", "SkipCodec"]
