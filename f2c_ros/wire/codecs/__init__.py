"""The view codecs, one module per message type (:class:`f2c_ros.wire.codec.ViewCodec` subclasses), and their
registry.

=====================================  ================================  =========================================
type (module)                          field                             values
=====================================  ================================  =========================================
``sensor_msgs/msg/JointState``         ``position|velocity|effort``      that array; ``name`` = the spec's names
(:mod:`.joint_state`)                                                    (a permutation reorders)
``geometry_msgs/msg/TwistStamped``     ``linear.xy`` (any of ``linear``/ the named axes, in order; several groups
(:mod:`.twist_stamped`)                ``angular`` + axes ``xyz``)       joined by ``,``: ``linear.xy,angular.z``)
``f2c_msgs/msg/ViewState``             ``data``                          ``data`` (float32); ``names`` = the spec's
(:mod:`.view_state`)                                                     names (a permutation reorders)
``std_msgs/msg/Float32MultiArray``     ``data``                          ``data``; one layout dim labelled with the
(:mod:`.float32_multi_array`)                                            view name (headerless: stamp ``None``)
``sensor_msgs/msg/LaserScan``          ``ranges``                        ``ranges`` (BipedalWalker lidar geometry:
(:mod:`.laser_scan`)                                                     angles ``i * 1.5 / n``, range in [0, 1])
``sensor_msgs/msg/Image``              ``rgb8`` | ``mono8`` (default by  uint8 ``[C, H, W]`` (C = 3 for rgb8,
(:mod:`.image`)                        the view's channels)              1 for mono8)
=====================================  ================================  =========================================

The registry is :data:`f2c_ros.wire.codec.REGISTRY`, filled by the codec classes as they are defined; this package
imports every module in its folder (no list to keep up to date), so adding a message type is one module here (and
its test: ``tests/test_codecs.py`` runs over the registry). The codecs of the contract's other topics (action,
belief, observation, episode, reward, skipped, clock) are :mod:`f2c_ros.wire.contract`'s.
"""
from __future__ import annotations

import importlib
import pkgutil
from typing import Any

from f2c_ros.wire.codec import REGISTRY, SensorSpecLike, ViewCodec
from f2c_ros.wire.message_types import AdapterError

__all__ = ["SUPPORTED_TYPES", "ViewCodec", "check_spec", "codec_class", "codec_for", "default_field"]

for _module in pkgutil.iter_modules(__path__):
    importlib.import_module(f"{__name__}.{_module.name}")

SUPPORTED_TYPES: tuple[str, ...] = tuple(REGISTRY)
"""The message types a view can travel in (one codec each)."""


def codec_class(msgtype: str) -> type[ViewCodec] | None:
    """The codec class of ``msgtype``; None for a type no view travels in."""
    return REGISTRY.get(msgtype)


def codec_for(spec: SensorSpecLike, *, fast: bool = True) -> ViewCodec:
    """A codec for ``spec``'s messages (its own counters; fast paths built on first use).

    Raises:
        AdapterError: ``wrong_type`` for an unsupported type.
    """
    cls = REGISTRY.get(spec.type)
    if cls is None:
        raise AdapterError("wrong_type", f"view {spec.view.name!r}: unsupported message type {spec.type!r}")
    return cls(spec, fast=fast)


def default_field(msgtype: str, view: Any) -> str:
    """The field a sensor entry of ``msgtype`` uses when it gives none (``''`` for an unknown type)."""
    cls = REGISTRY.get(msgtype)
    return "" if cls is None else cls.default_field(view)


def check_spec(spec: Any) -> None:
    """Raise :class:`AdapterError` (reason ``wrong_type``) when ``spec`` cannot be adapted: unsupported type, a
    field the type has not, names of the wrong length, an image type for a vector view or back."""
    cls = REGISTRY.get(spec.type)
    if cls is None:
        raise AdapterError("wrong_type", f"sensor {spec.view.name!r}: unsupported message type {spec.type!r}; "
                           f"supported: {list(SUPPORTED_TYPES)}")
    cls.check_spec(spec)
