"""A small multi-view POMDP with known structure, for tests, demos and benchmarks.

Hidden state x_t in R^n follows x_t = A x_{t-1} + B a_{t-1} + w_t (A a damped rotation, so the state
carries memory). Each real view observes a different random nonlinear projection tanh(C_v x_t) + noise,
so no single view determines the state, and a binary view reports the signs of two state entries. The
reward is -|x_t|. Actions are a smooth random walk in [-1, 1].
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .dataset import Trajectories
from .views import ViewSpec

DEFAULT_VIEWS = (
    ViewSpec("position", "real", size=3),
    ViewSpec("velocity", "real", size=3),
    ViewSpec("contact", "binary", size=2),
    ViewSpec("ranges", "real", size=6),
)


def make_synthetic(n_episodes: int = 20, episode_len: tuple[int, int] = (60, 120), state_dim: int = 4,
                   action_dim: int = 2, views: Sequence[ViewSpec] = DEFAULT_VIEWS, obs_noise: float = 0.05,
                   seed: int = 0) -> Trajectories:
    rng = np.random.default_rng(seed)
    world = np.random.default_rng(12345)  # the system itself is fixed; only episodes vary with `seed`
    n = state_dim
    theta = 0.3
    A = 0.97 * np.eye(n)
    for i in range(0, n - 1, 2):
        c, s = np.cos(theta), np.sin(theta)
        A[i : i + 2, i : i + 2] = 0.97 * np.array([[c, -s], [s, c]])
    Bm = world.normal(0, 0.5, (n, action_dim))
    proj = {v.name: world.normal(0, 1.0, (v.size, n)) for v in views if v.kind == "real"}
    obs: dict[str, list[np.ndarray]] = {v.name: [] for v in views}
    actions, rewards, starts, dones = [], [], [], []
    for _ in range(n_episodes):
        T = int(rng.integers(episode_len[0], episode_len[1] + 1))
        x = rng.normal(0, 1.0, n)
        a_prev = np.zeros(action_dim)
        for t in range(T):
            if t > 0:
                x = A @ x + Bm @ a_prev + rng.normal(0, 0.05, n)
            for v in views:
                if v.kind == "binary":
                    o = (x[: v.size] > 0).astype(np.float32)
                else:
                    o = np.tanh(proj[v.name] @ x / np.sqrt(n)) + rng.normal(0, obs_noise, v.size)
                obs[v.name].append(o.astype(np.float32))
            a = np.clip(0.8 * a_prev + rng.normal(0, 0.4, action_dim), -1, 1)
            actions.append(a.astype(np.float32))
            rewards.append(-float(np.abs(x).sum()))
            starts.append(t == 0)
            dones.append(t == T - 1)
            a_prev = a
    return Trajectories(list(views), {k: np.stack(v) for k, v in obs.items()}, np.stack(actions),
                        np.asarray(rewards, np.float32), np.asarray(starts), np.asarray(dones))
