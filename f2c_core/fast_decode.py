"""Acting-time decoders at batch 1 in numpy: :class:`NumpyViewDecoder`.

The belief node's observation-space gating (``belief.gate_space: observation``) decodes the tick's prior mean
into the gated views every tick, on the control loop's critical path. :meth:`f2c_core.mvssm.MVSSM.reconstruct`
runs every view's decoder through torch's per-op dispatch (about 60-170 us here at batch 1); this copies the
decoder layers of the views asked for into float32 numpy arrays once and runs only those (a few us per view).

Results equal ``MVSSM.reconstruct`` up to float32 rounding (the tests check atol 1e-5); the virtual sensors,
which must publish exactly ``MVSSM.reconstruct``, use torch. Vector views only.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .mvssm import MVSSM

__all__ = ["NumpyViewDecoder"]

_F32 = np.float32


class NumpyViewDecoder:
    """The decoders q^v(o^v | s) of ``views`` (names of the model's vector views) in numpy.

    :meth:`predict` maps a latent [D] to each view's decoded reading in raw units (a real view: the Gaussian mean
    de-standardised; a binary view: the Bernoulli probability), as ``MVSSM.reconstruct``.
    """

    def __init__(self, model: MVSSM, views: Sequence[str]) -> None:
        vec = [v.name for v in model.vector_views]
        unknown = [v for v in views if v not in vec]
        if unknown:
            raise ValueError(f"views {unknown} are not vector views of the model ({vec})")
        dec = model.view_decoder
        self.names = list(views)
        self._progs = []
        for name in self.names:
            i = vec.index(name)
            spec = model.vector_views[i]
            layers = [(w[i].detach().cpu().numpy().astype(_F32), b[i, 0].detach().cpu().numpy().astype(_F32))
                      for w, b in zip(dec.weights, dec.biases)]
            size = int(spec.size)
            std = model.obs_std[i, :size].detach().cpu().numpy().astype(_F32)
            mean = model.obs_mean[i, :size].detach().cpu().numpy().astype(_F32)
            self._progs.append((name, layers, size, spec.kind == "binary", std, mean))

    def predict(self, s: np.ndarray) -> dict[str, np.ndarray]:
        """Latent [D] -> view -> decoded reading [size] (float32, raw units)."""
        x0 = np.asarray(s, _F32)
        out = {}
        for name, layers, size, binary, std, mean in self._progs:
            x = x0
            last = len(layers) - 1
            for j, (w, b) in enumerate(layers):
                x = x @ w + b
                if j < last:
                    np.maximum(x, 0.0, out=x)
            y = x[:size]
            out[name] = 1.0 / (1.0 + np.exp(-y)) if binary else y * std + mean
        return out
