"""Speed of the policy stage (paper D.1 step 3, experiments/bipedal/policy.py) against its raw simulator.

In one run: the raw BipedalWalker-v3 step rate (random actions, one env stepped in a loop, measured before
and after the policy runs; their mean is the reference), then for each (path, method, k) one short PPO run
of ``--timesteps`` through ``experiments.bipedal.policy.train_policy`` with a profile breakdown of where each
env step's time goes:

    simulator        BipedalWalker's own step (the innermost env's ``step``)
    views+repr       the rest of the vectorised env's step: wrappers / view split, masks, belief or imputation
    policy forward   SB3's policy call during rollouts
    PPO update       ``PPO.train`` (epochs x minibatches)
    logging          SB3's log dumps (TensorBoard)
    other            the rest: VecNormalize, rollout buffer, GAE, callbacks, checkpoints

Paths: see :data:`PATHS` (``default``, ``before``, ``mb256``). Prints a table (steps/s, ratio to the raw
simulator, microseconds per env step per part) and
draws bench/out/policy_stage.png.

    python bench/bench_policy_stage.py --timesteps 65536 --methods f2c vanilla --k 2
    python bench/bench_policy_stage.py --update-only      # one minibatch update: SB3 torch vs NumpyPPO
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # before numpy / torch load their BLAS

import argparse  # noqa: E402
import contextlib  # noqa: E402
import shutil  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable, Iterator  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from experiments.bipedal.collect import ZOO_PPO  # noqa: E402
from experiments.bipedal.policy import PolicyConfig, train_policy  # noqa: E402

PATHS: dict[str, dict[str, Any]] = {
    "default": {},
    "sb3": {"algo": "sb3"},
    "before": {"vec_env": "dummy", "n_envs": 4, "fused_adam": False, "algo": "sb3", "ppo": dict(ZOO_PPO)},
    "mb256": {"n_envs": 16, "algo": "sb3", "ppo": {**ZOO_PPO, "n_steps": 512, "batch_size": 256}},
    "sbx": {"algo": "sbx"},
}
"""Overrides of PolicyConfig per path: ``default`` = the stage's defaults (MultiViewVecEnv, RL Zoo PPO run by
NumpyPPO); ``sb3`` = the same with SB3's own torch PPO (fused Adam); ``before`` = the path before
MultiViewVecEnv (DummyVecEnv of per-env wrapper stacks, SB3 PPO, foreach Adam); ``mb256`` = SB3 PPO with
minibatches of 256 over 16 envs x 512 steps (same rollout size; faster, but learns slower); ``sbx`` = sbx-rl's
JAX PPO (needs ``pip install sbx-rl``, not part of the project's environment)."""
PARTS = ("simulator", "views+repr", "policy forward", "PPO update", "logging", "other")
TARGET_RATIO = 0.5


def raw_rate(steps: int, seed: int = 0) -> float:
    """Steps per second of one BipedalWalker-v3 with random actions (reset on episode end)."""
    import gymnasium as gym

    env = gym.make("BipedalWalker-v3")
    env.reset(seed=seed)
    env.action_space.seed(seed)
    t = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t)


def _timed(owner: Any, name: str, acc: dict[str, float], key: str) -> Callable[[], None]:
    """Replace ``owner.name`` (a method of an instance or a class) by a wrapper adding its wall time to
    ``acc[key]``; returns the function that puts the original back."""
    fn: Callable[..., Any] = getattr(owner, name)
    had_own = name in vars(owner)

    def wrapper(*a: Any, **kw: Any) -> Any:
        t = time.perf_counter()
        try:
            return fn(*a, **kw)
        finally:
            acc[key] += time.perf_counter() - t

    setattr(owner, name, wrapper)
    return (lambda: setattr(owner, name, fn)) if had_own or isinstance(owner, type) else (
        lambda: delattr(owner, name))


@contextlib.contextmanager
def instrument(acc: dict[str, float]) -> Iterator[Callable[[Any, Any], None]]:
    """Timers on the policy forward, the PPO update and the log dumps (patched on their classes, so nothing of
    them is saved with a checkpoint) for the duration; yields the ``before_learn`` hook of train_policy, which
    puts timers on the simulators and the vectorised env."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.policies import ActorCriticPolicy

    undo = [_timed(ActorCriticPolicy, "forward", acc, "policy forward"), _timed(PPO, "train", acc, "PPO update"),
            _timed(PPO, "dump_logs", acc, "logging")]
    from f2c_core.numpy_ppo import NumpyPPO

    undo += [_timed(NumpyPPO, "sample_actions", acc, "policy forward"), _timed(NumpyPPO, "train", acc, "PPO update")]
    with contextlib.suppress(ImportError):          # sbx-rl: the same PPO in JAX (PolicyConfig.algo = "sbx")
        from sbx import PPO as SbxPPO
        from sbx.ppo.policies import PPOPolicy

        undo += [_timed(PPOPolicy, "predict_all", acc, "policy forward"), _timed(SbxPPO, "train", acc, "PPO update")]

    def hook(model: Any, venv: Any) -> None:
        inner = venv.venv                                   # VecNormalize -> the vectorised env
        for env in inner.envs:
            _timed(env.unwrapped, "step", acc, "simulator")
        _timed(inner, "step_wait", acc, "vec_env")
        _timed(inner, "reset", acc, "vec_env")

    try:
        yield hook
    finally:
        for u in undo:
            u()


def make_run_dir(tmp: Path, checkpoint: Path, methods: list[str]) -> Path:
    """A run directory with RUN/pretrain/<method>_s0/best.pt = ``checkpoint`` and RUN/data/trajectories.npz
    recorded from the shipped expert (a few episodes: only Vanilla-RL's fill values come from it)."""
    from experiments.bipedal import collect

    run = tmp / "run"
    for m in methods:
        if m != "vanilla":
            (run / "pretrain" / f"{m}_s0").mkdir(parents=True, exist_ok=True)
            shutil.copy(checkpoint, run / "pretrain" / f"{m}_s0" / "best.pt")
    (run / "ppo").mkdir(parents=True)
    expert = ROOT / "models" / "bipedal_expert_ppo"
    shutil.copy(f"{expert}.zip", run / "ppo" / "ppo_1_steps.zip")
    shutil.copy(f"{expert}_vecnormalize.pkl", run / "ppo" / "ppo_1_steps_vecnormalize.pkl")
    collect.main(["--run-dir", str(run), "--stage", "record", "--timesteps", "1", "--record-checkpoints", "1",
                  "--episodes-per-checkpoint", "2", "--max-episode-steps", "400", "--no-progress"])
    return run


def run_one(run: Path, path: str, method: str, k: int, timesteps: int) -> dict[str, Any]:
    over = PATHS[path]
    cfg = PolicyConfig(timesteps=timesteps, checkpoint_every=10 * timesteps, progress=False,
                       views=str(ROOT / "config" / "bipedal.yaml"))
    for key, value in over.items():
        setattr(cfg, key, value)
    acc = dict.fromkeys(("simulator", "vec_env", "policy forward", "PPO update", "logging"), 0.0)
    unit_dir = run / "policy" / f"{method}_k{k}_s0"
    shutil.rmtree(unit_dir, ignore_errors=True)
    with instrument(acc) as hook:
        res = train_policy(run, method, k, 0, cfg, log=lambda _m: None, before_learn=hook)
    shutil.rmtree(unit_dir, ignore_errors=True)
    wall, n = res["wall_s"], res["trained_this_run"]
    parts = {"simulator": acc["simulator"], "views+repr": acc["vec_env"] - acc["simulator"],
             "policy forward": acc["policy forward"], "PPO update": acc["PPO update"], "logging": acc["logging"]}
    parts["other"] = wall - sum(parts.values())
    return {"path": path, "method": method, "k": k, "steps": n, "wall_s": wall, "rate": n / wall,
            "us_per_step": {p: 1e6 * v / n for p, v in parts.items()}}


def update_cost(n_steps: int = 512, repeats: int = 3) -> dict[str, float]:
    """Milliseconds per PPO minibatch update (RL Zoo settings: minibatch 64, 10 epochs) of SB3's torch ``train``
    and NumpyPPO's ``train`` on the SAME rollout buffer (4 BipedalWalker envs x ``n_steps``), median of
    ``repeats``, plus the largest parameter difference between the two after one ``train``."""
    import torch as th
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    from f2c_core.numpy_ppo import NumpyPPO

    models = {}
    for cls in (PPO, NumpyPPO):
        venv = VecNormalize(make_vec_env("BipedalWalker-v3", n_envs=4, seed=0), gamma=0.999)
        m = cls("MlpPolicy", venv, seed=0, device="cpu", **{**ZOO_PPO, "n_steps": n_steps})
        m._setup_learn(10**7, None)
        models[cls.__name__] = m
    a, b = models["PPO"], models["NumpyPPO"]
    _, cb = a._setup_learn(10**7, None)
    a.collect_rollouts(a.env, cb, a.rollout_buffer, a.n_steps)
    keys = ("observations", "actions", "rewards", "episode_starts", "values", "log_probs", "advantages", "returns")
    saved = {k: getattr(a.rollout_buffer, k).copy() for k in keys}
    for k in keys:
        getattr(b.rollout_buffer, k)[...] = saved[k]
    b.rollout_buffer.full, b.rollout_buffer.pos = True, a.rollout_buffer.pos
    n_mb = ZOO_PPO["n_epochs"] * (4 * n_steps // ZOO_PPO["batch_size"])
    out: dict[str, float] = {}
    start = {name: th.nn.utils.parameters_to_vector(m.policy.parameters()).detach().clone() for name, m in
             models.items()}
    for name, m in models.items():
        times = []
        for r in range(repeats):
            if name == "PPO":                      # SB3's get() flattens its buffer: put the rollout back
                for k in keys:
                    setattr(m.rollout_buffer, k, saved[k].copy())
                m.rollout_buffer.generator_ready = False
            th.nn.utils.vector_to_parameters(start[name].clone(), m.policy.parameters())
            np.random.seed(r)
            t = time.perf_counter()
            m.train()
            times.append(1e3 * (time.perf_counter() - t) / n_mb)
        out[name] = float(np.median(times))
    pa = th.nn.utils.parameters_to_vector(a.policy.parameters()).detach().numpy()
    pb = th.nn.utils.parameters_to_vector(b.policy.parameters()).detach().numpy()
    out["max_param_diff"] = float(np.abs(pa - pb).max())
    return out


def print_table(rows: list[dict[str, Any]], raw: float) -> None:
    head = f"{'path':<7} {'method':<8} {'k':>2} {'steps/s':>8} {'ratio':>6} " + " ".join(f"{p:>14}" for p in PARTS)
    print(f"\nraw BipedalWalker-v3: {raw:,.0f} steps/s ({1e6 / raw:.0f} us/step); target ratio >= {TARGET_RATIO}")
    print("per-part columns: microseconds per env step")
    print(head)
    print("-" * len(head))
    for r in rows:
        us = " ".join(f"{r['us_per_step'][p]:>14.1f}" for p in PARTS)
        print(f"{r['path']:<7} {r['method']:<8} {r['k']:>2} {r['rate']:>8,.0f} {r['rate'] / raw:>6.2f} {us}")


def plot(rows: list[dict[str, Any]], raw: float, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [f"{r['path']}\n{r['method']} k={r['k']}" for r in rows]
    fig, ax = plt.subplots(figsize=(1.8 + 1.6 * len(rows), 4.5))
    bottom = np.zeros(len(rows))
    for p in PARTS:
        v = np.array([r["us_per_step"][p] for r in rows])
        ax.bar(labels, v, bottom=bottom, label=p)
        bottom += v
    ax.axhline(1e6 / raw, color="k", ls="--", lw=1, label="raw simulator step")
    ax.axhline(1e6 / raw / TARGET_RATIO, color="r", ls=":", lw=1, label=f"budget at ratio {TARGET_RATIO}")
    ax.set_ylabel("microseconds per env step")
    ax.set_title("Policy stage: where an env step's time goes")
    ax.legend(fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--timesteps", type=int, default=65536, help="PPO timesteps per run (default 65536)")
    p.add_argument("--methods", nargs="+", default=["f2c", "vanilla"], help="methods (default f2c vanilla)")
    p.add_argument("--k", type=int, nargs="+", default=[2], help="missing views per step (default 2)")
    p.add_argument("--paths", nargs="+", default=list(PATHS), choices=list(PATHS),
                   help="default: " + " ".join(PATHS))
    p.add_argument("--checkpoint", type=Path, default=ROOT / "models" / "bipedal_f2c.pt",
                   help="MV-SSM used as every representation method's checkpoint (default: the shipped F2C)")
    p.add_argument("--raw-steps", type=int, default=20000, help="steps of each raw simulator measurement")
    p.add_argument("--plot", type=Path, default=ROOT / "bench" / "out" / "policy_stage.png")
    p.add_argument("--update-only", action="store_true",
                   help="only time one PPO minibatch update, SB3's torch train against NumpyPPO's, same buffer")
    args = p.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    if args.update_only:
        u = update_cost()
        print(f"PPO minibatch update (64 samples, 1 thread), median of 3 passes of 10 epochs: SB3 torch "
              f"{u['PPO']:.3f} ms, NumpyPPO {u['NumpyPPO']:.3f} ms, ratio {u['PPO'] / u['NumpyPPO']:.1f}x; "
              f"largest parameter difference after one train: {u['max_param_diff']:.1e}")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        run = make_run_dir(Path(tmp), args.checkpoint, args.methods)
        raws = [raw_rate(args.raw_steps)]
        rows = []
        for path in args.paths:
            for method in args.methods:
                for k in args.k:
                    rows.append(run_one(run, path, method, k, args.timesteps))
                    print(f"  {path} {method} k={k}: {rows[-1]['rate']:,.0f} steps/s", flush=True)
        raws.append(raw_rate(args.raw_steps))
    raw = float(np.mean(raws))
    print(f"raw simulator before / after the runs: {raws[0]:,.0f} / {raws[1]:,.0f} steps/s")
    print_table(rows, raw)
    plot(rows, raw, args.plot)
    print(f"\nplot: {args.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
