"""InfoNCE over the batch (Eq. 9) as one fused autograd function.

I_NCE(t) = 1/K sum_i nce[t, i],  nce[t, i] = log K - (logsumexp_j L[t, i, j] - L[t, i, i]),  L[t] = h_t f_t^T,
with h = h(s_t) and f = f(s_{t-1}, a_{t-1}) the critic embeddings (g = f^T h).

PyTorch's CPU log-softmax backward over [T, K, K] was the single largest cost of a training step
(bench/README.md). The backward is dL = (delta_ij - P_ij) * grad[t, i] followed by the two matmuls
dh = dL f, df = dL^T h. Eager and compiled keep different buffers (class docstring): measured alone
(T 7, K 512, E 64, bf16, forward + backward, 1 thread), the eager form takes 4.5 ms eager but 8.4 ms under
torch.compile, the recompute form 3.9 ms compiled (and 15 ms eager).
"""
from __future__ import annotations

import math

import torch
from torch import Tensor
from torch.autograd.function import once_differentiable


class _InfoNCE(torch.autograd.Function):
    """Eager: the softmax is built in place in the logits buffer and saved (one fp32 [T, K, K] buffer).
    Under torch.compile: only the (bf16 or fp32) logits are saved and the softmax is recomputed inside the
    backward's single fused kernel, so no fp32 [T, K, K] tensor is ever written (this machine is memory-bound
    there: bench/README.md)."""

    @staticmethod
    def forward(ctx, h: Tensor, f: Tensor) -> Tensor:  # type: ignore[override]
        K = h.shape[-2]
        logits = torch.bmm(h, f.transpose(-1, -2))
        if torch.compiler.is_compiling():
            lf = logits.float()
            diag = lf.diagonal(dim1=-2, dim2=-1)                         # [T, K]
            m = lf.amax(-1, keepdim=True)
            s = (lf - m).exp().sum(-1, keepdim=True)                     # fused: the exp is not stored
            ctx.save_for_backward(h, f, logits, m, s)
            ctx.recompute = True
        else:
            if logits.element_size() < 4:
                logits = logits.float()                                  # bf16 inputs: fp32 softmax
            diag = logits.diagonal(dim1=-2, dim2=-1).clone()             # [T, K]
            m = logits.amax(-1, keepdim=True)
            p = logits.sub_(m).exp_()                                    # unnormalised softmax, in place
            s = p.sum(-1, keepdim=True)
            ctx.save_for_backward(h, f, p, s)
            ctx.recompute = False
        lse = (m + s.log()).squeeze(-1)
        return math.log(K) - (lse - diag)

    @staticmethod
    @once_differentiable
    def backward(ctx, grad: Tensor) -> tuple[Tensor, Tensor]:  # type: ignore[override]
        scale = grad.unsqueeze(-1)                                       # [T, K, 1]
        if ctx.recompute:
            h, f, logits, m, s = ctx.saved_tensors
            g = ((logits.float() - m).exp() * (-scale / s)).to(h.dtype)  # one kernel: -P * grad
            g.diagonal(dim1=-2, dim2=-1).add_(grad.to(h.dtype))         # + delta * grad
        else:
            h, f, p, s = ctx.saved_tensors
            g = p.mul_(-scale / s)                                       # dnce/dL = (delta - P) * grad
            g.diagonal(dim1=-2, dim2=-1).add_(grad)
            g = g.to(h.dtype)
        return torch.bmm(g, f), torch.bmm(g.transpose(-1, -2), h)


def info_nce(h: Tensor, f: Tensor) -> Tensor:
    """Per-row InfoNCE terms from embeddings h(s_t), f(s_{t-1}, a_{t-1}) [T, K, E] -> [T, K] (mean over K
    is the bound of Eq. 9, each row <= log K)."""
    return _InfoNCE.apply(h, f)
