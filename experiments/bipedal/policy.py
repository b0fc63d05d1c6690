"""Stage 3 of the BipedalWalker pipeline (paper section 5.1, appendix D.1 step 3): PPO on a FROZEN representation
with missing views.

    python -m experiments.bipedal.policy --run-dir runs/bipedal --method f2c --k 2 --seed 0
    python -m experiments.bipedal.policy --run-dir runs/bipedal --method vanilla --k random --seed 1

One unit = (method, k, seed), trained into ``RUN/policy/<method>_k<k>_s<seed>/``:

    ppo_<steps>_steps.zip (+ _vecnormalize.pkl)   checkpoints every ``checkpoint_every`` timesteps (and the final)
    run.json                                      settings the unit was started with (a rerun must match)
    final.json                                    written when the unit is done: steps, wall time, speed
    tb/ppo_1/                                     TensorBoard: SB3's keys (rollout/ep_rew_mean, train/...) plus
                                                  charts/episodic_return and charts/episodic_length

Observation per method (sim_bridges.bipedal.env.make_bipedal_env): f2c / slac / slac_dropout / mvtcae -> the
belief mean of ``RUN/pretrain/<method>_s<seed>/best.pt`` (Eq. 11), cmc / cmc_dropout -> the average embedding of
the available views, vanilla -> Vanilla-RL: the 24 raw floats with missing views replaced by the mean of the
dataset's TRAIN split (D.1). Missing views: ``--k K`` drops K views uniformly at random at every step
(``random_k:K``, the paper's protocol: one policy per k); ``--k random`` draws k uniformly in 0..V-1 at every
step, then k random views (:class:`f2c_core.missing.RandomKPerStep`), so one policy sees every k; any other
pattern spec (``--k 'mix:none|fixed:lidar|random_k:1|random_k:2'``: one condition per episode) trains into
``RUN/policy/<method>_<spec slug>_s<seed>/``.

PPO: SB3's PPO algorithm, run by :class:`f2c_core.numpy_ppo.NumpyPPO` (SB3's PPO with the MLP forward, backward
and Adam in numpy: the same parameters to ~1e-7 after an update, ~7x cheaper minibatches; ``algo: sb3`` runs SB3's
own), with VecNormalize (obs and reward) and the RL Zoo BipedalWalker-v3 hyperparameters of stage 1
(``experiments.bipedal.collect.ZOO_PPO``), and the envs in one
:class:`sim_bridges.bipedal.vec_env.MultiViewVecEnv` (views, masks and the representation batched over envs),
all configurable in ``config/bipedal_protocol.yaml`` (``policy:``). Larger minibatches (256 over 16 envs x 512
steps) make the stage about twice as fast but learn measurably slower at 0.5M and 1M steps (bench/README.md,
"Policy stage"), so they are not the default.
Rerunning the same command resumes from the latest checkpoint for the remaining timesteps only
(``reset_num_timesteps=False``; the partial rollout since that checkpoint is not restored) and skips a unit that
is done.
"""
from __future__ import annotations

import argparse
import json
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from experiments.bipedal.collect import ZOO_PPO
from experiments.bipedal.protocol_config import DEFAULT_PROTOCOL_CONFIG, load_protocol, parse_set, repo_path
from experiments.rl_training import Checkpoint, Unit, list_checkpoints, read_json, train_unit, write_json
from f2c_core.errors import UserError, one_line
from f2c_core.missing import MissingPattern, RandomK, RandomKPerStep, parse_pattern

REPRESENTATION_METHODS = ("f2c", "slac", "slac_dropout", "slac_dropout_02", "slac_dropout_06", "mvtcae", "cmc",
                          "cmc_dropout")
"""Methods whose policy observes a pretrained representation (RUN/pretrain/<method>_s<seed>/best.pt)."""
METHODS = (*REPRESENTATION_METHODS, "vanilla")
"""Every method stage 3 trains a policy for (vanilla = Vanilla-RL, mean imputation, paper D.1)."""


# ---------------------------------------------------------------------------------------------- missing views
def parse_k(text: str | int) -> int | str:
    """``--k`` value: an int 0..4 (fixed number of missing views per step), ``random``, or any missing-view
    pattern spec of f2c_core.missing (e.g. ``mix:none|fixed:lidar|random_k:1|random_k:2``)."""
    if isinstance(text, int):
        return text
    text = str(text).strip()
    if text.lower() == "random":
        return "random"
    if ":" in text or text == "none":
        try:
            parse_pattern(text)                       # syntax only; view names are resolved by pattern_for_k
        except ValueError as e:
            if "unknown view" not in str(e):
                raise argparse.ArgumentTypeError(str(e)) from None
        return text
    try:
        k = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--k expects an integer number of missing views, 'random' or a "
                                         f"missing-view pattern (e.g. mix:none|random_k:1), got {text!r}") from None
    if k < 0:
        raise argparse.ArgumentTypeError(f"--k must be >= 0, got {k}")
    return k


def pattern_for_k(k: int | str, n_views: int, view_names: Sequence[str] | None = None) -> MissingPattern:
    """``random_k:K`` for an int k (paper 5.1), :class:`RandomKPerStep` for ``random``, else the pattern spec
    (``view_names`` resolves ``fixed:NAME``)."""
    if k == "random":
        return RandomKPerStep()
    if isinstance(k, str):
        return parse_pattern(k, view_names)
    if not isinstance(k, int) or not 0 <= k <= n_views:
        raise ValueError(f"k must be 'random' or an integer in [0, {n_views}], got {k!r}")
    return RandomK(k)


SB3_ADAM_EPS = 1e-5
"""Adam's eps in SB3's ActorCriticPolicy (set only when no ``optimizer_kwargs`` are given; torch's default is
1e-8). Before 2026-12-16 20:00 the ``fused_adam`` option passed optimizer_kwargs and so trained with 1e-8."""


def unit_name(method: str, k: int | str, seed: int) -> str:
    """Directory name of a policy unit: ``<method>_k<k>_s<seed>`` (k an int or ``random``); a pattern spec k
    gives ``<method>_<spec with : | , as ->_s<seed>``, e.g. ``f2c_mix-none-fixed-lidar_s0``."""
    if isinstance(k, str) and k != "random":
        return f"{method}_{re.sub(r'[^A-Za-z0-9_.]+', '-', k).strip('-')}_s{seed}"
    return f"{method}_k{k}_s{seed}"


# ---------------------------------------------------------------------------------------------- config
@dataclass
class PolicyConfig:
    """Stage-3 settings: the ``policy:`` section of config/bipedal_protocol.yaml (every field documented there)."""

    timesteps: int = 3_000_000
    """PPO timesteps per policy (paper D.1: 3M)."""
    n_envs: int = 4
    """Simulator copies stepped in one process (one rollout = n_envs * ppo.n_steps samples)."""
    vec_env: str = "batched"
    """``batched``: sim_bridges.bipedal.vec_env.MultiViewVecEnv (views, masks and the representation computed
    once for all envs; Box actions); ``dummy``: SB3 DummyVecEnv over per-env wrapper stacks; ``subproc``: SB3
    SubprocVecEnv over the same stacks, one process per env (SUMO: libsumo runs one simulation per process).
    Same observations either way."""
    fused_adam: bool = True
    """torch's fused Adam kernel for the PPO optimiser (the same update, about half the optimiser time; sb3 only)."""
    algo: str = "numpy"
    """PPO implementation: ``numpy`` (f2c_core.numpy_ppo.NumpyPPO: SB3's PPO with the MLP arithmetic in numpy,
    parameters equal to SB3's to ~1e-7 after an update, ~7x cheaper minibatches), ``sb3`` (stable_baselines3.PPO)
    or ``sbx`` (sbx-rl's JAX PPO; not installed by default: ``pip install sbx-rl``). numpy and sb3 checkpoints are
    the same SB3 files, so a unit may resume under either."""
    checkpoint_every: int = 100_000
    """Checkpoint at the first PPO update past every multiple of this many timesteps."""
    max_episode_steps: int | None = None
    """Env step limit (None = 1600)."""
    use_variance: bool = False
    """Belief observation [mean, logvar] instead of the mean."""
    val_fraction: float = 0.2
    """Episode split of the dataset; Vanilla-RL's fill values are the TRAIN split's view means."""
    threads: int = 1
    """torch intra-op threads."""
    normalize_obs: bool = True
    """VecNormalize the policy input."""
    normalize_reward: bool = True
    """VecNormalize reward scaling (gamma = PPO gamma)."""
    policy_kwargs: dict[str, Any] = field(default_factory=dict)
    """SB3 MlpPolicy kwargs."""
    ppo: dict[str, Any] = field(default_factory=lambda: dict(ZOO_PPO))
    """SB3 PPO kwargs (default: RL Zoo BipedalWalker-v3, ZOO_PPO)."""
    progress: bool = True
    """tqdm progress bar."""
    views: str = "config/bipedal.yaml"
    """Scenario YAML."""
    init_from: str = ""
    """Warm start a NEW unit from this SB3 PPO zip (+ ``<stem>_vecnormalize.pkl``) instead of from scratch, e.g. a
    policy trained on the same representation with every view present; empty: from scratch."""

    @classmethod
    def from_protocol(cls, proto: Mapping[str, Any]) -> PolicyConfig:
        """From a loaded protocol config (its ``policy`` section; ``views`` from the top level)."""
        sec = dict(proto.get("policy", {}))
        for k in ("methods", "ks", "seeds", "workers"):
            sec.pop(k, None)
        names = {f.name for f in fields(cls)}
        unknown = set(sec) - names
        if unknown:
            raise ValueError(f"unknown policy config field(s) {sorted(unknown)}; known: {sorted(names)}")
        sec["ppo"] = {**ZOO_PPO, **dict(sec.get("ppo") or {})}
        sec["views"] = repo_path(proto.get("views", cls.views))
        return cls(**sec)

    def run_meta(self, method: str, k: int | str, seed: int, representation: str, pattern: str) -> dict[str, Any]:
        """What a unit's run.json records; a resumed unit must match it (progress/threads excluded)."""
        d = {k_: v for k_, v in asdict(self).items() if k_ not in ("progress", "threads", "checkpoint_every",
                                                                     "timesteps", "vec_env", "fused_adam", "algo")}
        if not d.get("init_from"):
            d.pop("init_from", None)          # units from scratch record no warm start (and older run.json files match)
        return {"method": method, "k": k, "seed": seed, "representation": representation, "pattern": pattern, **d}


# ---------------------------------------------------------------------------------------------- environments
def representation_for(run_dir: Path, method: str, seed: int) -> str:
    """``vanilla`` or the path of the pretrained representation ``RUN/pretrain/<method>_s<seed>/best.pt``."""
    if method == "vanilla":
        return "vanilla"
    if method not in REPRESENTATION_METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    path = run_dir / "pretrain" / f"{method}_s{seed}" / "best.pt"
    if not path.exists():
        raise FileNotFoundError(f"no pretrained representation {path}; run stage 2 first: python -m "
                                f"experiments.bipedal.pretrain --run-dir {run_dir} --methods {method} --seeds {seed}")
    return str(path)


def train_fill(data: Path, seed: int, val_fraction: float) -> dict[str, np.ndarray]:
    """Per-view means of the TRAIN split (f2c_core.dataset.split_episodes with this seed): Vanilla-RL's fill
    values for missing views (paper D.1: "mean values of the train data")."""
    from f2c_core.dataset import Trajectories, split_episodes
    from sim_bridges.bipedal.env import view_means

    if not data.exists():
        raise FileNotFoundError(f"no trajectory data {data}; run stage 1 first (python -m experiments.bipedal.collect)")
    traj = Trajectories.load(data)
    train_eps, _ = split_episodes(traj, val_fraction, seed)
    return view_means(traj, train_eps)


def make_policy_env(views: str, pattern: MissingPattern, seed: int, representation: str,
                    fill: Mapping[str, np.ndarray], use_variance: bool, max_episode_steps: int | None) -> Any:
    """One Monitor-wrapped env: views -> missing views -> representation (sim_bridges.bipedal.env)."""
    from stable_baselines3.common.monitor import Monitor

    from sim_bridges.bipedal.env import make_bipedal_env

    env = make_bipedal_env(views, pattern, seed=seed, representation=representation, fill=fill,
                           use_variance=use_variance, max_episode_steps=max_episode_steps)
    return Monitor(env)


def make_policy_vec_env(cfg: PolicyConfig, pattern: MissingPattern, seeds: Sequence[int], representation: str,
                        fill: Mapping[str, np.ndarray]) -> Any:
    """The training VecEnv, one env per mask seed: ``cfg.vec_env`` = ``batched`` (MultiViewVecEnv), ``dummy``
    (DummyVecEnv over :func:`make_policy_env` stacks) or ``subproc`` (SubprocVecEnv over them); all give the same
    observations (tests/test_vec_env.py)."""
    if cfg.vec_env == "batched":
        from sim_bridges.bipedal.vec_env import make_multiview_vec_env

        return make_multiview_vec_env(cfg.views, pattern, seeds, representation, fill, use_variance=cfg.use_variance,
                                      max_episode_steps=cfg.max_episode_steps)
    makers = [partial(make_policy_env, cfg.views, pattern, s, representation, fill, cfg.use_variance,
                      cfg.max_episode_steps) for s in seeds]
    if cfg.vec_env == "dummy":
        from stable_baselines3.common.vec_env import DummyVecEnv

        return DummyVecEnv(makers)
    if cfg.vec_env == "subproc":
        from stable_baselines3.common.vec_env import SubprocVecEnv

        return SubprocVecEnv(makers, start_method="forkserver")
    raise ValueError(f"vec_env must be 'batched', 'dummy' or 'subproc', got {cfg.vec_env!r}")


def env_seed(seed: int, steps: int) -> int:
    """Reset seed of the training envs of a policy seed (started at ``steps`` timesteps); the same for every method
    and k, so all units of one seed see the same terrain stream."""
    return int(np.random.SeedSequence([seed, steps, 0xB1FED]).generate_state(1)[0] % (2**31 - 1000))


# ---------------------------------------------------------------------------------------------- training
def _rel(path: str | Path, run_dir: Path) -> str:
    """``path`` relative to the run directory when it lies inside (run.json stays valid if RUN moves)."""
    if str(path) == "vanilla":
        return "vanilla"
    try:
        return str(Path(path).resolve().relative_to(run_dir.resolve()))
    except ValueError:
        return str(Path(path).resolve())


def resolve_in_run(path: str, run_dir: str | Path) -> str:
    """Inverse of :func:`_rel`: a run.json path back to a usable one."""
    if path == "vanilla" or Path(path).is_absolute():
        return path
    return str(Path(run_dir) / path)


def _jsonable(obj: Any) -> Any:
    return json.loads(json.dumps(obj, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o)))


def train_policy(run_dir: str | Path, method: str, k: int | str, seed: int, cfg: PolicyConfig,
                 data: str | Path | None = None, log: Callable[[str], None] = print,
                 before_learn: Callable[[Any, Any], None] | None = None) -> dict[str, Any]:
    """Train (or resume, or skip) one policy unit up to ``cfg.timesteps``; returns its final.json content
    (plus ``skipped``). Paper D.1 step 3: PPO on the frozen latent state extracted with the pretrained model of
    the same seed, views missing by ``k`` at every step. ``before_learn(model, venv)`` runs just before
    learning (bench/bench_policy_stage.py attaches its timers there)."""
    import torch

    from sim_bridges.bipedal.env import load_scenario

    run_dir = Path(run_dir)
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    k = parse_k(k)
    name = unit_name(method, k, seed)
    unit_dir = run_dir / "policy" / name
    data = Path(data) if data is not None else run_dir / "data" / "trajectories.npz"
    scen = load_scenario(cfg.views)
    pattern = pattern_for_k(k, len(scen.views), [v.name for v in scen.views])
    final = read_json(unit_dir / "final.json")
    ckpts = list_checkpoints(unit_dir)
    if final is not None and ckpts and ckpts[-1].steps >= cfg.timesteps:
        log(f"[policy] {name}: already done ({ckpts[-1].steps} >= {cfg.timesteps} timesteps), skipping")
        return {**final, "skipped": True}

    representation = representation_for(run_dir, method, seed)
    meta = _jsonable({**cfg.run_meta(method, k, seed, _rel(representation, run_dir), pattern.spec),
                      "data": _rel(data, run_dir), "views": [v.to_dict() for v in scen.views]})
    torch.set_num_threads(cfg.threads)
    fill = train_fill(data, seed, cfg.val_fraction)

    def make_venv(start: int) -> Any:
        venv = make_policy_vec_env(cfg, pattern, [seed * 1000 + i for i in range(cfg.n_envs)], representation, fill)
        venv.seed(env_seed(seed, start))       # applied at learn()'s first reset
        return venv

    policy_kwargs = dict(cfg.policy_kwargs)
    if cfg.fused_adam and cfg.algo in ("sb3", "numpy"):
        # SB3 sets Adam's eps to 1e-5 only when it is given no optimizer_kwargs at all: keep its value here
        policy_kwargs["optimizer_kwargs"] = {"eps": SB3_ADAM_EPS, "fused": True,
                                             **dict(policy_kwargs.get("optimizer_kwargs") or {})}
    unit = Unit(unit_dir=unit_dir, meta=meta, make_venv=make_venv, timesteps=cfg.timesteps, seed=seed, ppo=cfg.ppo,
                algo=cfg.algo, policy_kwargs=policy_kwargs, normalize_obs=cfg.normalize_obs,
                normalize_reward=cfg.normalize_reward, checkpoint_every=cfg.checkpoint_every, progress=cfg.progress,
                name=name, log_prefix=f"[policy] {name}:",
                init_from=Path(repo_path(cfg.init_from)) if cfg.init_from else None)
    log(f"[policy] {name}: representation {representation}, missing views {pattern.spec}")
    res = train_unit(unit, log=log, before_learn=before_learn)
    ck: Checkpoint = res["checkpoint"]
    prev = read_json(unit_dir / "progress.json") or {"wall_s_total": 0.0}
    ep_returns = res["ep_returns"]
    result = {"unit": name, "method": method, "k": k, "seed": seed, "timesteps": ck.steps,
              "checkpoint": str(ck.zip_path), "vecnormalize": str(ck.vecnormalize_path),
              "representation": representation, "pattern": pattern.spec, "trained_this_run": res["trained_this_run"],
              "wall_s": res["wall_s"], "wall_s_total": round(prev["wall_s_total"] + res["wall_s"], 3),
              "steps_per_s": res["steps_per_s"],
              "train_return_last100": float(np.mean(ep_returns)) if ep_returns else None}
    write_json(unit_dir / "progress.json", {"wall_s_total": result["wall_s_total"]})
    write_json(unit_dir / "final.json", result)
    return {**result, "skipped": res["skipped"]}


def latest_policy(unit_dir: str | Path) -> Checkpoint:
    """The final checkpoint of a finished policy unit (error if the unit is not done)."""
    unit_dir = Path(unit_dir)
    if not (unit_dir / "final.json").exists():
        raise FileNotFoundError(f"policy unit {unit_dir} is not finished (no final.json); run stage 3 for it")
    ckpts = list_checkpoints(unit_dir)
    if not ckpts:
        raise FileNotFoundError(f"no checkpoints in {unit_dir}")
    return ckpts[-1]


# ---------------------------------------------------------------------------------------------- CLI
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m experiments.bipedal.policy",
        description="Pipeline stage 3 (paper 5.1, D.1 step 3): PPO on a frozen pretrained representation (or "
                    "Vanilla-RL on mean-imputed raw views) with k views missing at every step. Writes "
                    "RUN/policy/<method>_k<k>_s<seed>/ (checkpoints, TensorBoard, final.json); rerunning the same "
                    "command resumes from the latest checkpoint or skips a finished unit.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--run-dir", type=Path, required=True, help="run directory (RUN/data, RUN/pretrain are read)")
    p.add_argument("--method", choices=METHODS, required=True, help="representation (vanilla = raw views)")
    p.add_argument("--k", type=parse_k, nargs="+", required=True,
                   help="missing views per step: integers (one policy each, random_k:K), 'random' (k uniform in "
                        "0..V-1 drawn at every step) and/or missing-view pattern specs (f2c_core.missing), e.g. "
                        "'mix:none|fixed:lidar|random_k:1|random_k:2' (one of them per episode: the demo policy)")
    p.add_argument("--seed", type=int, nargs="+", default=[0], help="policy seed(s); seed s uses <method>_s<s>")
    p.add_argument("--config", type=Path, default=DEFAULT_PROTOCOL_CONFIG, help="protocol YAML")
    p.add_argument("--protocol", default=None, help="protocol block of the YAML to apply (full, reduced, smoke)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a policy field, e.g. --set ppo.n_steps=256 --set n_envs=2")
    p.add_argument("--timesteps", type=int, default=None, help="shortcut for --set timesteps=N")
    p.add_argument("--data", type=Path, default=None, help="trajectories npz (default RUN/data/trajectories.npz)")
    p.add_argument("--no-progress", action="store_true", help="no tqdm progress bar")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    sets = [f"policy.{s}" for s in args.set]
    if args.timesteps is not None:
        sets.append(f"policy.timesteps={args.timesteps}")
    try:
        proto = load_protocol(args.config, args.protocol, [parse_set(s) for s in sets])
        cfg = PolicyConfig.from_protocol(proto)
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None
    cfg.progress = not args.no_progress
    if cfg.timesteps < 1 or cfg.n_envs < 1 or cfg.checkpoint_every < 1:
        raise SystemExit("error: timesteps, n_envs and checkpoint_every must be >= 1")
    for k in args.k:
        for seed in args.seed:
            try:
                train_policy(args.run_dir, args.method, k, seed, cfg, args.data)
            except (FileNotFoundError, ValueError, UserError) as e:
                raise SystemExit(f"error: {one_line(e)}") from None
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
