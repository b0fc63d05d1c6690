"""Virtual sensors: the decoded reconstruction of a view that is missing at a tick, without rclpy.

The MV-SSM's decoders q^v(o^v | s) (paper Eq. 6-7) turn the belief into every view. For a view that was not
fused at a tick (its sensor is silent, late, dropped on purpose or gated as inconsistent), the belief node can
publish ``MVSSM.reconstruct(mean)`` for that view, in the real sensor's message type, on
``topics.virtual/<view>`` (``belief.virtual_views`` in the scenario YAML): a consumer of the lidar keeps getting
a scan when the lidar dies. Values are in raw units (the decoder mean de-standardised), binary views as
probabilities in [0, 1], image views as floats in [0, 1] (the Image codec quantises them to rgb8).

None of the message types the views travel in (JointState, LaserScan, TwistStamped, Image, f2c_msgs/ViewState)
has a variance field, so no predicted variance is published; :meth:`VirtualViews.variance` gives the decoders'
own (``decoder_std``^2 in standardised units, times the view's std^2) for callers that want it.

It runs after the action and the belief are published (off the control loop's critical path).
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["VirtualViews"]


class VirtualViews:
    """Reconstructions of the enabled views from a belief mean.

    Args:
        model: The trained ``MVSSM`` (its ``reconstruct``).
        views: The views to reconstruct when missing (names of ``model.views``).
    """

    def __init__(self, model: Any, views: Sequence[str]) -> None:
        import torch

        self.torch = torch
        self.model = model
        names = [v.name for v in model.views]
        unknown = [v for v in views if v not in names]
        if unknown:
            raise ValueError(f"virtual views {unknown} are not views of the model {names}")
        self.names = list(views)
        self.index = [names.index(v) for v in self.names]
        self.published = dict.fromkeys(self.names, 0)
        """Reconstructions handed out per view."""
        self._fast = None                        # numpy decoders of the vector views (predict)
        self._slow: list[str] = []

    def __bool__(self) -> bool:
        return bool(self.names)

    def missing(self, fused: np.ndarray) -> list[str]:
        """The enabled views not fused at a tick (``fused`` [V] in the model's spec order)."""
        return [n for n, i in zip(self.names, self.index) if not fused[i]]

    def reconstruct(self, mean: np.ndarray, views: Sequence[str]) -> dict[str, np.ndarray]:
        """``MVSSM.reconstruct`` of the belief mean [D] for ``views`` -> name -> float32 array of the view's shape."""
        if not views:
            return {}
        torch = self.torch
        with torch.inference_mode():
            rec = self.model.reconstruct(torch.from_numpy(np.array(mean, np.float32)).reshape(1, -1))
        out = {}
        for n in views:
            out[n] = rec[n][0].numpy().astype(np.float32, copy=False)
            self.published[n] += 1
        return out

    def predict(self, mean: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Observation-space gating (``belief.gate_space: observation``): for every enabled view, the reading the
        decoders predict from a (prior) mean [D] and the scale of :func:`f2c_core.view_information.innovation`
        (the view's training std; 0.5 for a binary view's probability; 1 for an image, whose pixels are compared in
        [0, 1]). Vector views decode in numpy (:class:`f2c_core.fast_decode.NumpyViewDecoder`: on the critical
        path), images through torch."""
        if self._fast is None:
            from f2c_core.fast_decode import NumpyViewDecoder

            vec = {v.name for v in self.model.vector_views}
            self._fast = NumpyViewDecoder(self.model, [n for n in self.names if n in vec])
            self._slow = [n for n in self.names if n not in vec]
        out = {n: (y, self._scale[n]) for n, y in self._fast.predict(mean).items()}
        if self._slow:
            torch = self.torch
            with torch.inference_mode():
                rec = self.model.reconstruct(torch.from_numpy(np.array(mean, np.float32)).reshape(1, -1))
            out.update({n: (rec[n][0].numpy(), self._scale[n]) for n in self._slow})
        return out

    @property
    def _scale(self) -> dict[str, np.ndarray]:
        cached = getattr(self, "_scales", None)
        if cached is None:
            model = self.model
            cached = {}
            for i, v in enumerate(model.vector_views):
                if v.name in self.names:
                    cached[v.name] = (np.full(v.size, 0.5) if v.kind == "binary"
                                      else model.obs_std[i, : v.size].numpy().astype(np.float64))
            for v in model.image_views:
                if v.name in self.names:
                    cached[v.name] = np.full(int(np.prod(v.shape)), 1.0)   # images in [0, 1] as decoded
            self._scales = cached
        return cached

    def variance(self, view: str) -> np.ndarray:
        """The decoder's variance of ``view`` in raw units (a Gaussian view: (decoder_std * std)^2 per value;
        a binary view: nan, its variance is p (1 - p) of the published probability)."""
        model = self.model
        std = float(model.cfg.decoder_std)
        for i, v in enumerate(model.vector_views):
            if v.name == view:
                if v.kind == "binary":
                    return np.full(v.size, np.nan)
                return (std * model.obs_std[i, : v.size].numpy().astype(np.float64)) ** 2
        for v in model.image_views:
            if v.name == view:
                return np.full(int(np.prod(v.shape)), std**2)
        raise KeyError(view)
