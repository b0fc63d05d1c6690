"""CMC baseline (Tian et al. 2020, paper 5.1): per-view embeddings trained with pairwise InfoNCE.

Every pair of views (i, j) present in a sample contributes a symmetric InfoNCE over the batch at each
time step, so the cost grows quadratically in V (paper Fig. 4). There is no joint representation: at
use, the representation is the average of the L2-normalised embeddings of the AVAILABLE views.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from .infonce import info_nce
from .mvssm import ModelConfig, pack_views
from .nets import ImageEncoder, ViewMLP
from .views import ViewSpec


class CMC(nn.Module):
    def __init__(self, views: Sequence[ViewSpec], action_dim: int, cfg: ModelConfig | None = None,
                 temperature: float = 0.1):
        super().__init__()
        cfg = cfg or ModelConfig()
        self.cfg = cfg
        self.views = list(views)
        self.action_dim = int(action_dim)
        self.temperature = temperature
        self.vector_views = [v for v in self.views if v.is_vector]
        self.image_views = [v for v in self.views if not v.is_vector]
        if self.image_views and self.vector_views and self.views != self.vector_views + self.image_views:
            raise ValueError("CMC expects vector views before image views in the spec")
        self.vec_sizes = [v.size for v in self.vector_views]
        self.d_max = max(self.vec_sizes, default=0)
        D, h = cfg.latent_dim, cfg.hidden_dim
        Vv = len(self.vector_views)
        if Vv:
            self.view_encoder = ViewMLP(Vv, [self.d_max] + [h] * cfg.encoder_layers + [D], self.vec_sizes)
            self.register_buffer("obs_mean", torch.zeros(Vv, self.d_max))
            self.register_buffer("obs_std", torch.ones(Vv, self.d_max))
        self.image_encoders = nn.ModuleList(ImageEncoder(v.shape, D, cfg.image_channels) for v in self.image_views)
        pairs = torch.triu_indices(len(self.views), len(self.views), offset=1)
        self.register_buffer("pairs", pairs, persistent=False)

    @property
    def n_views(self) -> int:
        return len(self.views)

    def set_normalization(self, mean, std) -> None:
        self.obs_mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
        self.obs_std.copy_(torch.as_tensor(std, dtype=torch.float32).clamp_min(1e-6))

    def pack_views(self, obs, batch_shape=()) -> tuple[Tensor, list[Tensor]]:
        return pack_views(self.views, self.d_max, obs, batch_shape)

    def embed(self, vec: Tensor, images: Sequence[Tensor] = ()) -> Tensor:
        """vec [..., V_vec, d_max] raw -> L2-normalised embeddings [V, ..., D]."""
        lead = vec.shape[:-2]
        outs = []
        if self.vector_views:
            x = ((vec - self.obs_mean) / self.obs_std).reshape(-1, len(self.vector_views), self.d_max)
            outs.append(self.view_encoder(x.transpose(0, 1)))
        for enc, img in zip(self.image_encoders, images):
            x = img.float() / 255.0 if img.dtype == torch.uint8 else img.float()
            outs.append(enc(x.reshape(-1, *img.shape[len(lead):])).unsqueeze(0))
        z = torch.cat(outs, 0) if len(outs) > 1 else outs[0]
        return F.normalize(z, dim=-1).view(z.shape[0], *lead, -1)

    def represent(self, vec: Tensor, images: Sequence[Tensor] = (), mask: Tensor | None = None) -> Tensor:
        """Average of the available views' embeddings: [..., D] (zeros when no view is present)."""
        z = self.embed(vec, images)
        if mask is None:
            return z.mean(0)
        m = mask.movedim(-1, 0).unsqueeze(-1).float()
        return (z * m).sum(0) / m.sum(0).clamp_min(1.0)

    def forward(self, batch: dict, sample: bool = True) -> dict[str, Tensor]:
        """Pairwise InfoNCE over all view pairs (i < j), both directions, negatives = batch at step t.

        logits(i -> j) = z_i z_j^T / tau; the reverse direction is its transpose."""
        vec, images, mask = batch["vec"], batch["images"], batch["mask"]
        z = self.embed(vec, images)                                   # [V, H, B, D]
        i, j = self.pairs
        zi, zj = z[i].flatten(0, 1), z[j].flatten(0, 1)             # [P*H, B, D]
        P, H, B = len(i), z.shape[1], z.shape[2]
        tau = self.temperature
        nce = 0.5 * (info_nce(zi / tau, zj) + info_nce(zj / tau, zi))  # [P*H, B], both directions
        m = mask.movedim(-1, 0).float()
        w = (m[i] * m[j]).reshape(P * H, B)                           # both views present
        loss = (math.log(B) - nce).mul(w).sum() / w.sum().clamp_min(1.0)
        return {"loss": loss, "nce": math.log(B) - loss.detach()}
