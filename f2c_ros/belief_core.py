"""The belief node's logic without rclpy: per-view buffers, the time window, validation, fusion, health.

:class:`BeliefCore` holds at most the NEWEST accepted message of each view. At a tick ``t`` (sim time,
integer nanoseconds) a view is PRESENT iff its buffered stamp lies in ``(t - window, t]``
(``config/bipedal_ros.yaml`` ``belief.window_s``). That rule, with the stamp checks below, is
:class:`f2c_ros.presence.Presence`, which :mod:`f2c_ros.bags.bag_dataset` applies to bags too. The present views
and the transition prior are fused by Eq. 11 (:class:`f2c_core.fast_step.NumpyBeliefFilter`, or
:meth:`f2c_core.mvssm.MVSSM.step` through :class:`TorchBeliefFilter` when the model has image views), with the
previous action ``a_{t-1}`` as the gym wrapper :class:`sim_bridges.multiview.BeliefObservation` feeds it:
zeros after :meth:`BeliefCore.reset`, then the last action received, encoded by the scenario's
:class:`f2c_core.actions.ActionEncoding` (a continuous action clipped to the simulator's box, a multi-discrete
action as the concatenated one-hots of its components). A tick with no view present is a pure prediction of
the prior.

Validation (:meth:`BeliefCore.on_view`): a message is REJECTED, counted per view and reason, and the
reason returned (never raised) when

==================  =================================================================================
reason              when
==================  =================================================================================
(caller's string)   the message adapter already refused it (e.g. ``wrong_encoding`` for an image)
``malformed``       the values are not a numeric array (or anything else unexpected went wrong)
``wrong_length``    a vector view with the wrong number of floats
``wrong_shape``     an image view whose size is not C*H*W
``non_finite``      NaN or +-Inf among the values
``no_clock``        a headerless message before any sim time is known (it cannot be stamped)
``bad_stamp``       a negative stamp
``future``          the stamp is more than ``max_future_s`` ahead of the sim clock
``duplicate``       the same stamp as the view's last accepted message
``late``            stamp <= last tick - window: it can never be inside a future tick's window
``out_of_order``    older than the view's last accepted (buffered) message
==================  =================================================================================

Checks run in that order; the first failing one is the reason (the stamp checks, ``no_clock`` on, are
:meth:`f2c_ros.presence.Presence.check`). Headerless messages (``stamp_ns=None``)
are stamped with the current sim time at receipt. Unknown view names are counted in
:attr:`BeliefCore.unknown_views`.

Lockstep support (:meth:`BeliefCore.ready`): a view is EXPECTED at the next tick once it delivered a
message (and its sensor publishes at every tick); an expected view that is not fresh at a tick (no new
message inside the window: its sensor died, dropped a tick or was too late) stops being expected until
its next message, so a dead sensor costs the node's ``wait_s`` once and is then simply masked. The same
holds for the action of the previous tick (the policy node's answer).

Announced skips (:meth:`BeliefCore.on_skip`): a sensor that sends nothing for a tick on purpose (a
missing-view pattern, dropout, decimation; :mod:`f2c_ros.nodes.sensor`) says so on the skipped topic. A skip
stamped inside a tick's window answers that tick's wait for the view: the tick fuses as soon as every
expected view delivered a message or a skip, with no ``wait_s`` timeout, and the view stays expected (its
sensor is alive and on time), so its next message is waited for again rather than raced. A skip never
changes what is present: presence is the window rule above, nothing else.
"""
from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from f2c_core.actions import ActionEncoding, InvalidAction
from f2c_core.view_information import innovation, leave_one_out_kl, prior_consistency
from f2c_core.views import ViewSpec

from .presence import Presence

__all__ = [
    "GATE_SPACES",
    "BeliefCore",
    "BeliefFilter",
    "NumpyFilterAdapter",
    "REASONS",
    "TorchBeliefFilter",
    "ViewHealth",
    "ViewStatus",
    "as_belief_filter",
    "make_belief_filter",
]

GATE_SPACES = ("latent", "observation")
"""What consistency gating compares (:class:`BeliefCore` ``gate_space``)."""

REASONS = ("malformed", "wrong_length", "wrong_shape", "non_finite", "no_clock", "bad_stamp", "future",
           "duplicate", "late", "out_of_order")
"""The core's own rejection reasons, in the order they are checked (callers may add their own)."""

LATE_AFTER = 2
"""A view whose last LATE_AFTER messages each came after their tick was fused is a late sensor (``latency_s``, or
slower than the tick): lockstep stops waiting for it until a message comes in time. One message after its tick
(the reading of a tick that stalled past ``wait_s``) does not stop the wait, so a one-off stall costs one tick."""
_F32 = np.float32
_NS = 1_000_000_000


# ---------------------------------------------------------------------------------------------- filters
@runtime_checkable
class BeliefFilter(Protocol):
    """What :class:`BeliefCore` needs from a one-stream filter (batch 1, Eq. 11)."""

    view_names: list[str]
    latent_dim: int
    action_dim: int
    clamp_hits: int
    """Ticks whose fused mean reached +-MEAN_LIMIT (f2c_core.gaussian): a diverging belief the clamp hid."""

    def reset(self) -> None:
        """Start an episode: the next step uses the N(0, I) prior."""

    def step_views(self, prev_action: np.ndarray, views: Mapping[str, np.ndarray | None],
                   mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fuse the prior r^0(. | s_{t-1}, a_{t-1}) with the views whose mask entry is true -> (mean, logvar)."""


class NumpyFilterAdapter:
    """:class:`f2c_core.fast_step.NumpyBeliefFilter` behind the :class:`BeliefFilter` interface.

    Work is spread over the tick so that little is left when its last message arrives (the latency that
    counts in a control loop): :meth:`view_arrived` runs a view's encoder r^v as its message is buffered,
    :meth:`action_known` computes the next tick's prior r^0 once a_{t-1} is known, and :meth:`step_views`
    only encodes the present views that were not announced, then fuses (Eq. 11). Results equal one
    ``NumpyBeliefFilter.step`` exactly (tests/test_fast_step.py).
    """

    def __init__(self, filt: Any) -> None:
        self.filter = filt
        self.view_names = list(filt.view_names)
        self.latent_dim = int(filt.latent_dim)
        self.action_dim = int(filt.action_dim)
        self._encoded: list[Any] = [None] * len(self.view_names)  # the buffer each view's encoding was made from

    def reset(self) -> None:
        """Restart the filter (N(0, I) prior at the next step); view encodings stay (they hold no belief)."""
        self.filter.reset()

    @property
    def clamp_hits(self) -> int:
        """Ticks whose fused mean reached +-MEAN_LIMIT (``NumpyBeliefFilter.clamp_hits``)."""
        return int(self.filter.clamp_hits)

    def view_arrived(self, i: int, values: np.ndarray) -> None:
        """View ``i``'s buffer now holds ``values`` (the caller updates it in place only together with this
        call): encode it now."""
        self.filter.encode_view(i, values)
        self._encoded[i] = values

    def kept_experts(self) -> Any:
        """The expert rows the last step fused (every view's encoding and the prior), a kept tick's
        (``NumpyBeliefFilter.experts_state``)."""
        return self.filter.experts_state()

    def late_view_into(self, kept: Any, i: int) -> None:
        """Write view ``i``'s current encoding (a late message's, encoded on arrival) into kept experts."""
        self.filter.view_state_into(kept, i)

    def save_experts(self) -> Any:
        """The current expert rows and which buffer each view's encoding was made from, for :meth:`load_experts`
        (a re-filter fuses kept ticks through the same buffers, then puts the coming tick's back)."""
        return self.filter.experts_state(), list(self._encoded)

    def load_experts(self, saved: Any) -> None:
        self.filter.set_experts_state(saved[0])
        self._encoded[:] = saved[1]

    def step_kept(self, prev_action: np.ndarray, kept: Any, mask: np.ndarray, prior_kept: bool
                  ) -> tuple[np.ndarray, np.ndarray]:
        """Fuse a kept tick again from its expert rows ``kept`` (:meth:`kept_experts`, a late view written in):
        nothing is encoded; ``prior_kept``: the belief it is fused from is the one its prior was made from (the
        first re-filtered tick), so the prior is not run again (the MLP prior). The prior this step fused is
        written back into ``kept``."""
        filt = self.filter
        filt.set_experts_state(kept, prev_action if prior_kept else None)
        out = filt.step_encoded(prev_action, mask)
        if not prior_kept:
            filt.prior_state_into(kept)
        return out

    def action_known(self, action: np.ndarray) -> None:
        """a_{t-1} of the next tick is ``action``: compute that tick's prior now."""
        self.filter.prepare_prior(action)

    def step_views(self, prev_action: np.ndarray, views: Mapping[str, np.ndarray | None],
                   mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fuse the present views (encoding those not announced with :meth:`view_arrived`) with the prior;
        returns read-only views of the filter's buffers."""
        self._encode_present(views, mask)
        return self.filter.step_encoded(prev_action, mask)

    def _encode_present(self, views: Mapping[str, np.ndarray | None], mask: np.ndarray) -> None:
        encoded = self._encoded
        for i, name in enumerate(self.view_names):
            if mask[i]:
                x = views[name]
                if encoded[i] is not x:
                    self.view_arrived(i, x)

    def experts(self, prev_action: np.ndarray, views: Mapping[str, np.ndarray | None],
                mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The experts of the coming :meth:`step_views` with ``prev_action``, before fusing: (mu [V + 1, D],
        precision [V + 1, D]), rows in spec order (rows of views not in ``mask`` are stale), the last row the
        tick's prior (``NumpyBeliefFilter.experts``). The step then reuses all of it (exactly the same result)."""
        self._encode_present(views, mask)
        self.filter.prepare_step(prev_action)
        return self.filter.experts()

    def fused_precision(self) -> np.ndarray:
        """The last step's fused precision [D] (the sum of Eq. 11, EPS included)."""
        return self.filter.precision

    def snapshot(self) -> Any:
        """The belief state, for :meth:`restore` (re-filtering)."""
        return self.filter.snapshot()

    def restore(self, state: Any) -> None:
        """Continue from a :meth:`snapshot`."""
        self.filter.restore(state)


class TorchBeliefFilter:
    """:meth:`f2c_core.mvssm.MVSSM.step` for one stream: the path for models with image views.

    Slower than the numpy filter (torch's per-op dispatch at batch 1) but exact for every view kind.
    Image views are given as arrays [C, H, W] (uint8 in [0, 255] or float in [0, 1]).
    """

    def __init__(self, model: Any) -> None:
        import torch

        self.torch = torch
        self.model = model.eval()
        self.view_names = [v.name for v in model.views]
        self.latent_dim = int(model.cfg.latent_dim)
        self.action_dim = int(model.action_dim)
        self._image_names = {v.name for v in model.image_views}
        self._belief: Any = None
        self._prepared: Any = None              # (mu_v, lv_v, prior_mu, prior_lv, hidden) of the coming step
        from f2c_core.gaussian import MEAN_LIMIT

        self._limit = float(MEAN_LIMIT)
        self.clamp_hits = 0
        """Steps whose fused mean reached +-MEAN_LIMIT in some dimension."""

    def reset(self) -> None:
        """Forget the belief: the next step uses the N(0, I) prior (``MVSSM.step(belief=None)``)."""
        self._belief = None
        self._prepared = None

    def _prepare(self, prev_action: np.ndarray, views: Mapping[str, np.ndarray | None], mask: np.ndarray) -> None:
        """Encode the views and run the prior of the coming step (what ``MVSSM.step`` does before it fuses)."""
        torch = self.torch
        model = self.model
        obs = {n: (None if x is None else (x[None] if n in self._image_names else x)) for n, x in views.items()}
        with torch.inference_mode():
            vec, images = model.pack_views(obs, (1,))
            a = torch.as_tensor(np.asarray(prev_action, _F32)).reshape(1, self.action_dim)
            mu_v, lv_v = model.encode_views(vec, images)
            hidden = None
            if self._belief is None or model.cfg.transition == "none":
                prior_mu, prior_lv = vec.new_zeros(1, self.latent_dim), vec.new_zeros(1, self.latent_dim)
            else:
                prior_mu, prior_lv, hidden = model.transition(self._belief.mean, a, self._belief.hidden)
        self._prepared = (mu_v, lv_v, prior_mu, prior_lv, hidden)

    def experts(self, prev_action: np.ndarray, views: Mapping[str, np.ndarray | None],
                mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(mu [V + 1, D], precision [V + 1, D]) of the coming step's experts, views in spec order, the prior last;
        the next :meth:`step_views` fuses exactly these."""
        self._prepare(prev_action, views, mask)
        mu_v, lv_v, prior_mu, prior_lv, _ = self._prepared
        order = self.model._to_spec_order
        mu = np.concatenate([order(mu_v)[:, 0].numpy(), prior_mu.numpy()], 0)
        prec = np.exp(-np.concatenate([order(lv_v)[:, 0].numpy(), prior_lv.numpy()], 0))
        return mu, prec

    def snapshot(self) -> Any:
        """The belief (immutable tensors), for :meth:`restore` (re-filtering)."""
        return self._belief

    def restore(self, state: Any) -> None:
        """Continue from a :meth:`snapshot`."""
        self._belief = state
        self._prepared = None

    def fused_precision(self) -> np.ndarray:
        """The last step's fused precision [D] (``exp(-logvar)``)."""
        return np.exp(-self._belief.logvar[0].numpy().astype(np.float64))

    def step_views(self, prev_action: np.ndarray, views: Mapping[str, np.ndarray | None],
                   mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One ``MVSSM.step`` at batch 1 -> (mean [D], logvar [D]) as float32 numpy arrays (using what
        :meth:`experts` prepared for this step, when it ran)."""
        torch = self.torch
        from f2c_core.gaussian import fuse
        from f2c_core.mvssm import Belief

        if self._prepared is None:
            self._prepare(prev_action, views, mask)
        mu_v, lv_v, prior_mu, prior_lv, hidden = self._prepared
        self._prepared = None
        with torch.inference_mode():
            m = torch.as_tensor(np.asarray(mask, _F32)).reshape(1, len(self.view_names))
            mu, logvar = fuse(prior_mu, prior_lv, mu_v, lv_v, self.model._internal_mask(m))
            self._belief = Belief(mu, logvar, hidden)
        mean = self._belief.mean[0].numpy()
        if np.abs(mean).max() >= self._limit:
            self.clamp_hits += 1
        return mean, self._belief.logvar[0].numpy()


def make_belief_filter(model: Any) -> BeliefFilter:
    """The fastest exact filter for ``model``: numpy (vector views only) or torch (image views)."""
    if getattr(model, "image_views", None):
        return TorchBeliefFilter(model)
    from f2c_core.fast_step import NumpyBeliefFilter

    return NumpyFilterAdapter(NumpyBeliefFilter.from_model(model))


def as_belief_filter(filt: Any) -> BeliefFilter:
    """Accept a :class:`BeliefFilter`, a ``NumpyBeliefFilter`` or an ``MVSSM`` and return a :class:`BeliefFilter`."""
    if hasattr(filt, "step_views"):
        return filt
    if hasattr(filt, "pack") and hasattr(filt, "step") and hasattr(filt, "view_names"):
        return NumpyFilterAdapter(filt)
    if hasattr(filt, "views") and hasattr(filt, "step"):
        return make_belief_filter(filt)
    raise TypeError(f"not a belief filter: {type(filt).__name__} (expected NumpyBeliefFilter, MVSSM or an "
                    "object with reset() and step_views())")


# ---------------------------------------------------------------------------------------------- health
@dataclass
class ViewHealth:
    """Counters of one view (cumulative since the core was built; :meth:`BeliefCore.reset` keeps them)."""

    received: int = 0
    """Messages handed to :meth:`BeliefCore.on_view`."""
    accepted: int = 0
    """Messages that passed validation (buffered)."""
    rejected: dict[str, int] = field(default_factory=dict)
    """Rejected messages by reason."""
    present_ticks: int = 0
    """Ticks at which the view was inside the window."""
    missing_ticks: int = 0
    """Ticks at which it was not (masked)."""
    skips: int = 0
    """Skip announcements accepted (:meth:`BeliefCore.on_skip`: the sensor sends nothing for that tick)."""
    skips_ignored: int = 0
    """Skip announcements ignored (late, from the future, before any clock, negative stamp)."""
    present: bool = False
    """Whether it was present at the last tick."""
    age_s: float | None = None
    """Last tick time minus the buffered message's stamp (sim seconds) at the last tick; None without one."""
    last_receive_ns: int | None = None
    """Receive time (the caller's wall clock) of the last accepted message."""
    last_rejection: str | None = None
    """Reason of the latest rejection."""
    inconsistent_ticks: int = 0
    """Ticks at which the view was present but masked by consistency gating (its posterior too far from the prior)."""
    consistency: float | None = None
    """Its consistency statistic c_v with the prior at the last tick it was present after the first tick of an
    episode (:func:`f2c_core.view_information.prior_consistency`; computed with gating or view information on)."""
    inconsistent_since_ns: int | None = None
    """Sim time of the first tick of the current run of inconsistent ticks (None: consistent at its last check)."""
    faulty: bool = False
    """Inconsistent for ``fault_after_s`` of sim time without a consistent tick in between (diagnostics ERROR)."""
    frozen: bool = False
    """Masked at the last tick because its reading had not changed for ``frozen_after_s``."""
    late: int = 0
    """Messages accepted after their tick was fused (``history_s``): fused into that tick by re-filtering."""
    information: float = 0.0
    """What it added to the last tick's belief: KL(fused || fused without it), nats (0 when not fused)."""
    receive_times: deque[int] = field(default_factory=deque, repr=False)
    """Receive times of the accepted messages of the last ``rate_window_s``."""

    @property
    def rejected_total(self) -> int:
        """All rejections of this view."""
        return sum(self.rejected.values())


@dataclass(frozen=True)
class ViewStatus:
    """One view's health report (what the node turns into a ``diagnostic_msgs/DiagnosticStatus``)."""

    name: str
    level: str
    """``OK``, ``WARN`` (missing at the last tick, or missing ticks / rejections / inconsistent ticks since the
    last report), ``ERROR`` (faulty: inconsistent with the prior for ``fault_after_s``) or ``STALE`` (no accepted
    message for ``stale_after_s`` wall seconds, or none yet)."""
    message: str
    values: dict[str, str]


@dataclass
class TickRecord:
    """One fused tick kept for re-filtering (``history_s``)."""

    t_ns: int
    action: np.ndarray
    """a_{t-1} the tick was fused with (encoded)."""
    mask: np.ndarray
    """Which views it fused (a late message sets its entry)."""
    values: list[np.ndarray | None]
    """The values fused per view (copies)."""
    stamps: list[int | None]
    """Their stamps."""
    state: Any
    """The filter's belief before this tick (:meth:`NumpyFilterAdapter.snapshot`)."""
    encodings: Any = None
    """The expert rows the tick fused (:meth:`NumpyFilterAdapter.kept_experts`: each view's encoding, a late
    message's written in on arrival, and the prior; None for a filter without them): a re-filter step fuses them
    again and encodes nothing."""


# ---------------------------------------------------------------------------------------------- the core
class BeliefCore:
    """Buffers, validates and fuses the views of one belief stream (see the module docstring).

    Args:
        views: The model's views, in its spec order (masks and ``tick`` outputs use this order).
        filter: A ``NumpyBeliefFilter``, an ``MVSSM`` or any :class:`BeliefFilter` over the same views.
        window_s: A view is present at tick t iff its buffered stamp is in (t - window_s, t] (sim seconds).
        max_future_s: Stamps more than this ahead of the sim clock are rejected as ``future``.
        action_dim: Size of the model's a_{t-1} (default: the filter's).
        action_clip: Without ``action_encoding``: received actions are ``action_dim`` floats, clipped to
            [-action_clip, action_clip] as the simulator applies them (BipedalWalker and the gym wrapper clip to
            [-1, 1]); None = no clipping.
        action_encoding: How a received action becomes a_{t-1} (:class:`f2c_core.actions.ActionEncoding`; the
            scenario's :meth:`f2c_ros.scenario.ActionSpec.encoding`): a multi-discrete action (integers in
            ``[0, nvec)``, else rejected ``not_integer`` / ``out_of_range``) as one-hots. Its ``dim`` must be the
            filter's ``action_dim``; ``action_clip`` is then not used.
        waited_views: Views :meth:`ready` may wait for (default all; leave out sensors slower than the tick rate).
        rate_window_s: Sliding window (wall seconds) of the per-view message rate.
        stale_after_s: A view with no accepted message for this long (wall seconds) reports ``STALE``.
        latency_window: Number of recent ticks the step-latency p50/max are computed over.
        clock_ns: Wall clock for latencies (``time.perf_counter_ns``).
        gate_thresholds: Consistency gating: view -> threshold on its statistic c_v with the tick's prior
            (:func:`f2c_core.view_information.prior_consistency`); a present view above it is masked for that
            tick and counted ``inconsistent``. Views not listed are never gated; None / empty = gating off. The
            first tick of an episode (prior N(0, I), no transition yet) is not gated.
        gate_space: What gating compares: ``latent`` (c_v, the view's posterior r^v against the tick's prior r^0)
            or ``observation`` (e_v, the view's reading against its decoding from the prior mean,
            :func:`f2c_core.view_information.innovation`; needs ``predictor``).
        predictor: ``gate_space='observation'``: prior mean [D] -> view -> (predicted reading, scale) for the gated
            views (:meth:`f2c_ros.virtual_views.VirtualViews.predict`).
        fault_after_s: A gated view inconsistent at every check for this long (sim seconds) is ``faulty``.
        history_s: Re-filtering: keep the ticks of the last ``history_s`` sim seconds (belief state, a_{t-1}, views,
            masks); a message stamped inside such a tick's window that arrives after the tick was fused (a
            sensor's latency, a slow link) is accepted, put into that tick, and the ticks from there are filtered
            again before the next tick, so the next belief includes it. 0 = such messages are rejected ``late``.
        frozen_after_s: view -> seconds: a view whose reading stays bit-identical for this long (sim time) is
            masked as inconsistent too (a frozen driver; only for views whose real readings never repeat exactly).
        view_information: Compute each fused view's information (KL from the fused belief to the belief fused
            without it, :func:`f2c_core.view_information.leave_one_out_kl`) in :meth:`settle`, after the tick.
    """

    def __init__(self, views: Sequence[ViewSpec], filter: Any, window_s: float, max_future_s: float, *,
                 action_dim: int | None = None, action_clip: float | None = 1.0,
                 action_encoding: ActionEncoding | None = None, waited_views: Sequence[str] | None = None,
                 rate_window_s: float = 2.0, stale_after_s: float = 1.0, latency_window: int = 1000,
                 clock_ns: Callable[[], int] = time.perf_counter_ns,
                 gate_thresholds: Mapping[str, float] | None = None, fault_after_s: float = 1.0,
                 view_information: bool = False, gate_space: str = "latent",
                 frozen_after_s: Mapping[str, float] | None = None, history_s: float = 0.0,
                 predictor: Callable[[np.ndarray], Mapping[str, tuple[np.ndarray, np.ndarray]]] | None = None
                 ) -> None:
        self.views = list(views)
        self.filter = as_belief_filter(filter)
        # optional early work of the filter (NumpyFilterAdapter): encode a view on arrival, prepare the prior
        self._view_arrived = getattr(self.filter, "view_arrived", None) or (lambda i, values: None)
        self._action_known = getattr(self.filter, "action_known", None) or (lambda action: None)
        names = [v.name for v in self.views]
        if names != list(self.filter.view_names):
            raise ValueError(f"the filter's views {list(self.filter.view_names)} differ from the core's views {names}")
        self.presence = Presence(len(names), window_s, max_future_s, history_s)   # the window and the stamp checks
        self.history_ns = self.presence.history_ns
        self.history: deque[TickRecord] = deque()
        """The kept ticks, oldest first (``history_s``)."""
        self._cache_encodings = hasattr(self.filter, "step_kept")   # TickRecord.encodings (the numpy filter)
        self._dirty: int | None = None           # index into history of the first tick a late message changed
        self.refilters = 0
        """Re-filterings done (one per tick that found late messages)."""
        self.refiltered_steps = 0
        """Belief steps re-run by them."""
        self.names = names
        self.index = {n: i for i, n in enumerate(names)}
        self.window_ns = self.presence.window_ns
        self.max_future_ns = self.presence.max_future_ns
        self.action_dim = int(action_dim if action_dim is not None else self.filter.action_dim)
        if action_encoding is None:
            self.action_clip = None if action_clip is None or action_clip <= 0 else float(action_clip)
            clip = self.action_clip
            action_encoding = (ActionEncoding(self.action_dim) if clip is None
                               else ActionEncoding(self.action_dim, -clip, clip))
        else:
            self.action_clip = None
            if action_encoding.dim != self.action_dim:
                raise ValueError(f"the action encoding gives {action_encoding.dim} floats, the model's a_{{t-1}} has "
                                 f"{self.action_dim}")
        self.action_encoding = action_encoding
        """Received action (as on the wire) -> a_{t-1} (what the filter is fed)."""
        waited = names if waited_views is None else list(waited_views)
        unknown = set(waited) - set(names)
        if unknown:
            raise ValueError(f"waited_views {sorted(unknown)} are not views of the model {names}")
        self.rate_window_ns = int(rate_window_s * _NS)
        self.stale_after_ns = int(stale_after_s * _NS)
        self.clock_ns = clock_ns

        V = len(names)
        self._kind = [v.kind for v in self.views]
        self._shape = [tuple(v.shape) for v in self.views]
        self._size = [int(v.size) for v in self.views]
        self._buf: list[np.ndarray | None] = [None] * V     # newest accepted values per view (stamps: presence)
        self._fresh = [False] * V                           # accepted since the last tick
        self._after_tick = [0] * V                          # messages in a row that came after their tick
        self._skip: list[int | None] = [None] * V           # stamp of the newest announced skip not yet settled
        self._waitable = [n in waited for n in names]
        self._expected = list(self._waitable)               # lockstep: wait for these at the next tick
        self._mask = np.zeros(V, bool)
        self._values: dict[str, np.ndarray | None] = dict.fromkeys(names)   # what fuse_tick hands the filter
        self._unsettled: np.ndarray | None = None           # mask of a fused tick whose settle() is pending
        self.health = {n: ViewHealth() for n in names}
        self.unknown_views: dict[str, int] = {}

        thresholds = dict(gate_thresholds or {})
        unknown = set(thresholds) - set(names)
        if unknown:
            raise ValueError(f"gate_thresholds name views {sorted(unknown)} the model does not have ({names})")
        for n, thr in thresholds.items():
            if not float(thr) > 0:
                raise ValueError(f"gate threshold of view {n!r} must be > 0, got {thr}")
        self.gate_threshold = np.array([float(thresholds.get(n, np.inf)) for n in names])
        """Per view (spec order): the consistency threshold; inf = not gated."""
        self.gating = bool(thresholds)
        if gate_space not in GATE_SPACES:
            raise ValueError(f"gate_space must be one of {GATE_SPACES}, got {gate_space!r}")
        if gate_space == "observation" and self.gating and predictor is None:
            raise ValueError("gate_space='observation' needs a predictor (the model's decoders)")
        self.gate_space = gate_space
        self._predictor = predictor
        frozen = dict(frozen_after_s or {})
        unknown = set(frozen) - set(names)
        if unknown:
            raise ValueError(f"frozen_after_s names views {sorted(unknown)} the model does not have ({names})")
        self._frozen_ns: list[int | None] = [None if n not in frozen else int(float(frozen[n]) * _NS) for n in names]
        self._unchanged_since: list[int | None] = [None] * V   # stamp of the first of the identical readings
        self.gating = self.gating or bool(frozen)
        if not fault_after_s >= 0:
            raise ValueError(f"fault_after_s must be >= 0, got {fault_after_s}")
        self.fault_after_ns = int(fault_after_s * _NS)
        self.view_information = bool(view_information)
        if (self.gating or self.view_information) and not hasattr(self.filter, "experts"):
            raise ValueError(f"{type(self.filter).__name__} does not expose its experts: gating and view "
                             "information need a NumpyFilterAdapter or a TorchBeliefFilter")
        self.information = np.zeros(V)
        """Per view (spec order): nats it added to the last tick's belief (``view_information``; 0 = not fused)."""
        self.consistency = np.full(V, np.nan)
        """Per view: c_v at the last tick (NaN where not computed: absent, first tick, features off)."""
        self.gated = np.zeros(V, bool)
        """Per view: masked by gating at the last tick."""
        self._experts: tuple[np.ndarray, np.ndarray] | None = None   # the last tick's (mu, precision) [V + 1, D]
        self._fused_mask: np.ndarray | None = None
        self._fused_mean: np.ndarray | None = None

        self._action = np.zeros(self.action_dim, _F32)
        self._action_stamp: int | None = None
        self._early_actions: list[tuple[int, np.ndarray]] = []   # answers to ticks not fused yet (a replay)
        self._action_fresh = False
        self._action_expected = False
        self.action_received = 0
        self.action_accepted = 0
        self.action_rejected: dict[str, int] = {}

        self.episode_start_ns: int | None = None
        self.ticks = 0
        self.ticks_in_episode = 0
        self.episodes = 0
        self.time_jumps = 0
        self._latency_us: deque[float] = deque(maxlen=int(latency_window))
        self._reported = {n: (0, 0, 0) for n in names}    # (missing_ticks, rejected, inconsistent) at the last report
        self.filter.reset()

    @property
    def last_tick_ns(self) -> int | None:
        """The last fused tick (sim ns); None before any and after a :meth:`time_jump`."""
        return self.presence.last_tick_ns

    @property
    def _stamp(self) -> list[int | None]:
        """Stamps of the buffered messages per view (None = nothing buffered)."""
        return self.presence.stamps

    # ------------------------------------------------------------------ inputs
    def _late_message(self, i: int, arr: np.ndarray, stamp: int) -> None:
        """A message of view ``i`` for ticks already fused: put it into every kept tick whose window holds it and
        that had no newer message of the view; those ticks are filtered again before the next one."""
        w = self.window_ns
        copy = None
        for k, r in enumerate(self.history):
            if r.t_ns - w < stamp <= r.t_ns and (r.stamps[i] is None or r.stamps[i] < stamp):
                if copy is None:
                    copy = np.array(arr, copy=True)
                r.values[i], r.stamps[i] = copy, stamp
                r.mask[i] = True
                if r.encodings is not None:       # encoded on arrival (on_view): kept, not encoded again
                    self.filter.late_view_into(r.encodings, i)
                if self._dirty is None or k < self._dirty:
                    self._dirty = k

    def _refilter(self) -> None:
        """Filter the kept ticks again from the first one a late message changed, with what they hold now. With
        the numpy filter each kept tick's expert rows are fused again (nothing is encoded: the late message was on
        arrival), and the first one's prior too (its belief did not change; the MLP prior)."""
        k = self._dirty
        self._dirty = None
        hist = self.history
        filt = self.filter
        cached = self._cache_encodings
        saved = filt.save_experts() if cached else None     # the views' encodings of the coming tick
        filt.restore(hist[k].state)
        values = self._values
        for j in range(k, len(hist)):
            r = hist[j]
            if j > k:
                r.state = filt.snapshot()
            if cached:
                filt.step_kept(r.action, r.encodings, r.mask, j == k)
            else:
                for i, name in enumerate(self.names):
                    values[name] = r.values[i] if r.mask[i] else None
                filt.step_views(r.action, values, r.mask)
        if cached:
            filt.load_experts(saved)
        self.refiltered_steps += len(hist) - k
        self.refilters += 1

    def _remember(self, t_ns: int, a: np.ndarray, mask: np.ndarray, state: Any) -> None:
        """Keep tick ``t_ns`` for re-filtering; forget the ticks no message can reach any more."""
        hist = self.history
        V = len(self.names)
        hist.append(TickRecord(t_ns, a.copy(), mask.copy(),
                               [self._buf[i].copy() if mask[i] else None for i in range(V)],
                               [self._stamp[i] if mask[i] else None for i in range(V)], state,
                               self.filter.kept_experts() if self._cache_encodings else None))
        oldest = t_ns - self.history_ns - self.window_ns
        while hist and hist[0].t_ns <= oldest:
            hist.popleft()

    def _view_index(self, view: str) -> int | None:
        """Settle the last tick's bookkeeping, then the spec index of ``view`` (None, counted, for an unknown one)."""
        if self._unsettled is not None:
            self.settle()
        i = self.index.get(view)
        if i is None:
            self.unknown_views[view] = self.unknown_views.get(view, 0) + 1
        return i

    def on_view(self, view: str, values: Any, stamp_ns: int | None, receive_ns: int,
                now_sim_ns: int | None = None, checked: bool = False) -> str | None:
        """Validate and buffer one message of ``view``; returns None when accepted, else the rejection reason.

        values: the view's floats (any array-like), an image [C, H, W], or a string: the reason the caller's
        message adapter already refused it with. stamp_ns: the message's stamp (sim ns), None for a
        headerless message (stamped ``now_sim_ns``). receive_ns: the caller's wall clock at receipt (rates,
        staleness). now_sim_ns: the current sim time (the latest ``/clock``), None when unknown (no
        ``future`` check then). checked: ``values`` is already a float32 array of the view's size with finite
        entries (what :meth:`f2c_ros.wire.raw_views.RawViewDecoder.decode` returns): only the stamp is checked.
        Never raises.
        """
        i = self._view_index(view)
        if i is None:
            return "unknown_view"
        h = self.health[view]
        h.received += 1
        try:
            if checked:
                arr = values
                reason, stamp = self.presence.check(i, stamp_ns, now_sim_ns)
            else:
                reason, arr, stamp = self._validate(i, values, stamp_ns, now_sim_ns)
        except Exception:  # malformed input must never take the node down
            reason, arr, stamp = "malformed", None, None
        if reason is not None:
            h.rejected[reason] = h.rejected.get(reason, 0) + 1
            h.last_rejection = reason
            return reason
        after_tick = self.last_tick_ns is not None and stamp <= self.last_tick_ns
        run = self._after_tick[i] = self._after_tick[i] + 1 if after_tick else 0
        buf = self._buf[i]
        if self._frozen_ns[i] is not None:       # frozen-reading check: when did this exact reading first come?
            if buf is None or self._unchanged_since[i] is None or not np.array_equal(buf, arr):
                self._unchanged_since[i] = stamp
        if buf is None or buf.dtype != arr.dtype:
            self._buf[i] = arr.copy()
        else:
            buf[...] = arr
        self._view_arrived(i, self._buf[i])
        if self.history_ns and after_tick:        # its tick was fused already: re-filter it (history_s)
            self._late_message(i, arr, stamp)
            h.late += 1
        self.presence.accept(i, stamp)
        self._fresh[i] = True
        if run < LATE_AFTER:                      # a late sensor is never waited for: its messages come after
            self._expected[i] = self._waitable[i]   # their ticks (a single one after a stall: waited for again)
        h.accepted += 1
        h.last_receive_ns = receive_ns
        times = h.receive_times
        times.append(receive_ns)
        while times and times[0] <= receive_ns - self.rate_window_ns:
            times.popleft()
        return None

    def on_skip(self, view: str, stamp_ns: int | None, now_sim_ns: int | None = None) -> str | None:
        """``view``'s sensor announced that it sends nothing stamped ``stamp_ns`` (None: the current sim time, as
        for a headerless message). Returns None when taken, else why it was ignored: ``unknown_view``, or the
        stamp checks of :meth:`on_view` (``no_clock``, ``bad_stamp``, ``future``, ``late``). A taken skip
        answers the wait of the tick whose window holds ``stamp_ns`` (:meth:`waiting_for`) and makes the view
        expected again, unless its sensor is late (:data:`LATE_AFTER`); presence is unchanged. Never raises."""
        i = self._view_index(view)
        if i is None:
            return "unknown_view"
        h = self.health[view]
        reason, stamp = self.presence.check_skip(stamp_ns, now_sim_ns)
        if reason is not None:
            h.skips_ignored += 1
            return reason
        if self._skip[i] is None or stamp > self._skip[i]:
            self._skip[i] = stamp
        if self._after_tick[i] < LATE_AFTER:      # a late sensor's skips do not make it waited for either
            self._expected[i] = self._waitable[i]
        h.skips += 1
        return None

    def _validate(self, i: int, values: Any, stamp_ns: int | None, now_sim_ns: int | None
                  ) -> tuple[str | None, np.ndarray | None, int | None]:
        if isinstance(values, str):
            return values or "malformed", None, None
        if values is None:
            return "malformed", None, None
        arr = np.asarray(values)
        if arr.dtype.kind not in "biuf":
            return "malformed", None, None
        if self._kind[i] == "image":
            if arr.size != self._size[i]:
                return "wrong_shape", None, None
            arr = arr.reshape(self._shape[i])
            if arr.dtype.kind == "f":
                with np.errstate(over="ignore", invalid="ignore"):
                    arr = arr.astype(_F32, copy=False)
                if not np.isfinite(arr).all():
                    return "non_finite", None, None
        else:
            if arr.size != self._size[i]:
                return "wrong_length", None, None
            if arr.dtype != _F32:
                with np.errstate(over="ignore", invalid="ignore"):   # out of float32 range -> inf: rejected below
                    arr = arr.astype(_F32)
            arr = arr.reshape(-1)
            if not np.isfinite(arr).all():
                return "non_finite", None, None
        reason, stamp = self.presence.check(i, stamp_ns, now_sim_ns)
        return reason, (None if reason else arr), stamp

    def on_action(self, action: Any, stamp_ns: int | None) -> str | None:
        """Keep ``action`` (the policy's answer to tick ``stamp_ns``) as a_{t-1} of the next tick.

        ``action`` is the action as the policy sent it (the scenario's action message values: floats, or a
        multi-discrete action's indices); it is kept encoded (:attr:`action_encoding`).

        Returns None when kept, else a reason: ``malformed``, ``wrong_length``, ``non_finite``, ``not_integer`` or
        ``out_of_range`` (a multi-discrete action whose values are not category indices), ``previous_episode``
        (stamped before the current episode started: the answer to the last tick of the previous episode, whose
        a_{t-1} is zeros in gym), ``out_of_order`` (older than the kept one). A missing stamp counts as the last
        tick. Never raises.
        """
        self.action_received += 1
        try:
            reason = self._take_action(action, stamp_ns)
        except Exception:
            reason = "malformed"
        if reason is None:
            self.action_accepted += 1
        else:
            self.action_rejected[reason] = self.action_rejected.get(reason, 0) + 1
        return reason

    def _take_action(self, action: Any, stamp_ns: int | None) -> str | None:
        if action is None or isinstance(action, str):
            return action or "malformed"
        try:
            raw = self.action_encoding.check(action)
        except InvalidAction as err:
            return err.reason
        stamp = stamp_ns if stamp_ns is not None else (self.last_tick_ns or 0)
        if self.episode_start_ns is not None and stamp < self.episode_start_ns:
            return "previous_episode"
        last = self._early_actions[-1][0] if self._early_actions else self._action_stamp
        if last is not None and stamp < last:
            return "out_of_order"
        a = self.action_encoding.encode(raw)     # clipped floats, or one-hots
        if self.last_tick_ns is not None and stamp > self.last_tick_ns:
            # the answer to a tick not fused yet (a bag replayed without waiting for the belief): it becomes
            # a_{t-1} once its tick is fused, not before (it must not stand in for the answer to the tick before)
            self._early_actions.append((int(stamp), a))
            return None
        self._keep_action(a, int(stamp))
        return None

    def _keep_action(self, a: np.ndarray, stamp: int) -> None:
        self._action[:] = a
        self._action_stamp = stamp
        self._action_fresh = True
        self._action_expected = True
        if self.last_tick_ns is not None and stamp >= self.last_tick_ns:
            self._action_known(self._action)   # the answer to the last fused tick: its successor's prior

    def _promote_early_actions(self, up_to_ns: int) -> None:
        """Keep the early actions that answer ticks up to ``up_to_ns`` (the last of them is a_{t-1})."""
        while self._early_actions and self._early_actions[0][0] <= up_to_ns:
            stamp, a = self._early_actions.pop(0)
            self._keep_action(a, stamp)

    # ------------------------------------------------------------------ episode / time
    def reset(self, start_ns: int | None = None) -> None:
        """Start a new episode: the filter restarts (N(0, I) prior) and a_{t-1} is zeros.

        start_ns: the episode's first tick (sim ns) when known: buffered messages stamped before it are
        dropped, and actions stamped before it (answers to the previous episode) are ignored. Without it
        (a ``~/reset`` call) the buffers are kept and actions up to the last tick are ignored. A start
        before the last tick means sim time went back: see :meth:`time_jump`. Counters are kept.
        """
        self.settle()
        if start_ns is not None and self.last_tick_ns is not None and start_ns < self.last_tick_ns:
            self.time_jump()
        self.filter.reset()
        self.history.clear()                     # a late message of the previous episode re-filters nothing
        self._dirty = None
        self._action[:] = 0.0
        self._action_stamp = None
        self._early_actions.clear()
        self._action_fresh = False
        if start_ns is not None:
            self.episode_start_ns = int(start_ns)
            for i in self.presence.start_episode(start_ns):
                self._buf[i] = None
                self._fresh[i] = False
            for i in range(len(self.names)):
                if self._skip[i] is not None and self._skip[i] < start_ns:
                    self._skip[i] = None
        else:
            self.episode_start_ns = None if self.last_tick_ns is None else self.last_tick_ns + 1
        self.ticks_in_episode = 0
        self.episodes += 1

    def start_after_fused(self, start_ns: int) -> bool:
        """An episode start for tick ``start_ns`` that arrived after that tick was fused (its message was slower
        than the views; a transient-local start that matched late). When that tick is the only one fused since
        the last reset (or since the core was built), the belief already is what a reset there gives (the N(0, I)
        prior): the episode is adopted as if it had started at ``start_ns`` and True is returned. Otherwise the
        belief resets from the next tick (``reset(start_ns=None)``) and False is returned."""
        self.settle()
        if self.ticks_in_episode == 1 and self.last_tick_ns == int(start_ns):
            self.episode_start_ns = int(start_ns)
            self.episodes += 1
            return True
        self.reset(start_ns=None)
        return False

    def time_jump(self) -> None:
        """Sim time went backwards (a restarted simulator or bag): forget every buffered message, stamp and
        the last tick, so the new time line is not rejected as late or out of order. The filter is kept."""
        self.settle()
        V = len(self.names)
        self.presence.time_jump()
        self._buf = [None] * V
        self._fresh = [False] * V
        self._skip = [None] * V
        self.episode_start_ns = None
        self._action_stamp = None
        self._early_actions.clear()
        self.history.clear()
        self._dirty = None
        self.time_jumps += 1

    # ------------------------------------------------------------------ ticks
    def present(self, t_ns: int) -> np.ndarray:
        """Mask [V] (spec order): which buffered messages lie inside (t - window, t]."""
        return self.presence.mask(t_ns, self._mask).copy()

    def waiting_for(self, t_ns: int) -> list[str]:
        """Lockstep: what tick ``t_ns`` still waits for (expected views with neither a fresh message nor an
        announced skip inside the window, and ``action`` when the previous tick's answer has not arrived)."""
        inside = self.presence.inside
        out = []
        for i, name in enumerate(self.names):
            if self._expected[i]:
                if not ((self._fresh[i] and inside(self._stamp[i], t_ns)) or inside(self._skip[i], t_ns)):
                    out.append(name)
        if self._action_needed() and not self._action_answered():
            out.append("action")
        return out

    def ready(self, t_ns: int) -> bool:
        """Lockstep: True when every expected view has a fresh message (or an announced skip) for tick ``t_ns``
        and the action answering the previous tick arrived (when the policy is alive): fuse now rather than
        wait."""
        return not self.waiting_for(t_ns)

    def _action_needed(self) -> bool:
        return self._action_expected and self.ticks_in_episode > 0 and self.last_tick_ns is not None

    def _action_answered(self) -> bool:
        return (self._action_fresh and self._action_stamp is not None and self.last_tick_ns is not None
                and self._action_stamp >= self.last_tick_ns)

    def tick(self, t_ns: int, prev_action: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Fuse tick ``t_ns`` (sim ns) -> (mean [D] float32, variance [D] float64, mask [V] bool), all copies.

        prev_action: a_{t-1} as the model takes it (encoded: ``action_encoding.dim`` floats); None = the last
        action given to :meth:`on_action`, encoded (zeros after :meth:`reset`).
        A tick before the last one is a :meth:`time_jump`. Equals :meth:`fuse_tick` then :meth:`settle`.
        """
        mean, var, mask = self.fuse_tick(t_ns, prev_action)
        self.settle()
        return mean, var, mask

    def fuse_tick(self, t_ns: int, prev_action: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The part of :meth:`tick` a control loop waits for: the mask and the fused belief (Eq. 11), with
        the view bookkeeping (presence counts, ages, which views the next tick waits for) left to
        :meth:`settle`, which must follow before the next message (the node publishes the action between
        the two). Returns what :meth:`tick` returns."""
        start = self.clock_ns()
        if self._unsettled is not None:
            self.settle()
        t_ns = int(t_ns)
        if self.last_tick_ns is not None and t_ns < self.last_tick_ns:
            self.time_jump()
        self._promote_early_actions(t_ns - 1)        # answers to ticks before this one
        if self._action_needed() and not self._action_answered():
            self._action_expected = False      # the policy did not answer the last tick: stop waiting for it
        self._action_fresh = False
        present = self.presence.tick(t_ns, self._mask).copy()     # t_ns becomes the last tick
        a = self._action if prev_action is None else np.asarray(prev_action, _F32).reshape(self.action_dim)
        if self.history_ns:
            if self._dirty is not None:
                self._refilter()
            state = self.filter.snapshot()
        values = self._values
        for i, name in enumerate(self.names):
            values[name] = self._buf[i] if present[i] else None
        mask = present
        if self.gating or self.view_information:
            mask = self._gate(t_ns, a, values, present)
        mean, logvar = self.filter.step_views(a, values, mask)
        if self.history_ns:
            self._remember(t_ns, a, mask, state)
        mean = np.array(mean, dtype=_F32)
        var = np.exp(np.asarray(logvar, np.float64))
        self.ticks += 1
        self.ticks_in_episode += 1
        self._latency_us.append((self.clock_ns() - start) / 1000.0)
        self._unsettled = present
        if self.view_information:
            self._fused_mask, self._fused_mean = mask, mean
        self._promote_early_actions(t_ns)            # an answer to this tick that came before it was fused
        return mean, var, mask

    def _gate(self, t_ns: int, a: np.ndarray, values: dict[str, np.ndarray | None], present: np.ndarray
              ) -> np.ndarray:
        """The experts of the tick, and with gating the mask without the present views inconsistent with the
        prior (their ``values`` entries set to None); counts and fault state per view."""
        mu, prec = self.filter.experts(a, values, present)
        self._experts = (mu, prec)
        V = len(self.names)
        self.consistency.fill(np.nan)
        self.gated.fill(False)
        if self.ticks_in_episode == 0:           # the N(0, I) prior of an episode start: nothing to check against
            return present
        if self.gating and self.gate_space == "observation" and self._predictor is not None:
            c = np.full(V, np.nan)
            predicted = self._predictor(mu[V])
            for i, name in enumerate(self.names):
                if present[i] and name in predicted:
                    x = values[name]
                    if self._kind[i] == "image":
                        x = np.asarray(x, np.float64) / 255.0 if x.dtype == np.uint8 else x
                    c[i] = innovation(x, *predicted[name])
        else:
            c = prior_consistency(mu[:V], prec[:V], mu[V], prec[V])
        self.consistency[present] = c[present]
        for i, name in enumerate(self.names):
            if present[i]:
                self.health[name].consistency = float(c[i])
        if not self.gating:
            return present
        with np.errstate(invalid="ignore"):
            bad = present & (c > self.gate_threshold)
        for i, name in enumerate(self.names):
            limit = self._frozen_ns[i]
            h = self.health[name]
            h.frozen = False
            if present[i] and limit is not None and self._unchanged_since[i] is not None:
                if self._stamp[i] - self._unchanged_since[i] >= limit:
                    bad[i] = h.frozen = True
            if not present[i] or not (np.isfinite(self.gate_threshold[i]) or limit is not None):
                continue
            if bad[i]:
                h.inconsistent_ticks += 1
                if h.inconsistent_since_ns is None:
                    h.inconsistent_since_ns = t_ns
                h.faulty = t_ns - h.inconsistent_since_ns >= self.fault_after_ns
                values[name] = None
            else:
                h.inconsistent_since_ns = None
                h.faulty = False
        if not bad.any():
            return present
        self.gated[:] = bad
        return present & ~bad

    def settle(self) -> None:
        """The view bookkeeping of the last :meth:`fuse_tick` (a no-op when done): presence and missing counts,
        ages, and which views the next tick waits for (a view that missed this tick, or only had a stale
        message inside the window, is not waited for until it is back, unless its sensor announced the skip)."""
        mask, self._unsettled = self._unsettled, None
        if mask is None:
            return
        if self.view_information:
            self._view_information()
        t_ns = self.last_tick_ns
        inside = self.presence.inside
        for i, name in enumerate(self.names):
            h = self.health[name]
            s = self._stamp[i]
            k = self._skip[i]
            announced = inside(k, t_ns)   # its sensor said it sends nothing for this tick
            h.age_s = None if s is None else (t_ns - s) / _NS
            if mask[i]:
                h.present_ticks += 1
                h.present = True
            else:
                h.missing_ticks += 1
                h.present = False
                if self._expected[i] and not announced:
                    self._expected[i] = False  # its sensor missed a tick: do not wait for it until it is back
            if mask[i] and self._expected[i] and not self._fresh[i] and not announced:
                self._expected[i] = False      # only a stale message inside the window
            self._fresh[i] = False
            if k is not None and k <= t_ns:
                self._skip[i] = None

    def gated_view(self, view: str) -> bool:
        """Whether gating checks ``view`` (a threshold or a frozen-reading limit)."""
        i = self.index[view]
        return bool(np.isfinite(self.gate_threshold[i]) or self._frozen_ns[i] is not None)

    def _view_information(self) -> None:
        """Per fused view of the last tick: KL(fused || fused without it) (Eq. 11 in closed form)."""
        V = len(self.names)
        mu, prec = self._experts
        fused = self._fused_mask
        info = leave_one_out_kl(self._fused_mean, self.filter.fused_precision(), mu[:V], prec[:V], fused)
        self.information[:] = info
        for i, name in enumerate(self.names):
            self.health[name].information = float(info[i])

    # ------------------------------------------------------------------ diagnostics
    @property
    def prev_action(self) -> np.ndarray:
        """The a_{t-1} the next tick will use, encoded (a copy)."""
        return self._action.copy()

    def latency_us(self) -> tuple[float | None, float | None]:
        """(p50, max) wall microseconds of :meth:`tick` over the recent ticks; (None, None) before any."""
        if not self._latency_us:
            return None, None
        lat = np.fromiter(self._latency_us, float)
        return float(np.median(lat)), float(lat.max())

    def rate_hz(self, view: str, now_ns: int) -> float:
        """Accepted messages per wall second of ``view``: (n - 1) / (now - oldest) over the n receive times of
        the last ``rate_window_s`` (exact while messages flow; decays to 0 within the window once they stop)."""
        h = self.health[view]
        times = h.receive_times
        while times and times[0] <= now_ns - self.rate_window_ns:
            times.popleft()
        if len(times) < 2:
            return 0.0
        span = now_ns - times[0]
        return (len(times) - 1) * _NS / span if span > 0 else 0.0

    def diagnostics(self, now_ns: int) -> list[ViewStatus]:
        """One :class:`ViewStatus` per view (spec order); ``now_ns`` is the wall clock of ``receive_ns``.

        WARN covers the time since the previous call (missing ticks or rejections since then), so call it
        once per report.
        """
        self.settle()
        p50, pmax = self.latency_us()
        out = []
        for name in self.names:
            h = self.health[name]
            missed0, rej0, inc0 = self._reported[name]
            missed, rej, inc = h.missing_ticks - missed0, h.rejected_total - rej0, h.inconsistent_ticks - inc0
            self._reported[name] = (h.missing_ticks, h.rejected_total, h.inconsistent_ticks)
            rate = self.rate_hz(name, now_ns)
            silent_s = None if h.last_receive_ns is None else (now_ns - h.last_receive_ns) / _NS
            problems = []
            if not h.present and self.ticks:
                problems.append("missing at the last tick")
            if missed:
                problems.append(f"{missed} missing tick(s) since the last report")
            if rej:
                recent = h.last_rejection or "?"
                problems.append(f"{rej} rejected since the last report (latest: {recent})")
            if inc:
                problems.append(f"{inc} inconsistent tick(s) since the last report (masked by gating)")
            if h.last_receive_ns is None:
                level, message = "STALE", "no message yet"
            elif h.faulty:
                level = "ERROR"
                what = ("its reading is frozen" if h.frozen else
                        f"inconsistent with the prior ({self.gate_space} space)")
                message = "; ".join([f"faulty: {what} for >= {self.fault_after_ns / _NS:g} s"] + problems)
            elif silent_s is not None and silent_s * _NS > self.stale_after_ns:
                level, message = "STALE", f"no message for {silent_s:.1f} s"
            elif problems:
                level, message = "WARN", "; ".join(problems)
            else:
                level, message = "OK", "present"
            values = {
                "present": str(bool(h.present)).lower(),
                "rate_hz": f"{rate:.2f}",
                "age_s": "none" if h.age_s is None else f"{h.age_s:.4f}",
                "received": str(h.received),
                "accepted": str(h.accepted),
                "missing_ticks": str(h.missing_ticks),
                "present_ticks": str(h.present_ticks),
                "skips": str(h.skips),
                "rejected": str(h.rejected_total),
            }
            if self.gating or self.view_information:
                values["inconsistent_ticks"] = str(h.inconsistent_ticks)
                values["consistency"] = "none" if h.consistency is None else f"{h.consistency:.3f}"
                values["gate_threshold"] = f"{self.gate_threshold[self.index[name]]:g}"
                values["faulty"] = str(h.faulty).lower()
            if self.view_information:
                values["information_nats"] = f"{h.information:.4f}"
            if self.history_ns:
                values["late_refiltered"] = str(h.late)
                values["history_ticks"] = str(len(self.history))
                values["history_s"] = f"{self.history_ns / _NS:g}"
                values["refiltered_steps"] = str(self.refiltered_steps)
            for reason in sorted(h.rejected):
                values[f"rejected_{reason}"] = str(h.rejected[reason])
            values["ticks"] = str(self.ticks)
            values["clamp_hits"] = str(getattr(self.filter, "clamp_hits", "none"))
            values["step_latency_p50_us"] = "none" if p50 is None else f"{p50:.1f}"
            values["step_latency_max_us"] = "none" if pmax is None else f"{pmax:.1f}"
            out.append(ViewStatus(name, level, message, values))
        return out
