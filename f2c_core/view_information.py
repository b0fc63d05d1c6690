"""What each view adds to the fused belief, and whether a view agrees with the prior: closed forms of Eq. 11.

The fused belief of one tick is the precision-weighted product (paper Eq. 11) of the transition prior
r^0 = N(mu_0, 1 / p_0) and the present views' posteriors r^v = N(mu_v, 1 / p_v) (diagonal, per latent
dimension d):

    P = p_0 + sum_{v present} p_v (+ EPS),        m = (p_0 mu_0 + sum_{v present} p_v mu_v) / P.

Because the product is a sum of natural parameters, the belief fused WITHOUT one present view u is the same
sums less u's terms, with no second pass over the encoders:

    P_u = P - p_u,        m_u = (P m - p_u mu_u) / P_u.

:func:`leave_one_out_kl` is the information view u contributes at that tick, KL(N(m, 1/P) || N(m_u, 1/P_u))
summed over d (nats): zero for a view the belief would be the same without, large for one it leans on.

:func:`prior_consistency` is the consistency statistic of a view with the tick's prior: the squared
Mahalanobis distance of the two means under the sum of the two variances, divided by the latent size,

    c_v = (1 / D) sum_d (mu_v - mu_0)^2 / (1 / p_v + 1 / p_0),

about 1 when r^v and r^0 are two noisy estimates of the same state; a stuck, biased or scrambled sensor drives
it up. The belief node masks a view whose c_v exceeds its threshold for that tick (``belief.gating``).

:func:`innovation` is the same check in the view's own space, as a Kalman filter gates a measurement on its
innovation: the reading x against the view decoded from the prior mean, x_hat = q^v(o^v | mu_0), scaled per
value (the view's training std for a real view, so the units are the decoder's standardised ones; 0.5 for a
binary view's probability),

    e_v = (1 / d_v) sum_j ((x_j - x_hat_j) / scale_j)^2.

It sees faults that move the reading but hardly the view's latent posterior (a view whose encoder is broad, e.g.
two crossed lidar rays), at the price of one decoder pass per gated view and tick.

All arrays are numpy, float64 internally; inputs are [V, D] for the views and [D] for the prior / the fusion.
"""
from __future__ import annotations

import numpy as np

from .gaussian import EPS

__all__ = ["innovation", "leave_one_out_kl", "prior_consistency"]


def leave_one_out_kl(mean: np.ndarray, precision: np.ndarray, view_mu: np.ndarray, view_precision: np.ndarray,
                     mask: np.ndarray) -> np.ndarray:
    """KL(fused || fused without view v) in nats for every view v, 0 where ``mask[v]`` is false.

    mean, precision: the fused belief of the tick (m and P above, [D]; P with EPS as fused); view_mu,
    view_precision: the views' posteriors [V, D] (rows of absent views are ignored); mask [V]: which views
    were fused. Returns [V] float64.
    """
    mask = np.asarray(mask, bool)
    out = np.zeros(mask.shape[0], np.float64)
    if not mask.any():
        return out
    m = np.asarray(mean, np.float64)
    P = np.asarray(precision, np.float64)
    mu = np.asarray(view_mu, np.float64)[mask]
    p = np.asarray(view_precision, np.float64)[mask]
    P_u = np.maximum(P - p, EPS)                       # >= the prior's precision + EPS in exact arithmetic
    m_u = (P * m - p * mu) / P_u
    # KL(N(m, 1/P) || N(m_u, 1/P_u)) = 0.5 * (P_u / P - 1 + P_u (m - m_u)^2 + log(P / P_u))
    ratio = P_u / P
    out[mask] = 0.5 * (ratio - 1.0 + P_u * (m - m_u) ** 2 - np.log(ratio)).sum(-1)
    return out


def prior_consistency(view_mu: np.ndarray, view_precision: np.ndarray, prior_mu: np.ndarray,
                      prior_precision: np.ndarray) -> np.ndarray:
    """c_v of the module docstring for every view row: [V, D] views and a [D] prior -> [V] float64."""
    mu = np.asarray(view_mu, np.float64)
    var = 1.0 / np.asarray(view_precision, np.float64) + 1.0 / np.asarray(prior_precision, np.float64)
    diff = mu - np.asarray(prior_mu, np.float64)
    return (diff * diff / var).mean(-1)


def innovation(x: np.ndarray, predicted: np.ndarray, scale: np.ndarray) -> float:
    """e_v of the module docstring: the mean squared scaled difference of a reading and its prediction."""
    d = (np.asarray(x, np.float64).reshape(-1) - np.asarray(predicted, np.float64).reshape(-1)) / \
        np.asarray(scale, np.float64).reshape(-1)
    return float(np.mean(d * d))
