"""f2c_core.numpy_ppo.NumpyPPO against stable_baselines3.PPO: the same samples, the same update, the same files.

The env is a small linear system (no chaos, so float32 rounding differences stay at rounding level over a whole
``learn``) with a time limit, so the terminal-value bootstrap of truncated episodes is exercised too."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from f2c_core.numpy_ppo import NumpyPPO


class LinearEnv(gym.Env):
    """x' = 0.9 x + B a, reward -|x|^2 - 0.1 |a|^2; ends when |x| grows past 3, truncated after 40 steps."""

    observation_space = spaces.Box(-np.inf, np.inf, (6,), np.float32)
    action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)

    def __init__(self) -> None:
        self.B = np.random.default_rng(3).normal(0, 0.3, (6, 3)).astype(np.float32)
        self.t = 0
        self.x = np.zeros(6, np.float32)

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.x = self.np_random.normal(0, 1, 6).astype(np.float32)
        self.t = 0
        return self.x.copy(), {}

    def step(self, a: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        self.x = (0.9 * self.x + self.B @ a).astype(np.float32)
        self.t += 1
        reward = -float(self.x @ self.x) - 0.1 * float(a @ a)
        return self.x.copy(), reward, bool(np.abs(self.x).max() > 3), self.t >= 40, {}


def make(cls: type, seed: int = 0, **kw: object) -> PPO:
    def env() -> gym.Env:
        return gym.wrappers.TimeLimit(LinearEnv(), 40)

    venv = VecNormalize(DummyVecEnv([env, env]), gamma=0.99)
    venv.seed(seed)
    args = dict(n_steps=64, batch_size=32, n_epochs=3, learning_rate=1e-3, clip_range=0.2, seed=seed,
                device="cpu")
    args.update(kw)
    return cls("MlpPolicy", venv, **args)


def params(model: PPO) -> np.ndarray:
    return th.nn.utils.parameters_to_vector(model.policy.parameters()).detach().numpy().copy()


@pytest.fixture(autouse=True)
def one_thread() -> None:
    th.set_num_threads(1)


@pytest.mark.parametrize("policy_kwargs", [None, {"net_arch": {"pi": [32], "vf": [16, 16]},
                                                  "activation_fn": th.nn.ReLU}])
def test_forward_samples_what_sb3_samples(policy_kwargs: dict | None) -> None:
    a, b = make(PPO, policy_kwargs=policy_kwargs), make(NumpyPPO, policy_kwargs=policy_kwargs)
    np.testing.assert_array_equal(params(a), params(b))
    obs = np.random.default_rng(0).normal(0, 2, (5, 6)).astype(np.float32)
    th.manual_seed(11)
    with th.no_grad():
        act, val, logp = a.policy(th.as_tensor(obs))
    th.manual_seed(11)
    act2, val2, logp2 = b.sample_actions(obs)
    np.testing.assert_allclose(act2, act.numpy(), atol=1e-6)
    np.testing.assert_allclose(val2, val.numpy().ravel(), atol=1e-5)
    np.testing.assert_allclose(logp2, logp.numpy(), atol=1e-5)


@pytest.mark.parametrize("extra", [{}, {"ent_coef": 0.01, "clip_range_vf": 0.1, "normalize_advantage": False},
                                   {"target_kl": 0.002, "n_epochs": 8}])
def test_learn_gives_sb3s_parameters(extra: dict) -> None:
    """Rollouts (torch's noise, numpy's forward), minibatch order, losses, gradients, clipping, Adam: after two
    rollouts and updates both classes hold the same parameters and log the same losses."""
    a = make(PPO, **extra)          # construction seeds torch and numpy: build and run one class, then the other
    a.learn(256)
    b = make(NumpyPPO, **extra)
    b.learn(256)
    np.testing.assert_allclose(params(b), params(a), atol=2e-5)
    assert np.abs(params(b) - params(make(PPO, **extra))).max() > 1e-3   # the parameters did move
    for key in ("train/policy_gradient_loss", "train/value_loss", "train/approx_kl", "train/clip_fraction",
                "train/std", "train/entropy_loss", "train/explained_variance"):
        assert b.logger.name_to_value[key] == pytest.approx(a.logger.name_to_value[key], rel=1e-4, abs=1e-6), key
    # SB3's train leaves its buffer flattened env-major (RolloutBuffer.get); NumpyPPO's stays (steps, envs)
    np.testing.assert_allclose(b.rollout_buffer.returns.swapaxes(0, 1).ravel(), a.rollout_buffer.returns.ravel(),
                               atol=1e-4)


def test_update_moves_every_parameter_like_sb3() -> None:
    """One train() on an identical rollout buffer: the per-parameter change equals SB3's."""
    a = make(PPO, ent_coef=0.05)
    _, cb = a._setup_learn(10**4, None)
    a.collect_rollouts(a.env, cb, a.rollout_buffer, a.n_steps)
    b = make(NumpyPPO, ent_coef=0.05)
    b._setup_learn(10**4, None)
    for key in ("observations", "actions", "rewards", "episode_starts", "values", "log_probs", "advantages",
                "returns"):
        getattr(b.rollout_buffer, key)[...] = getattr(a.rollout_buffer, key)
    b.rollout_buffer.full, b.rollout_buffer.pos = True, a.rollout_buffer.pos
    before = params(a)
    for m in (a, b):
        np.random.seed(4)
        m.train()
    delta_a, delta_b = params(a) - before, params(b) - before
    assert np.count_nonzero(delta_a) > 0.95 * delta_a.size
    np.testing.assert_allclose(delta_b, delta_a, atol=1e-6)


def test_parameters_replaced_from_outside_are_used() -> None:
    """``vector_to_parameters`` replaces each parameter's ``.data``; the next rollout and update use the new
    values (NumpyPPO re-binds its flat buffer), as SB3's own code does."""
    a = make(PPO)
    new = th.nn.utils.parameters_to_vector(a.policy.parameters()).detach() * 0.5
    th.nn.utils.vector_to_parameters(new.clone(), a.policy.parameters())   # (the parameters become views of it)
    a.learn(128)
    b = make(NumpyPPO)
    th.nn.utils.vector_to_parameters(new.clone(), b.policy.parameters())
    b.learn(128)
    np.testing.assert_allclose(params(b), params(a), atol=2e-5)


def test_checkpoints_are_sb3_checkpoints(tmp_path) -> None:
    """A NumpyPPO checkpoint loads in SB3's PPO with the same weights and Adam moments, and training resumed
    from it continues the same in both classes."""
    b = make(NumpyPPO)
    b.learn(128)
    b.save(tmp_path / "np.zip")
    a = PPO.load(tmp_path / "np.zip", device="cpu")
    np.testing.assert_array_equal(params(a), params(b))
    sa, sb = a.policy.optimizer.state_dict()["state"], b.policy.optimizer.state_dict()["state"]
    assert sa.keys() == sb.keys() and len(sa) == len(list(b.policy.parameters()))
    for i in sa:
        assert float(sa[i]["step"]) == float(sb[i]["step"]) == 3 * 4   # 1 rollout of 2 x 64: 3 epochs x 4 of 32
        np.testing.assert_array_equal(sa[i]["exp_avg_sq"].numpy(), sb[i]["exp_avg_sq"].numpy())
    resumed = []
    for cls in (PPO, NumpyPPO):
        venv = make(PPO).get_env()      # a fresh VecNormalize each: the statistics are the env's, not the model's
        m = cls.load(tmp_path / "np.zip", env=venv, device="cpu")
        m.set_random_seed(5)
        venv.seed(5)
        m.learn(128, reset_num_timesteps=False)
        resumed.append(params(m))
    np.testing.assert_allclose(resumed[1], resumed[0], atol=2e-5)
    assert np.abs(resumed[1] - params(b)).max() > 1e-4


def test_unsupported_settings_say_so() -> None:
    venv = DummyVecEnv([lambda: gym.make("CartPole-v1")])
    with pytest.raises(ValueError, match="Box action space.*stable_baselines3.PPO instead"):
        NumpyPPO("MlpPolicy", venv, n_steps=16, batch_size=16, device="cpu")
    with pytest.raises(ValueError, match="gSDE"):
        make(NumpyPPO, use_sde=True)

