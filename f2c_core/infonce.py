"""InfoNCE over the batch (Eq. 9) as one fused autograd function.

I_NCE(t) = 1/K sum_i nce[t, i],  nce[t, i] = log K - (logsumexp_j L[t, i, j] - L[t, i, i]),  L[t] = h_t f_t^T,
with h = h(s_t) and f = f(s_{t-1}, a_{t-1}) the critic embeddings (g = f^T h).

PyTorch's CPU log-softmax backward over [T, K, K] was the single largest cost of a training step
(bench/README.md). Here the logits buffer is turned into the softmax in place during the forward, and
the backward is dL = (delta_ij - P_ij) * grad[t, i] followed by the two matmuls dh = dL f, df = dL^T h.
"""
from __future__ import annotations

import math

import torch
from torch import Tensor
from torch.autograd.function import once_differentiable


class _InfoNCE(torch.autograd.Function):
    @staticmethod
    def forward(ctx, h: Tensor, f: Tensor) -> Tensor:  # type: ignore[override]
        K = h.shape[-2]
        logits = torch.bmm(h, f.transpose(-1, -2))
        if logits.element_size() < 4:
            logits = logits.float()                                      # bf16 inputs: fp32 softmax
        diag = logits.diagonal(dim1=-2, dim2=-1).clone()                 # [T, K]
        m = logits.amax(-1, keepdim=True)
        p = logits.sub_(m).exp_()                                        # unnormalised softmax, in place
        s = p.sum(-1, keepdim=True)
        lse = (m + s.log()).squeeze(-1)
        ctx.save_for_backward(h, f, p, s)
        return math.log(K) - (lse - diag)

    @staticmethod
    @once_differentiable
    def backward(ctx, grad: Tensor) -> tuple[Tensor, Tensor]:  # type: ignore[override]
        h, f, p, s = ctx.saved_tensors
        scale = grad.unsqueeze(-1)                                       # [T, K, 1]
        g = p.mul_(-scale / s)                                           # dnce/dL = (delta - P) * grad
        g.diagonal(dim1=-2, dim2=-1).add_(grad)
        g = g.to(h.dtype)
        return torch.bmm(g, f), torch.bmm(g.transpose(-1, -2), h)


def info_nce(h: Tensor, f: Tensor) -> Tensor:
    """Per-row InfoNCE terms from embeddings h(s_t), f(s_{t-1}, a_{t-1}) [T, K, E] -> [T, K] (mean over K
    is the bound of Eq. 9, each row <= log K)."""
    return _InfoNCE.apply(h, f)
