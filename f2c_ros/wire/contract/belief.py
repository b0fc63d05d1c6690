"""The belief topic: ``f2c_msgs/msg/Belief``: ``header.stamp`` = the tick, ``header.frame_id`` = the scenario name,
``tick`` (uint64, the belief node's tick counter), ``episode`` (uint32), ``mean`` (float32 [D]), ``variance``
(float64 [D]: exactly as the node computed it, so ``log`` of it gives the filter's float32 log-variance back),
``views`` (the scenario's view names) and ``fused`` (bool per view: fused at this tick).

The belief node encodes it (the template patches stamp, tick, episode, mean, variance and fused; the frame id
and the view names are fixed), the policy node and the bag reader decode it into a :class:`BeliefSample`.

A codec knows the layout (``dim``, ``views``, ``frame_id``) or leaves parts of it open (``None``: not checked).
A codec that knows all three builds its template and raw reader at once; one that leaves any open (the policy
node: any scenario's belief) reads the first message of a layout the slow way and builds the raw reader for that
layout (once per new layout; ``learn_dims`` limits that to the sizes the reader can use, so hostile messages of
other sizes never cost a build).
"""
from __future__ import annotations

import struct
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from f2c_ros.wire.cdr_patch import CdrTemplate, TemplateField
from f2c_ros.wire.codec import MessageCodec
from f2c_ros.wire.fields import check_vector, f32_array, f64_array, header, time_to_ns, uint_field
from f2c_ros.wire.message_types import BELIEF, AdapterError
from f2c_ros.wire.raw_views import RawViewDecoder

__all__ = ["BeliefCodec", "BeliefSample"]

_U8, _U4 = struct.Struct("<Q"), struct.Struct("<I")


@dataclass(frozen=True, eq=False)
class BeliefSample:
    """One belief message, read (:meth:`BeliefCodec.from_msg`, :meth:`BeliefCodec.decode`)."""

    mean: np.ndarray
    """Belief mean, float32 [D]."""
    variance: np.ndarray
    """Diagonal belief variance, float64 [D] (exactly as sent: ``log`` of it is the filter's log-variance)."""
    stamp_ns: int
    """The tick (sim time)."""
    tick: int = 0
    """The belief node's tick counter (0, 1, ... since it started)."""
    episode: int = 0
    """Index of the episode the tick belongs to."""
    views: tuple[str, ...] = ()
    """The scenario's view names, in its order."""
    fused: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    """bool [V]: ``views[i]`` was fused at this tick."""
    frame_id: str = ""
    """The scenario name (header.frame_id)."""


def _sample(mean: np.ndarray, variance: np.ndarray, stamp_ns: int, tick: int, episode: int, views: tuple[str, ...],
            fused: np.ndarray, frame_id: str) -> BeliefSample:
    """A :class:`BeliefSample` of values already checked, without the frozen dataclass's ``__init__`` (a quarter
    of its cost: the raw read is on the policy node's critical path)."""
    sample = object.__new__(BeliefSample)
    sample.__dict__.update(mean=mean, variance=variance, stamp_ns=stamp_ns, tick=tick, episode=episode, views=views,
                           fused=fused, frame_id=frame_id)
    return sample


class _FastRead:
    """The raw read of one layout: the template's decoder (every fixed byte compared; mean and variance as
    float64, stamp checked) and where tick, episode and fused lie."""

    def __init__(self, tpl: CdrTemplate, dim: int, views: tuple[str, ...], frame_id: str) -> None:
        self.decoder = RawViewDecoder.from_template(tpl, out_dtype=np.float64, fields=("mean", "variance"),
                                                    check_stamp=True)
        (self.tick_at, _, _), = tpl.runs("tick")
        (self.episode_at, _, _), = tpl.runs("episode")
        self.fused = [(o, c) for o, c, _ in tpl.runs("fused")]
        self.dim, self.views, self.frame_id = dim, views, frame_id

    def read(self, data: Any) -> tuple[BeliefSample, int] | None:
        got = self.decoder.decode(data)
        if got is None:
            return None
        x, stamp = got
        D, runs = self.dim, self.fused
        if len(runs) == 1:                         # any byte but 0 is True, as rclpy reads a bool
            fused = np.frombuffer(data, np.uint8, runs[0][1], runs[0][0]).astype(bool)
        elif runs:
            fused = np.concatenate([np.frombuffer(data, np.uint8, c, o) for o, c in runs]).astype(bool)
        else:
            fused = np.zeros(0, bool)
        return _sample(x[:D].astype(np.float32), x[D:], stamp, _U8.unpack_from(data, self.tick_at)[0],
                       _U4.unpack_from(data, self.episode_at)[0], self.views, fused, self.frame_id), stamp


class BeliefCodec(MessageCodec):
    """The belief messages of one layout (or of any, learnt: module docstring).

    Args:
        dim: The latent size D (None: any; checked when given).
        views: The view names (None: any; checked when given; encoding: none when None).
        frame_id: The header frame id, the scenario name (None: any; not checked when reading; encoding: '').
        fast: Template encoding and raw decoding (False: messages built and deserialised).
        learn_dims: With part of the layout open, the sizes whose layout the raw read is built for (None: any).
    """

    type = BELIEF

    def __init__(self, dim: int | None = None, views: Sequence[str] | None = None, frame_id: str | None = None,
                 *, fast: bool = True, learn_dims: Collection[int] | None = None) -> None:
        super().__init__("belief", fast=fast)
        self.dim = None if dim is None else int(dim)
        self.views = None if views is None else tuple(str(v) for v in views)
        self.frame_id = None if frame_id is None else str(frame_id)
        self.learn_dims = None if learn_dims is None else frozenset(int(d) for d in learn_dims)
        self._no_fused = np.zeros(len(self.views or ()), bool)
        self._learnt: tuple[tuple[Any, ...], _FastRead | None] | None = None

    @property
    def fixed_layout(self) -> bool:
        """Size, views and frame id all known: the template and the raw read are built for them."""
        return self.dim is not None and self.views is not None and self.frame_id is not None

    # ------------------------------------------------------------------ message <-> values
    def to_msg(self, mean: Any, variance: Any, stamp_ns: int, *, tick: int = 0, episode: int = 0,
               fused: Any = None) -> Any:
        """The belief message: header stamp ``stamp_ns`` and the codec's frame id, the tick counter and episode
        index, ``mean`` as float32, ``variance`` as float64 (exactly as given), the codec's view names and which
        of them were fused (``fused``: bool per view; None = none).

        Raises:
            AdapterError: mean and variance of different lengths, or not :attr:`dim` values, NaN/Inf, ``fused``
                not one entry per view (``wrong_length``), tick or episode not an unsigned integer of its field
                (``wrong_type``).
        """
        with np.errstate(over="ignore"):               # out of float32 range -> inf: rejected below
            m = np.asarray(mean, dtype=np.float32).reshape(-1)
        d = m.shape[0] if self.dim is None else self.dim
        v = check_vector(variance, m.shape[0], "belief variance", np.float64)   # kept float64, as sent
        m = check_vector(m, d, "belief mean")
        names = list(self.views or ())
        f = self._no_fused if fused is None else np.asarray(fused, dtype=bool).reshape(-1)
        if f.shape[0] != len(names):
            raise AdapterError("wrong_length", f"belief: {f.shape[0]} fused flags for {len(names)} views")
        return self.message_class(header=header(stamp_ns, self.frame_id or ""),
                                  tick=uint_field(tick, 64, "belief tick"),
                                  episode=uint_field(episode, 32, "belief episode"), mean=f32_array(m),
                                  variance=f64_array(v), views=names, fused=f.tolist())

    def from_msg(self, msg: Any) -> tuple[BeliefSample, int]:
        """``(sample, stamp_ns)`` of a belief message; :attr:`dim` and :attr:`views`, when set, are checked.

        Raises:
            AdapterError: not a Belief (``wrong_type``), mean or variance of another length, or ``fused`` not one
                flag per view (``wrong_length``), NaN/Inf (``non_finite``), other view names (``wrong_names``), a
                stamp before 0 or with nanosec >= 1e9 (``bad_stamp``).
        """
        self._check_type(msg)
        m = np.asarray(msg.mean, dtype=np.float32)
        d = len(m) if self.dim is None else self.dim
        mean = check_vector(m, d, "belief mean")
        var = check_vector(np.asarray(msg.variance, dtype=np.float64), d, "belief variance", np.float64)
        names = tuple(msg.views)
        if self.views is not None and names != self.views:
            raise AdapterError("wrong_names", f"belief: views {list(names)}, expected {list(self.views)}")
        fused = np.asarray(msg.fused, dtype=bool).reshape(-1)
        if fused.shape[0] != len(names):
            raise AdapterError("wrong_length", f"belief: {fused.shape[0]} fused flags for {len(names)} views")
        stamp = time_to_ns(int(msg.header.stamp.sec), int(msg.header.stamp.nanosec), self.what)
        return BeliefSample(mean, var, stamp, int(msg.tick), int(msg.episode), names, fused,
                            str(msg.header.frame_id)), stamp

    # ------------------------------------------------------------------ the fast paths
    def _make_template(self) -> CdrTemplate | None:
        if not self.fixed_layout or self.dim < 1:
            return None
        fields = [TemplateField("tick", "<u8", 1), TemplateField("episode", "<u4", 1),
                  TemplateField("mean", "<f4", self.dim), TemplateField("variance", "<f8", self.dim, exact=True),
                  TemplateField("fused", "?", len(self.views))]

        def build(v: Any, t: int) -> Any:
            return self.to_msg(v["mean"], v["variance"], t, tick=v["tick"], episode=v["episode"], fused=v["fused"])

        return CdrTemplate.locate_fields(build, self.message_class, fields, stamped=True, what=self.what)

    @cached_property
    def _fast(self) -> _FastRead | None:
        """The raw read of the codec's own layout (a fixed one)."""
        tpl = self.template
        return None if tpl is None else _FastRead(tpl, self.dim, self.views, self.frame_id)

    @property
    def decoder(self) -> RawViewDecoder | None:  # type: ignore[override]
        """The raw decoder of the layout read fast now (the codec's, or the one learnt last; ``None``: none)."""
        read = self._fast if self.fixed_layout else (None if self._learnt is None else self._learnt[1])
        return None if read is None else read.decoder

    @property
    def decodes_raw(self) -> bool:
        """Raw messages are read without deserialising them: a fixed layout, when it was pinned down; an open
        one, from the first message of each layout on (``fast``)."""
        return self._fast is not None if self.fixed_layout else self.fast

    def _decode_raw(self, data: Any) -> tuple[BeliefSample, int] | None:
        read = self._fast if self.fixed_layout else (None if self._learnt is None else self._learnt[1])
        return None if read is None else read.read(data)

    def _learn(self, msg: Any, sample: BeliefSample) -> None:
        if self.fixed_layout or not self.fast:
            return
        D = len(sample.mean)
        if D < 1 or (self.learn_dims is not None and D not in self.learn_dims):
            return
        key = (D, sample.views, sample.frame_id)
        if self._learnt is None or self._learnt[0] != key:
            tpl = BeliefCodec(D, sample.views, sample.frame_id).template
            self._learnt = (key, None if tpl is None else _FastRead(tpl, D, sample.views, sample.frame_id))

    def encode(self, mean: Any, variance: Any, stamp_ns: int, *, tick: int = 0, episode: int = 0,
               fused: Any = None) -> Any:
        """What to publish: the canonical CDR bytes of :meth:`to_msg`'s message (the template of a fixed layout),
        or that message (counted in :attr:`slow_encodes`).

        Raises:
            AdapterError: as :meth:`to_msg`; ``bad_stamp`` for a stamp outside [0, 2**31 s).
        """
        try:
            self._check_stamp(stamp_ns)
            tpl = self.template
            if tpl is not None:
                return tpl.encode_fields(stamp_ns, tick, episode, mean, variance,
                                         self._no_fused if fused is None else fused)
            self.slow_encodes += 1
            return self.to_msg(mean, variance, stamp_ns, tick=tick, episode=episode, fused=fused)
        except AdapterError as err:
            self._reject(err)
            raise

    def __repr__(self) -> str:
        return f"BeliefCodec(D={self.dim}, views={self.views}, frame_id={self.frame_id!r})"
