"""Network building blocks. ``ViewMLP`` runs V per-view MLPs as ONE batched computation.

Views of different sizes share a ViewMLP by zero-padding inputs to the largest view: a padded input
entry is 0, so the matching weight rows neither change the output nor receive gradient. Each layer is
one ``torch.baddbmm`` over the view axis (weights stacked [V, in, out]); cost grows linearly in V.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor, nn


class ViewMLP(nn.Module):
    """V independent MLPs with stacked weights: x [V, N, d_in] -> [V, N, d_out]."""

    def __init__(self, n_views: int, sizes: Sequence[int], in_sizes: Sequence[int] | None = None):
        super().__init__()
        self.n_views = n_views
        self.sizes = list(sizes)
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for i, (d_in, d_out) in enumerate(zip(self.sizes[:-1], self.sizes[1:])):
            w = torch.empty(n_views, d_in, d_out)
            b = torch.empty(n_views, 1, d_out)
            for v in range(n_views):
                # nn.Linear's default init, with fan-in the view's TRUE input size on the first layer
                fan_in = in_sizes[v] if (i == 0 and in_sizes is not None) else d_in
                bound = 1.0 / math.sqrt(fan_in)
                nn.init.uniform_(w[v], -bound, bound)
                nn.init.uniform_(b[v], -bound, bound)
            if i == 0 and in_sizes is not None:
                for v, d in enumerate(in_sizes):
                    w[v, d:] = 0.0
            self.weights.append(nn.Parameter(w))
            self.biases.append(nn.Parameter(b))

    def forward(self, x: Tensor, dtype: torch.dtype | None = None) -> Tensor:
        """x [V, N, d_in] -> [V, N, d_out]; ``dtype`` (e.g. bfloat16) runs the layers in that precision
        with the float32 master weights cast on the fly; the output stays in ``dtype``."""
        last = len(self.weights) - 1
        if dtype is not None:
            x = x.to(dtype)
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            if dtype is not None:
                w, b = w.to(dtype), b.to(dtype)
            x = torch.baddbmm(b, x, w)
            if i < last:
                x = torch.relu_(x)
        return x

    def forward_shared_input(self, z: Tensor, dtype: torch.dtype | None = None) -> Tensor:
        """Same as ``forward`` for an input shared by all views (the decoders): z [N, d] -> [V, N, d_out].

        The shared input enters every view's first layer as a stride-0 expand, never copied V times.
        """
        return self.forward(z.expand(self.n_views, *z.shape), dtype)


def mlp(sizes: Sequence[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(nn.Linear(a, b))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


class ImageEncoder(nn.Module):
    """Conv encoder for one image view: [N, C, H, W] in [0, 1] -> [N, d_out]."""

    def __init__(self, shape: Sequence[int], d_out: int, channels: int = 32):
        super().__init__()
        c, h, w = shape
        self.conv = nn.Sequential(
            nn.Conv2d(c, channels, 4, 2, 1), nn.ReLU(inplace=True),
            nn.Conv2d(channels, 2 * channels, 4, 2, 1), nn.ReLU(inplace=True),
            nn.Conv2d(2 * channels, 2 * channels, 4, 2, 1), nn.ReLU(inplace=True),
        )
        with torch.no_grad():
            n_flat = self.conv(torch.zeros(1, c, h, w)).numel()
        self.head = nn.Linear(n_flat, d_out)

    def forward(self, x: Tensor) -> Tensor:
        return self.head(self.conv(x).flatten(1))


class ImageDecoder(nn.Module):
    """Conv decoder for one image view: [N, D] -> [N, C, H, W] (mean image, pre-sigmoid-free)."""

    def __init__(self, shape: Sequence[int], d_in: int, channels: int = 32):
        super().__init__()
        self.shape = tuple(shape)
        c, h, w = shape
        self.h0, self.w0 = max(1, h // 8), max(1, w // 8)
        self.fc = nn.Linear(d_in, 2 * channels * self.h0 * self.w0)
        self.deconv = nn.Sequential(
            nn.ConvTranspose2d(2 * channels, 2 * channels, 4, 2, 1), nn.ReLU(inplace=True),
            nn.ConvTranspose2d(2 * channels, channels, 4, 2, 1), nn.ReLU(inplace=True),
            nn.ConvTranspose2d(channels, c, 4, 2, 1),
        )

    def forward(self, z: Tensor) -> Tensor:
        x = F.relu(self.fc(z)).view(z.shape[0], -1, self.h0, self.w0)
        x = self.deconv(x)
        if x.shape[-2:] != self.shape[-2:]:
            x = F.interpolate(x, size=self.shape[-2:], mode="bilinear", align_corners=False)
        return x
