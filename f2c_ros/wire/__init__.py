"""The message side: one codec per message type (:mod:`f2c_ros.wire.codec`): the views' (:mod:`f2c_ros.wire.codecs`:
spec check, message <-> view vectors, template encoding and raw decoding) and the contract's other topics'
(:mod:`f2c_ros.wire.contract`: action, belief, observation, episode, reward, skipped, clock); the QoS profiles
(:mod:`f2c_ros.wire.qos`); what they are built on: the field helpers (``fields``), CDR templates and padding
(``cdr_patch``, ``cdr_padding``), raw CDR reads (``raw_views``), the message-class lookup + ROS environment set-up
(``ros_env``), the type names and :class:`~f2c_ros.wire.message_types.AdapterError` (``message_types``). ``adapters``
and ``cdr_template`` are the old entry points, thin wrappers of the codecs kept for the importers not switched
yet."""
