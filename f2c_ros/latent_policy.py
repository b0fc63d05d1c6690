"""The latent policy: an SB3 PPO policy acting on the belief (mean, optionally log-variance), plain logic that
the policy node (``f2c_ros.nodes.policy_node``) and a belief node hosting its policy
(``f2c_ros.nodes.belief_node``) share.
Testable without a graph; imports neither node.

Action spaces: a ``Box`` policy (Bipedal) acts with float32 commands clipped to its box; a ``MultiDiscrete``
policy (SUMO: one green phase per junction) with int64 category indices, the mode of each component's
categorical (``predict``, SB3's own arithmetic, so that a graph run acts as the in-process evaluation does, ties
and all). :meth:`LatentPolicy.check_action` checks the policy against the scenario's action.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["LatentPolicy", "PolicyError", "load_vecnormalize", "vecnormalize_path_for"]


class PolicyError(ValueError):
    """A belief message the policy cannot act on (``reason`` says why), or a policy that does not fit."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


def vecnormalize_path_for(policy_path: str | Path) -> Path:
    """``<zip without .zip>_vecnormalize.pkl`` (the naming of ``experiments.bipedal.collect``)."""
    p = Path(policy_path)
    return p.with_name(p.name.removesuffix(".zip") + "_vecnormalize.pkl")


class LatentPolicy:
    """An SB3 policy acting on the belief (plain logic, testable without a graph).

    Args:
        model: A loaded SB3 model (``PPO``) whose observation space is ``Box(D)`` or ``Box(2 D)``.
        vecnormalize: A frozen ``VecNormalize`` (``training=False``) or None.
        use_variance: Feed ``[mean, logvar]`` (True), the mean only (False) or decide from the policy's
            input size at the first belief (None: D inputs -> mean, 2 D -> mean and logvar).
        deterministic: Deterministic actions (the mode of the action distribution).
    """

    def __init__(self, model: Any, vecnormalize: Any = None, use_variance: bool | None = None,
                 deterministic: bool = True) -> None:
        space = model.observation_space
        if getattr(space, "shape", None) is None or len(space.shape) != 1:
            raise PolicyError("wrong_policy", f"the policy's observation space {space} is not a flat Box")
        self.model = model
        self.vecnormalize = vecnormalize
        self.obs_dim = int(space.shape[0])
        self.use_variance = use_variance
        self.deterministic = bool(deterministic)
        act = model.action_space
        kind = type(act).__name__
        if kind not in ("Box", "MultiDiscrete"):
            raise PolicyError("wrong_policy", f"the policy's action space {act} is neither a Box nor a MultiDiscrete")
        self.action_dim = int(np.prod(act.shape))
        """Number of action values (a MultiDiscrete policy's components)."""
        self.nvec = tuple(int(n) for n in np.asarray(act.nvec).reshape(-1)) if kind == "MultiDiscrete" else None
        """Categories per component of a MultiDiscrete policy (None: a Box policy)."""
        self._low = np.asarray(getattr(act, "low", -np.inf), np.float32)
        self._high = np.asarray(getattr(act, "high", np.inf), np.float32)

    @classmethod
    def load(cls, policy_path: str | Path, vecnormalize_path: str | Path | None = None,
             use_variance: bool | None = None, deterministic: bool = True) -> LatentPolicy:
        """Load a PPO zip and (optionally) its VecNormalize statistics.

        vecnormalize_path: None or '' = the sibling ``<stem>_vecnormalize.pkl`` when it exists, ``'none'`` =
        no normalisation, else that file (which must exist).
        """
        from stable_baselines3 import PPO

        policy_path = Path(policy_path)
        if not policy_path.exists():
            raise FileNotFoundError(f"policy not found: {policy_path} (train one with experiments.bipedal.policy, "
                                    "or pass -p policy:=<zip>)")
        model = PPO.load(str(policy_path), device="cpu")
        vn = None
        if vecnormalize_path is None or str(vecnormalize_path) == "":
            auto = vecnormalize_path_for(policy_path)
            vecnormalize_path = auto if auto.exists() else "none"
        if str(vecnormalize_path).lower() != "none":
            vn = load_vecnormalize(vecnormalize_path, model)
        return cls(model, vn, use_variance, deterministic)

    def check_action(self, names: Any, nvec: Any = None, what: str = "the policy") -> None:
        """Raise :class:`PolicyError` (``wrong_policy``) unless this policy's actions are the scenario's: one value
        per action name (``names``), multi-discrete with these ``nvec`` (None: a Box action)."""
        names = list(names)
        want_nvec = None if nvec is None else tuple(int(n) for n in nvec)
        space = self.model.action_space
        if self.nvec != want_nvec or self.action_dim != len(names):
            want = f"MultiDiscrete({list(want_nvec)})" if want_nvec else f"Box of {len(names)} values"
            raise PolicyError("wrong_policy", f"{what} acts in {space}, the scenario's action is {want} "
                                              f"(names {' '.join(names)})")

    def resolve_variance(self, latent_dim: int) -> bool:
        """Whether to feed the log-variance, for a belief of size ``latent_dim`` (checks the policy's input)."""
        D = int(latent_dim)
        if self.use_variance is None:
            if self.obs_dim == D:
                self.use_variance = False
            elif self.obs_dim == 2 * D:
                self.use_variance = True
            else:
                raise PolicyError("wrong_length", f"the policy takes {self.obs_dim} inputs, but the belief has D = "
                                                  f"{D} (expected D for the mean or 2 D for mean and logvar)")
        want = 2 * D if self.use_variance else D
        if self.obs_dim != want:
            raise PolicyError("wrong_length", f"the policy takes {self.obs_dim} inputs; a belief of D = {D} gives "
                                              f"{want} with use_variance={self.use_variance}")
        return bool(self.use_variance)

    def observation(self, mean: Any, variance: Any) -> np.ndarray:
        """The policy input BEFORE VecNormalize, exactly as ``BeliefObservation`` builds it (float32).

        Raises:
            PolicyError: Wrong sizes, NaN/Inf, or non-positive variances (reason in ``.reason``).
        """
        m = np.asarray(mean, dtype=np.float64).reshape(-1)
        if not np.isfinite(m).all():
            raise PolicyError("non_finite", "belief mean has NaN/Inf")
        use_var = self.resolve_variance(m.shape[0])
        mean32 = m.astype(np.float32)
        if not use_var:
            return mean32
        v = np.asarray(variance, dtype=np.float64).reshape(-1)
        if v.shape != m.shape:
            raise PolicyError("wrong_length", f"belief variance has {v.shape[0]} entries, the mean {m.shape[0]}")
        if not (np.isfinite(v).all() and (v > 0).all()):
            raise PolicyError("non_finite", "belief variance must be finite and > 0")
        return np.concatenate([mean32, np.log(v).astype(np.float32)]).astype(np.float32)

    def _lean_act(self, latent_dim: int) -> _LeanAct | None:
        """The in-place act of :class:`_LeanAct` for a belief of ``latent_dim`` (decided once per size), or
        None when the actor is not the numpy one or the sizes do not fit (the general path handles those)."""
        if getattr(self, "_lean_dim", None) == latent_dim:
            return self._lean
        try:
            use_var = self.resolve_variance(latent_dim)
        except PolicyError:
            return None                          # not kept: the general path raises the error
        fast = self._fast_forward()
        layers = getattr(fast, "layers", None) if fast else None
        vn = self.vecnormalize
        lean = None
        if layers is not None and (vn is None or type(getattr(vn, "obs_rms", None)).__name__ == "RunningMeanStd"):
            lean = _LeanAct(layers, self.obs_dim, latent_dim, use_var, vn, self._low, self._high)
        self._lean_dim, self._lean = latent_dim, lean
        return lean

    def _fast_forward(self) -> Any:
        """For a deterministic MlpPolicy with Box actions, the actor's forward pass without ``predict``'s
        preprocessing: numpy float64 matmuls when the actor is plain Linear/Tanh/ReLU layers on flat inputs
        (SB3's default; ~8 us here, equal to SB3's float32 actions within 1e-5, tested), else the same torch ops
        as ``predict`` (~40 us instead of 125 us)."""
        if getattr(self, "_fast", None) is None:
            pol = getattr(self.model, "policy", None)
            ok = (self.deterministic and pol is not None and hasattr(pol, "mlp_extractor")
                  and hasattr(pol, "action_net") and type(self.model.action_space).__name__ == "Box"
                  and getattr(pol, "squash_output", False) is False)
            self._fast = False
            if ok:
                self._fast = _numpy_actor(pol) or _torch_actor(pol)
        return self._fast

    def act(self, mean: Any, variance: Any = None) -> np.ndarray:
        """The action for one belief: float32 [A] clipped to a Box action space, or int64 [A] category indices
        of a MultiDiscrete one (deterministic: the most likely category of each component)."""
        lean = self._lean_act(np.shape(mean)[-1] if np.ndim(mean) else 0)
        if lean is not None:
            action = lean(mean, variance)
            if action is not None:
                return action
        obs = self.observation(mean, variance)
        if self.vecnormalize is not None:
            obs = self.vecnormalize.normalize_obs(obs)
        fast = self._fast_forward()
        if fast:
            a = np.asarray(fast(obs), dtype=np.float32).reshape(self.action_dim)
            return np.clip(a, self._low, self._high)
        action, _ = self.model.predict(obs, deterministic=self.deterministic)
        if self.nvec is not None:
            return np.asarray(action, dtype=np.int64).reshape(self.action_dim)
        a = np.asarray(action, dtype=np.float32).reshape(self.action_dim)
        return np.clip(a, self._low, self._high)


def _numpy_actor(pol: Any) -> Any:
    """``obs -> action mean`` in numpy float64 for an SB3 actor made of Linear/Tanh/ReLU layers after a
    FlattenExtractor; ``None`` for any other architecture."""
    import torch
    from stable_baselines3.common.torch_layers import FlattenExtractor

    if not isinstance(pol.pi_features_extractor, FlattenExtractor) or not isinstance(pol.action_net, torch.nn.Linear):
        return None
    acts = {torch.nn.Tanh: np.tanh, torch.nn.ReLU: lambda x: np.maximum(x, 0.0)}
    layers: list[tuple[np.ndarray, np.ndarray] | Any] = []
    for mod in list(pol.mlp_extractor.policy_net) + [pol.action_net]:
        if isinstance(mod, torch.nn.Linear):
            b = mod.bias if mod.bias is not None else torch.zeros(mod.out_features)
            layers.append((mod.weight.detach().double().numpy().T.copy(), b.detach().double().numpy().copy()))
        elif type(mod) in acts:
            layers.append(acts[type(mod)])
        else:
            return None

    def forward(obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, np.float64).reshape(-1)
        for layer in layers:
            x = layer(x) if callable(layer) else x @ layer[0] + layer[1]
        return x
    forward.layers = [(layer if not callable(layer) else (np.tanh if layer is np.tanh else "relu"))  # type: ignore
                      for layer in layers]
    return forward


class _LeanAct:
    """:meth:`LatentPolicy.act` for the numpy actor with preallocated buffers and in-place ops: the same
    arithmetic (float32 observation, VecNormalize's ``clip((obs - mean) / sqrt(var + eps))`` cast to float32,
    float64 layers, float32 action clipped), about a third of the numpy calls (equal outputs, tested).
    ``__call__`` returns None for an input it does not take (bad sizes, NaN/Inf, variance <= 0): the general
    path then raises the precise error."""

    def __init__(self, layers: list[Any], n_in: int, latent_dim: int, use_variance: bool, vecnormalize: Any,
                 low: np.ndarray, high: np.ndarray) -> None:
        self.D, self.use_variance = latent_dim, use_variance
        self.obs32 = np.zeros(n_in, np.float32)
        self.x64 = np.zeros(n_in, np.float64)
        self.log64 = np.zeros(latent_dim, np.float64)
        self.norm = None
        if vecnormalize is not None and vecnormalize.norm_obs:
            rms = vecnormalize.obs_rms
            self.norm = (np.asarray(rms.mean, np.float64), np.sqrt(rms.var + vecnormalize.epsilon),
                         float(vecnormalize.clip_obs))
        self.prog = []
        width = n_in
        for layer in layers:
            if isinstance(layer, tuple):
                w, b = layer
                width = w.shape[1]
                self.prog.append((w, b, np.zeros(width, np.float64)))
            else:
                self.prog.append(layer)
        self.low, self.high = low, high

    def __call__(self, mean: Any, variance: Any) -> np.ndarray | None:
        D, obs = self.D, self.obs32
        try:
            np.copyto(obs[:D], mean, casting="same_kind")
            if self.use_variance:
                with np.errstate(divide="ignore", invalid="ignore"):
                    np.log(variance, out=self.log64)
                np.copyto(obs[D:], self.log64, casting="same_kind")
        except (TypeError, ValueError):
            return None
        if not np.isfinite(obs).all():
            return None
        x = self.x64
        if self.norm is not None:
            mu, std, clip = self.norm
            np.subtract(obs, mu, out=x)
            np.divide(x, std, out=x)
            np.clip(x, -clip, clip, out=x)
            np.copyto(obs, x, casting="same_kind")        # VecNormalize returns float32
        np.copyto(x, obs)
        for step in self.prog:
            if isinstance(step, tuple):
                w, b, out = step
                np.dot(x, w, out=out)
                np.add(out, b, out=out)
                x = out
            elif step == "relu":
                np.maximum(x, 0.0, out=x)
            else:
                np.tanh(x, out=x)
        return np.clip(x.astype(np.float32), self.low, self.high)


def _torch_actor(pol: Any) -> Any:
    """``obs -> action mean`` with the torch ops of SB3's ``predict`` minus its preprocessing."""
    import torch

    def forward(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            x = torch.as_tensor(np.asarray(obs, np.float32)).reshape(1, -1)
            latent = pol.mlp_extractor.forward_actor(pol.extract_features(x, pol.pi_features_extractor))
            return pol.action_net(latent)[0].numpy()
    return forward


def load_vecnormalize(path: str | Path, model: Any) -> Any:
    """A frozen VecNormalize (no stat updates, no reward scaling) loaded for ``model``'s spaces."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"VecNormalize statistics not found: {path} (or pass -p vecnormalize:=none)")

    class _Spaces(gym.Env):
        """A stand-in env that only carries the policy's spaces (VecNormalize.load needs a venv)."""

        observation_space = model.observation_space
        action_space = model.action_space

        def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[Any, dict]:
            return self.observation_space.sample(), {}

        def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
            return self.observation_space.sample(), 0.0, False, False, {}

    vn = VecNormalize.load(str(path), DummyVecEnv([_Spaces]))
    vn.training, vn.norm_reward = False, False
    return vn
