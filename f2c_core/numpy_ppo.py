"""SB3's PPO with its small-MLP arithmetic in numpy: the same algorithm, the same checkpoints, ~5x cheaper steps.

Why: the policy stage (paper appendix D.1 step 3) trains PPO with the RL Zoo settings, minibatches of 64 over
10 epochs. On one CPU thread SB3's torch update costs ~1.5-2 ms per minibatch, almost all of it per-op dispatch
and autograd bookkeeping for 64x64 matrices, and its rollout forward ~0.4 ms per call. sbx-rl (the same PPO in
JAX) was measured at 0.95 ms per minibatch and slower rollouts, so neither library reaches the speed the
policy stage needs (bench/README.md, "Policy stage").

:class:`NumpyPPO` is ``stable_baselines3.PPO`` with two methods replaced:

- :meth:`NumpyPPO.collect_rollouts`: the policy's forward (mean action, value, log-probability) in numpy. The
  Gaussian noise is still drawn from torch's generator, ``torch.empty(shape).normal_()`` exactly as
  ``torch.distributions.Normal.rsample`` draws it, so a seeded run samples the same actions as SB3's.
- :meth:`NumpyPPO.train`: SB3's ``PPO.train`` written out by hand: the clipped surrogate, the value loss
  (optionally clipped), the entropy bonus, their gradients (backpropagation through the two MLPs), gradient
  clipping by global norm, and torch's Adam (``torch.optim.Adam``'s single-tensor formula). Minibatches come
  from the same ``np.random.permutation`` per epoch as SB3's ``RolloutBuffer.get``.

Everything else is SB3's: the policy object (an ``ActorCriticPolicy``), VecNormalize, the rollout buffer and GAE,
callbacks, logging, ``save``/``load`` and deterministic ``predict``. The policy's parameters and Adam's moments
live in one flat buffer each, shared between the torch tensors and their numpy views, so a checkpoint saved here
is a plain SB3 PPO checkpoint (it loads with ``stable_baselines3.PPO.load`` and resumes with either class).

Scope (checked at construction, with a clear error otherwise): a ``Box`` action space, ``MlpPolicy`` (flatten
features, separate or shared-nothing pi/vf MLPs of Tanh or ReLU layers), no gSDE, Adam.
tests/test_numpy_ppo.py holds it to SB3: the same rollout buffer, and the same parameters after ``train``.
"""
from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.utils import explained_variance
from stable_baselines3.common.vec_env import VecEnv

LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))


class _Mlp:
    """numpy views of one ``nn.Sequential`` of (Linear, activation) pairs plus its output Linear."""

    def __init__(self, hidden: th.nn.Module, head: th.nn.Linear, grads: dict[int, np.ndarray]) -> None:
        self.layers: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        acts: list[str] = []
        for mod in hidden:
            if isinstance(mod, th.nn.Linear):
                self.layers.append(_linear_views(mod, grads))
            elif isinstance(mod, th.nn.Tanh):
                acts.append("tanh")
            elif isinstance(mod, th.nn.ReLU):
                acts.append("relu")
            else:
                raise ValueError(f"NumpyPPO supports Linear, Tanh and ReLU layers, not {type(mod).__name__}")
        if len(acts) != len(self.layers):
            raise ValueError("NumpyPPO expects one activation after every hidden Linear layer")
        self.acts = acts
        self.head = _linear_views(head, grads)

    def forward(self, x: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """Output and the hidden activations (kept for :meth:`backward`)."""
        hs = [x]
        for (w, b, _, _), act in zip(self.layers, self.acts):
            a = hs[-1] @ w.T
            a += b
            if act == "tanh":
                np.tanh(a, out=a)
            else:
                np.maximum(a, 0.0, out=a)
            hs.append(a)
        w, b, _, _ = self.head
        out = hs[-1] @ w.T
        out += b
        return out, hs

    def backward(self, dout: np.ndarray, hs: list[np.ndarray]) -> None:
        """Write d(loss)/d(parameters) into the gradient views, given d(loss)/d(output)."""
        w, _, gw, gb = self.head
        np.matmul(dout.T, hs[-1], out=gw)
        dout.sum(axis=0, out=gb)
        d = dout @ w
        for i in range(len(self.layers) - 1, -1, -1):
            w, _, gw, gb = self.layers[i]
            h = hs[i + 1]
            if self.acts[i] == "tanh":
                d *= 1.0 - h * h
            else:
                d *= h > 0
            np.matmul(d.T, hs[i], out=gw)
            d.sum(axis=0, out=gb)
            if i:
                d = d @ w


def _linear_views(lin: th.nn.Linear, grads: dict[int, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                                             np.ndarray]:
    if lin.bias is None:
        raise ValueError("NumpyPPO expects Linear layers with a bias")
    return (lin.weight.detach().numpy(), lin.bias.detach().numpy(), grads[id(lin.weight)], grads[id(lin.bias)])


class NumpyPPO(PPO):
    """``stable_baselines3.PPO`` whose rollout forward and update run in numpy (see the module docstring).

    Construct, ``learn``, ``save`` and ``load`` it exactly like SB3's PPO."""

    def _setup_model(self) -> None:
        super()._setup_model()
        self._check_supported()
        self._flatten_parameters()

    # ------------------------------------------------------------------------------------------ set-up
    def _check_supported(self) -> None:
        from stable_baselines3.common.distributions import DiagGaussianDistribution
        from stable_baselines3.common.torch_layers import FlattenExtractor

        pol = self.policy
        problems = []
        if not isinstance(self.action_space, spaces.Box):
            problems.append(f"a Box action space (got {type(self.action_space).__name__})")
        if self.use_sde:
            problems.append("no gSDE (use_sde=False)")
        if not isinstance(getattr(pol, "action_dist", None), DiagGaussianDistribution):
            problems.append("a diagonal Gaussian action distribution")
        if not isinstance(pol.pi_features_extractor, FlattenExtractor) or \
                not isinstance(pol.vf_features_extractor, FlattenExtractor):
            problems.append("MlpPolicy's flatten features extractor")
        if pol.squash_output:
            problems.append("no squashed output")
        if not isinstance(pol.optimizer, th.optim.Adam):
            problems.append(f"the Adam optimiser (got {type(pol.optimizer).__name__})")
        elif pol.optimizer.defaults.get("weight_decay", 0) or pol.optimizer.defaults.get("amsgrad", False) \
                or pol.optimizer.defaults.get("maximize", False):
            problems.append("plain Adam (no weight decay, amsgrad or maximize)")
        if type(self.rollout_buffer) is not RolloutBuffer:
            problems.append("SB3's RolloutBuffer")
        if problems:
            raise ValueError("NumpyPPO needs " + "; ".join(problems) + ". Use stable_baselines3.PPO instead.")

    def _flatten_parameters(self) -> None:
        """Move every policy parameter into one flat float32 buffer (torch tensors and numpy views of it),
        and allocate the flat gradient and Adam moment buffers."""
        params = list(self.policy.parameters())
        sizes = [p.numel() for p in params]
        flat = th.zeros(sum(sizes), dtype=th.float32)
        off = 0
        for p, n in zip(params, sizes):
            view = flat[off:off + n].view_as(p)
            view.copy_(p.data)
            p.data = view
            off += n
        self._params = params
        self._ptrs = [p.data_ptr() for p in params]
        self._flat = flat.numpy()
        if getattr(self, "_grad", None) is None or self._grad.shape != self._flat.shape:
            self._grad = np.zeros_like(self._flat)
            self._exp_avg = th.zeros_like(flat)
            self._exp_avg_sq = th.zeros_like(flat)
            self._adam_steps = 0
        grads: dict[int, np.ndarray] = {}
        off = 0
        for p, n in zip(params, sizes):
            grads[id(p)] = self._grad[off:off + n].reshape(p.shape)
            off += n
        pol = self.policy
        self._pi = _Mlp(pol.mlp_extractor.policy_net, pol.action_net, grads)
        self._vf = _Mlp(pol.mlp_extractor.value_net, pol.value_net, grads)
        self._log_std = pol.log_std.detach().numpy()
        self._g_log_std = grads[id(pol.log_std)]
        covered = {id(pol.log_std)} | {id(p) for m in (pol.mlp_extractor, pol.action_net, pol.value_net)
                                       for p in m.parameters()}
        if covered != {id(p) for p in params}:
            raise ValueError("NumpyPPO: the policy has parameters outside its MLPs and log_std")

    def _ensure_flat(self) -> None:
        """Re-bind the parameters to the flat buffer when something replaced a parameter's ``.data`` (e.g.
        ``torch.nn.utils.vector_to_parameters``; SB3's own loading copies in place and keeps the binding)."""
        now = list(self.policy.parameters())
        if len(now) != len(self._params) or any(a is not b for a, b in zip(now, self._params)) \
                or [p.data_ptr() for p in now] != self._ptrs:
            self._flatten_parameters()

    def _adam_state_in(self) -> None:
        """Adopt the torch optimiser's Adam state (e.g. just loaded from a checkpoint) into the flat moments, and
        point the optimiser's state at views of them, so a later save writes what this class trained."""
        opt = self.policy.optimizer
        avg, avg_sq = self._exp_avg, self._exp_avg_sq
        off = 0
        steps = set()
        for p in self._params:
            n = p.numel()
            st = opt.state.get(p)
            va, vs = avg[off:off + n].view_as(p), avg_sq[off:off + n].view_as(p)
            if st and "exp_avg" in st:
                if st["exp_avg"].data_ptr() != va.data_ptr():
                    va.copy_(st["exp_avg"])
                    vs.copy_(st["exp_avg_sq"])
                steps.add(int(st["step"]))
            else:
                steps.add(self._adam_steps)
            opt.state[p] = {"step": th.tensor(float(self._adam_steps), dtype=th.float32), "exp_avg": va,
                            "exp_avg_sq": vs}
            off += n
        if len(steps) != 1:
            raise ValueError(f"NumpyPPO: Adam step counts differ between parameters {sorted(steps)}")
        self._adam_steps = steps.pop()
        self._adam_state_out()

    def _adam_state_out(self) -> None:
        for p in self._params:
            self.policy.optimizer.state[p]["step"].fill_(float(self._adam_steps))

    def get_parameters(self) -> dict[str, dict]:
        if self.policy.optimizer.state:
            self._adam_state_out()
        return super().get_parameters()

    # ------------------------------------------------------------------------------------------ forward
    def _np_obs(self, obs: Any) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32)
        return x.reshape(len(x), -1)

    def _value(self, x: np.ndarray) -> np.ndarray:
        return self._vf.forward(x)[0][:, 0]

    def _log_prob(self, actions: np.ndarray, mean: np.ndarray) -> np.ndarray:
        """``DiagGaussianDistribution.log_prob``: the sum over action dims of torch's ``Normal.log_prob``."""
        std = np.exp(self._log_std)
        var = std * std
        z = actions - mean
        return (-(z * z) / (2 * var) - self._log_std - LOG_SQRT_2PI).sum(axis=1)

    def sample_actions(self, obs: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``ActorCriticPolicy.forward`` in numpy: sampled actions, values and log-probabilities for a batch of
        observations. The noise is ``torch.empty(shape).normal_()``, as ``Normal.rsample`` draws it."""
        x = self._np_obs(obs)
        mean = self._pi.forward(x)[0]
        values = self._value(x)
        eps = th.empty(mean.shape, dtype=th.float32).normal_().numpy()
        actions = mean + eps * np.exp(self._log_std)
        return actions, values, self._log_prob(actions, mean)

    # ------------------------------------------------------------------------------------------ rollouts
    def collect_rollouts(self, env: VecEnv, callback: BaseCallback, rollout_buffer: RolloutBuffer,
                         n_rollout_steps: int) -> bool:
        """SB3's ``OnPolicyAlgorithm.collect_rollouts`` with the policy forward in numpy (same samples)."""
        assert self._last_obs is not None, "No previous observation was provided"
        self._ensure_flat()
        self.policy.set_training_mode(False)
        n_steps = 0
        rollout_buffer.reset()
        callback.on_rollout_start()
        low, high = self.action_space.low, self.action_space.high
        rb = rollout_buffer
        while n_steps < n_rollout_steps:
            actions, values, log_probs = self.sample_actions(self._last_obs)
            clipped_actions = np.clip(actions, low, high)
            new_obs, rewards, dones, infos = env.step(clipped_actions)
            self.num_timesteps += env.num_envs
            callback.update_locals(locals())
            if not callback.on_step():
                return False
            self._update_info_buffer(infos, dones)
            n_steps += 1
            for idx, done in enumerate(dones):          # timeouts bootstrap with the value (SB3 issue #633)
                if done and infos[idx].get("terminal_observation") is not None \
                        and infos[idx].get("TimeLimit.truncated", False):
                    term = self._np_obs(np.asarray(infos[idx]["terminal_observation"])[None])
                    rewards[idx] += self.gamma * self._value(term)[0]
            pos = rb.pos
            rb.observations[pos] = self._last_obs
            rb.actions[pos] = actions.reshape(rb.n_envs, rb.action_dim)
            rb.rewards[pos] = rewards
            rb.episode_starts[pos] = self._last_episode_starts
            rb.values[pos] = values
            rb.log_probs[pos] = log_probs
            rb.pos += 1
            if rb.pos == rb.buffer_size:
                rb.full = True
            self._last_obs = new_obs
            self._last_episode_starts = dones
        values = self._value(self._np_obs(new_obs))
        rollout_buffer.compute_returns_and_advantage(last_values=th.as_tensor(values), dones=dones)
        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    # ------------------------------------------------------------------------------------------ update
    def _minibatches(self) -> Iterator[tuple[np.ndarray, ...]]:
        """One epoch of minibatches in ``RolloutBuffer.get``'s order (one ``np.random.permutation`` per epoch)."""
        rb = self.rollout_buffer
        n = rb.buffer_size * rb.n_envs
        idx = np.random.permutation(n)
        flat = self._flat_buffer
        cols = [a[idx] for a in flat]
        bs = self.batch_size if self.batch_size is not None else n
        for start in range(0, n, bs):
            yield tuple(c[start:start + bs] for c in cols)

    def train(self) -> None:
        """SB3's ``PPO.train``: ``n_epochs`` passes of clipped-surrogate minibatch updates, in numpy."""
        self.policy.set_training_mode(True)
        self._ensure_flat()
        self._update_learning_rate(self.policy.optimizer)
        lr = float(self.policy.optimizer.param_groups[0]["lr"])
        beta1, beta2 = self.policy.optimizer.defaults["betas"]
        adam_eps = float(self.policy.optimizer.defaults["eps"])
        self._adam_state_in()
        clip_range = float(self.clip_range(self._current_progress_remaining))  # type: ignore[operator]
        clip_range_vf = (float(self.clip_range_vf(self._current_progress_remaining))  # type: ignore[operator]
                         if self.clip_range_vf is not None else None)
        rb = self.rollout_buffer

        def swap_flatten(a: np.ndarray) -> np.ndarray:
            shape = a.shape
            if len(shape) < 3:
                shape = (*shape, 1)
            return a.swapaxes(0, 1).reshape(shape[0] * shape[1], *shape[2:])

        self._flat_buffer = [swap_flatten(rb.observations).reshape(rb.buffer_size * rb.n_envs, -1)
                             .astype(np.float32, copy=False), swap_flatten(rb.actions).astype(np.float32, copy=False),
                             swap_flatten(rb.values)[:, 0].astype(np.float32),
                             swap_flatten(rb.log_probs)[:, 0].astype(np.float32),
                             swap_flatten(rb.advantages)[:, 0].astype(np.float32),
                             swap_flatten(rb.returns)[:, 0].astype(np.float32)]
        entropy_losses, pg_losses, value_losses, clip_fractions = [], [], [], []
        approx_kl_divs: list[float] = []
        loss = 0.0
        continue_training = True
        flat, grad = self._flat, self._grad
        m, v = self._exp_avg.numpy(), self._exp_avg_sq.numpy()
        log_std, g_log_std = self._log_std, self._g_log_std
        for epoch in range(self.n_epochs):
            approx_kl_divs = []
            for obs, actions, old_values, old_log_prob, advantages, returns in self._minibatches():
                B = len(obs)
                mean, hs_pi = self._pi.forward(obs)
                vals, hs_vf = self._vf.forward(obs)
                vals = vals[:, 0]
                std = np.exp(log_std)
                var = std * std
                z = actions - mean
                log_prob = (-(z * z) / (2 * var) - log_std - LOG_SQRT_2PI).sum(axis=1)
                if self.normalize_advantage and B > 1:
                    advantages = (advantages - advantages.mean()) / (advantages.std(ddof=1) + 1e-8)
                log_ratio = log_prob - old_log_prob
                ratio = np.exp(log_ratio)
                clipped = np.clip(ratio, 1 - clip_range, 1 + clip_range)
                p1, p2 = advantages * ratio, advantages * clipped
                policy_loss = -np.minimum(p1, p2).mean()
                pg_losses.append(float(policy_loss))
                clip_fractions.append(float(np.mean(np.abs(ratio - 1) > clip_range)))
                if clip_range_vf is None:
                    values_pred = vals
                    vf_inside = None
                else:
                    dv_ = vals - old_values
                    values_pred = old_values + np.clip(dv_, -clip_range_vf, clip_range_vf)
                    vf_inside = (dv_ >= -clip_range_vf) & (dv_ <= clip_range_vf)
                err = values_pred - returns
                value_loss = float(np.mean(err * err))
                value_losses.append(value_loss)
                entropy = (0.5 + LOG_SQRT_2PI + log_std).sum()     # the same for every sample
                entropy_loss = -float(entropy)
                entropy_losses.append(entropy_loss)
                loss = float(policy_loss) + self.ent_coef * entropy_loss + self.vf_coef * value_loss
                approx_kl_div = float(np.mean((ratio - 1) - log_ratio))
                approx_kl_divs.append(approx_kl_div)
                if self.target_kl is not None and approx_kl_div > 1.5 * self.target_kl:
                    continue_training = False
                    if self.verbose >= 1:
                        print(f"Early stopping at step {epoch} due to reaching max kl: {approx_kl_div:.2f}")
                    break
                # backward: torch.min sends half the gradient to each side of a tie, clamp passes it inside
                inside = (ratio >= 1 - clip_range) & (ratio <= 1 + clip_range)
                w = np.where(p1 < p2, 1.0, np.where(p1 == p2, 0.5 + 0.5 * inside, inside)).astype(np.float32)
                dlp = (-(advantages * w) / B) * ratio                # d policy_loss / d log_prob
                zv = z / var
                dmean = dlp[:, None] * zv
                g_log_std[...] = (dlp[:, None] * (z * zv - 1.0)).sum(axis=0) - self.ent_coef
                self._pi.backward(dmean.astype(np.float32, copy=False), hs_pi)
                dvals = (2.0 * self.vf_coef / B) * err
                if vf_inside is not None:
                    dvals = dvals * vf_inside
                self._vf.backward(dvals[:, None].astype(np.float32, copy=False), hs_vf)
                # torch.nn.utils.clip_grad_norm_(max_norm) then torch.optim.Adam (single-tensor formula)
                total_norm = math.sqrt(float(np.dot(grad, grad)))
                grad *= min(self.max_grad_norm / (total_norm + 1e-6), 1.0)
                self._adam_steps += 1
                t = self._adam_steps
                m += (grad - m) * (1 - beta1)
                v *= beta2
                v += (1 - beta2) * grad * grad
                step_size = lr / (1 - beta1 ** t)
                denom = np.sqrt(v)
                denom /= math.sqrt(1 - beta2 ** t)
                denom += adam_eps
                flat -= step_size * (m / denom)
            self._n_updates += 1
            if not continue_training:
                break
        self._adam_state_out()
        self._flat_buffer = []
        explained_var = explained_variance(rb.values.flatten(), rb.returns.flatten())
        self.logger.record("train/entropy_loss", np.mean(entropy_losses))
        self.logger.record("train/policy_gradient_loss", np.mean(pg_losses))
        self.logger.record("train/value_loss", np.mean(value_losses))
        self.logger.record("train/approx_kl", np.mean(approx_kl_divs))
        self.logger.record("train/clip_fraction", np.mean(clip_fractions))
        self.logger.record("train/loss", loss)
        self.logger.record("train/explained_variance", explained_var)
        self.logger.record("train/std", float(np.exp(log_std).mean()))
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/clip_range", clip_range)
        if clip_range_vf is not None:
            self.logger.record("train/clip_range_vf", clip_range_vf)
