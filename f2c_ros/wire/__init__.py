"""The message side: one codec per view message type (:mod:`f2c_ros.wire.codec`, :mod:`f2c_ros.wire.codecs`:
spec check, message <-> view vectors, template encoding and raw decoding), the adapters of the other contract
topics, CDR templates and padding, raw CDR views, and the message-class lookup + ROS environment set-up
(``ros_env``)."""
