"""Stage 4 of the BipedalWalker pipeline: the paper's two result tables for this scenario.

    python -m experiments.bipedal.evaluate --run-dir runs/bipedal [--protocol reduced]

(a) Returns under missing views (paper section 5.1, Fig. 3; E.1.4 Fig. 13 for the +Dropout variants). Every
    finished policy unit ``RUN/policy/<method>_k<k>_s<seed>/`` is run for ``episodes`` seeded episodes at every
    k = 0..4 with the pattern ``random_k:k`` (k views dropped uniformly at random at EVERY step, 5.1). Episode i
    at k uses the reset seed ``eval_seed(seed, k, i)`` for every policy, so all methods meet the same terrains
    and the same masks. Per policy the mean over its episodes; per (method, training k) the mean +- std over the
    policy seeds (population std, ddof 0; the paper averages over seeds 0..4). Fig. 3 trains one policy per k and
    evaluates it at that k; a policy trained with ``--k random`` is evaluated at every k with the same policy.
    Outputs ``RUN/results/returns.{md,csv,json,png}``.

(b) Missing-view reconstruction (E.2.3, Table 3 style): for F2C, SLAC(+Dropout) and MVTCAE, every non-empty
    proper subset of views is missing for whole held-out episodes; the belief of the available views (Eq. 11,
    filtered from the first step) is decoded into the missing views, error = MSE in standardised units (real
    views) or Brier score (contacts), averaged per subset size (f2c_core.evaluate.fixed_subset_table /
    summarize_by_k), then mean +- std over the pretraining seeds. Held-out data: ``RUN/data/held_out.npz``, new
    episodes recorded from the stage-1 expert checkpoints with another seed (the paper records "a new dataset";
    Table 3 itself is from SUMO, with 4 views), or each seed's validation split (``data: val``; note that the
    validation split also chose the best checkpoint). Outputs ``RUN/results/reconstruction.{md,csv,json,png}``.

(c) Representation quality without RL (project issue 10; f2c_core.representation), on the same held-out data as
    (b), for every pretrained method (CMC included): the number of active latent dimensions (all views present:
    std over time of the belief mean / posterior std > 0.5 per dimension; MV-SSMs only), a linear probe from the
    belief mean to the standardised flat observation (fitted on the all-views beliefs of half the episodes,
    scored on the others with k = 0..4 views dropped at random at every step: R^2 and MSE) and, for MV-SSMs, the
    reconstruction error of the missing views under the same random k (f2c_core.evaluate.random_k_table, 5.1).
    Per method and seed, and mean ± std over seeds. Outputs ``RUN/results/representation.{md,json,png}``.

Per-unit results are cached under ``RUN/eval/`` with the request they answer, so a rerun only evaluates what is
new (a retrained policy, another k, more episodes).
"""
from __future__ import annotations

import argparse
import csv
import sys
import time
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from experiments.bipedal.protocol_config import DEFAULT_PROTOCOL_CONFIG, load_protocol, parse_set, repo_path
from experiments.rl_training import read_json, write_json

if TYPE_CHECKING:
    from f2c_core.dataset import Trajectories

DISPLAY = {"f2c": "F2C", "slac": "SLAC", "slac_dropout": "SLAC+Dropout", "mvtcae": "MVTCAE", "cmc": "CMC",
           "cmc_dropout": "CMC+Dropout", "vanilla": "Vanilla-RL"}
"""Method names as the paper writes them."""
METHOD_ORDER = ("f2c", "slac", "slac_dropout", "mvtcae", "cmc", "cmc_dropout", "vanilla")
RECON_METHODS = ("f2c", "slac", "slac_dropout", "slac_dropout_02", "slac_dropout_06", "mvtcae")
"""MV-SSMs (they have decoders); CMC has none."""
REPR_METHODS = RECON_METHODS + ("cmc", "cmc_dropout")
"""Methods the representation-quality measures apply to (CMC: the probe only)."""


# ---------------------------------------------------------------------------------------------- config
@dataclass
class EvalConfig:
    """Stage-4 settings: the ``evaluate:`` section of config/bipedal_protocol.yaml (fields documented there)."""

    ks: list[int] = field(default_factory=lambda: [0, 1, 2, 3, 4])
    patterns: list[str] = field(default_factory=list)
    """Missing-view patterns evaluated beside ``ks`` (f2c_core.missing syntax), e.g. ``fixed:junction_6``: that view
    missing for whole episodes (the paper's "last view missing", E.2.2); one returns column each."""
    episodes: int = 10
    seed: int = 100_000
    deterministic: bool = True
    max_episode_steps: int | None = None
    recon_methods: list[str] = field(default_factory=lambda: list(RECON_METHODS))
    recon_data: str = "held_out"
    held_out_episodes_per_checkpoint: int = 4
    held_out_seed: int = 1000
    recon_max_steps: int = 0
    recon_seeds: list[int] | None = None
    """Pretraining seeds to evaluate (None: every finished RUN/pretrain/<method>_s<seed>)."""
    repr_methods: list[str] = field(default_factory=lambda: ["f2c", "slac", "slac_dropout", "mvtcae", "cmc"])
    """Methods of the representation-quality table (``evaluate.representation.methods``; default: the protocol's
    pretraining methods). Data and step limit: those of the reconstruction."""
    repr_active_threshold: float = 0.5
    """A latent dimension is active when std over time of its belief mean / its posterior std exceeds this."""
    repr_seed: int = 0
    """Seed of the random missing views and of the probe's fit/score split of the episodes."""
    views: str = "config/bipedal.yaml"
    progress: bool = True

    @classmethod
    def from_protocol(cls, proto: Mapping[str, Any]) -> EvalConfig:
        e = dict(proto.get("evaluate", {}))
        r = dict(e.pop("reconstruction", {}) or {})
        q = dict(e.pop("representation", {}) or {})
        known = {"ks", "patterns", "episodes", "seed", "deterministic", "max_episode_steps"}
        unknown = set(e) - known
        r_known = {"methods", "data", "held_out_episodes_per_checkpoint", "held_out_seed", "max_steps_per_episode"}
        unknown |= {f"reconstruction.{k}" for k in set(r) - r_known}
        unknown |= {f"representation.{k}" for k in set(q) - {"methods", "active_threshold", "seed"}}
        if unknown:
            raise ValueError(f"unknown evaluate config field(s) {sorted(unknown)}")
        cfg = cls(**{k: v for k, v in e.items()})
        cfg.ks = [int(k) for k in cfg.ks]
        cfg.patterns = [str(x) for x in (cfg.patterns or [])]
        cfg.recon_methods = list(r.get("methods", cfg.recon_methods))
        cfg.recon_data = str(r.get("data", cfg.recon_data))
        cfg.held_out_episodes_per_checkpoint = int(r.get("held_out_episodes_per_checkpoint",
                                                         cfg.held_out_episodes_per_checkpoint))
        cfg.held_out_seed = int(r.get("held_out_seed", cfg.held_out_seed))
        cfg.recon_max_steps = int(r.get("max_steps_per_episode", cfg.recon_max_steps))
        seeds = proto.get("pretrain", {}).get("seeds")
        cfg.recon_seeds = [int(s) for s in seeds] if seeds is not None else None
        cfg.repr_methods = list(q.get("methods", proto.get("pretrain", {}).get("methods", cfg.repr_methods)))
        cfg.repr_active_threshold = float(q.get("active_threshold", cfg.repr_active_threshold))
        cfg.repr_seed = int(q.get("seed", cfg.repr_seed))
        cfg.views = repo_path(proto.get("views", cfg.views))
        bad = set(cfg.recon_methods) - set(RECON_METHODS)
        if bad:
            raise ValueError(f"reconstruction needs MV-SSMs with decoders ({', '.join(RECON_METHODS)}); "
                             f"got {sorted(bad)}")
        bad = set(cfg.repr_methods) - set(REPR_METHODS)
        if bad:
            raise ValueError(f"representation quality applies to {', '.join(REPR_METHODS)}; got {sorted(bad)}")
        return cfg


_read_json = read_json


def _write_json(path: Path, obj: Any) -> None:
    """:func:`experiments.rl_training.write_json` (atomic), creating the parent directory first."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json(path, obj)


def eval_seed(seed: int, k: int, episode: int) -> int:
    """Reset seed of evaluation episode ``episode`` at ``k`` missing views (simulator AND mask stream)."""
    return int(np.random.SeedSequence([seed, k, episode, 0xE7A1]).generate_state(1)[0] % (2**31))


def pattern_seed(seed: int, pattern: str, episode: int) -> int:
    """Reset seed of evaluation episode ``episode`` under a named missing-view pattern (``EvalConfig.patterns``):
    :func:`eval_seed` with the pattern's CRC-32 in place of k, the same for every policy."""
    return eval_seed(seed, zlib.crc32(pattern.encode()), episode)


def _fmt(mean: float, std: float, digits: int = 1) -> str:
    return f"{mean:.{digits}f} ± {std:.{digits}f}"


# ---------------------------------------------------------------------------------------------- (a) returns
def discover_units(run_dir: Path) -> list[str]:
    """Names of the finished policy units (final.json present) under RUN/policy."""
    root = run_dir / "policy"
    return sorted(p.name for p in root.iterdir() if (p / "final.json").exists()) if root.is_dir() else []


def evaluate_unit(run_dir: Path, unit: str, cfg: EvalConfig, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Returns of one policy at every k of ``cfg.ks`` (cached in RUN/eval/returns/<unit>.json)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from experiments.bipedal.policy import latest_policy, resolve_in_run, train_fill
    from sim_bridges.bipedal.env import make_bipedal_env

    torch.set_num_threads(1)
    unit_dir = run_dir / "policy" / unit
    meta = _read_json(unit_dir / "run.json")
    if meta is None:
        raise FileNotFoundError(f"{unit_dir / 'run.json'} missing: not a policy unit")
    ckpt = latest_policy(unit_dir)
    request = {"checkpoint_steps": ckpt.steps, "episodes": cfg.episodes, "seed": cfg.seed,
               "deterministic": cfg.deterministic, "max_episode_steps": cfg.max_episode_steps,
               "measures": ["return", "clamp"]}
    cache_path = run_dir / "eval" / "returns" / f"{unit}.json"
    cache = _read_json(cache_path)
    if cache is None or cache.get("request") != request:
        cache = {"unit": unit, "method": meta["method"], "train_k": meta["k"], "seed": meta["seed"],
                 "request": request, "by_k": {}}
    cache.setdefault("by_pattern", {})
    todo = [k for k in cfg.ks if str(k) not in cache["by_k"]]
    todo_patterns = [x for x in cfg.patterns if x not in cache["by_pattern"]]
    if not todo and not todo_patterns:
        log(f"[evaluate] {unit}: cached ({cache_path.name}), skipping")
        return cache
    representation = resolve_in_run(meta["representation"], run_dir)
    fill = train_fill(Path(resolve_in_run(meta["data"], run_dir)), int(meta["seed"]), float(meta["val_fraction"]))
    model = PPO.load(str(ckpt.zip_path), device="cpu")
    t0 = time.perf_counter()
    n_steps = 0
    conditions = ([(cache["by_k"], str(k), f"random_k:{k}", lambda ep, k=k: eval_seed(cfg.seed, k, ep)) for k in todo]
                  + [(cache["by_pattern"], x, x, lambda ep, x=x: pattern_seed(cfg.seed, x, ep)) for x in todo_patterns])
    for store, key, pattern, episode_seed in conditions:
        env = make_bipedal_env(cfg.views, pattern, seed=cfg.seed, representation=representation, fill=fill,
                               use_variance=bool(meta.get("use_variance", False)),
                               max_episode_steps=cfg.max_episode_steps)
        vn = VecNormalize.load(str(ckpt.vecnormalize_path), DummyVecEnv([lambda env=env: env]))
        vn.training, vn.norm_reward = False, False
        belief = _belief_wrapper(env)
        returns, lengths, clamp_steps = [], [], []
        for ep in range(cfg.episodes):
            obs, _ = env.reset(seed=episode_seed(ep))
            ret, n, done = 0.0, 0, False
            while not done:
                action, _ = model.predict(vn.normalize_obs(np.asarray(obs)[None]), deterministic=cfg.deterministic)
                obs, reward, terminated, truncated, _ = env.step(action[0])
                ret += float(reward)
                n += 1
                done = bool(terminated or truncated)
            returns.append(ret)
            lengths.append(n)
            if belief is not None:
                clamp_steps.append(int(belief.episode_clamp_hits))
            n_steps += n
        env.close()
        store[key] = {"returns": returns, "lengths": lengths, "mean": float(np.mean(returns)),
                      "std": float(np.std(returns)), "clamp_steps": clamp_steps if belief is not None else None}
        _write_json(cache_path, cache)
    wall = time.perf_counter() - t0
    log(f"[evaluate] {unit}: k={todo}{f', patterns {todo_patterns}' if todo_patterns else ''}, {cfg.episodes} "
        f"episodes each, {n_steps} steps in {wall:.1f} s; mean returns "
        + ", ".join([f"k={k}: {cache['by_k'][str(k)]['mean']:.1f}" for k in cfg.ks]
                    + [f"{x}: {cache['by_pattern'][x]['mean']:.1f}" for x in cfg.patterns]))
    return cache


def _belief_wrapper(env: Any) -> Any:
    """The env's BeliefObservation wrapper (an MV-SSM representation), or None (raw views, CMC)."""
    from sim_bridges.bipedal.env import BeliefObservation

    e = env
    while e is not None:
        if isinstance(e, BeliefObservation):
            return e
        e = getattr(e, "env", None)
    return None


def clamp_fraction(by_k: Sequence[Mapping[str, Any]]) -> float | None:
    """Fraction of all evaluation episodes (over the given per-policy results at one k) in which the belief mean
    reached the +-MEAN_LIMIT clamp at least once: how often the belief diverged (None: no belief to clamp)."""
    steps = [c for r in by_k for c in (r.get("clamp_steps") or [])]
    if not any(r.get("clamp_steps") is not None for r in by_k):
        return None
    return float(np.mean([c > 0 for c in steps])) if steps else None


def _per_k(train_k: Any) -> bool:
    """True for a policy trained at one fixed k (the paper's protocol), False for one trained for every k
    (``random`` k per step, or a pattern spec such as ``mix:none|random_k:1|random_k:2``)."""
    return str(train_k).isdigit()


def _policy_groups(results: Sequence[Mapping[str, Any]]) -> list[tuple[str, str, list[Mapping[str, Any]]]]:
    """The evaluated policies grouped by (method, training k), in METHOD_ORDER, each group sorted by seed."""
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in results:
        groups.setdefault((r["method"], str(r["train_k"])), []).append(r)
    order = {m: i for i, m in enumerate(METHOD_ORDER)}
    return [(method, train_k, sorted(rs, key=lambda r: r["seed"]))
            for (method, train_k), rs in sorted(groups.items(), key=lambda x: (order.get(x[0][0], 99), x[0][1]))]


def _seed_row(method: str, train_k: str, got: Sequence[Mapping[str, Any]], per_seed: list[float]) -> dict[str, Any]:
    return {"method": method, "name": DISPLAY.get(method, method), "train_k": train_k,
            "mean_return": float(np.mean(per_seed)), "std_return": float(np.std(per_seed)), "n_seeds": len(per_seed),
            "seeds": [r["seed"] for r in got], "per_seed": per_seed}


def aggregate_returns(results: Sequence[Mapping[str, Any]], ks: Sequence[int]) -> list[dict[str, Any]]:
    """Per (method, training k, evaluation k): mean +- std over seeds of the per-policy mean returns."""
    rows = []
    for method, train_k, rs in _policy_groups(results):
        for k in ks:
            got = [r for r in rs if str(k) in r["by_k"]]
            if got:
                rows.append({**_seed_row(method, train_k, got, [r["by_k"][str(k)]["mean"] for r in got]),
                             "eval_k": int(k), "clamped_fraction": clamp_fraction([r["by_k"][str(k)] for r in got])})
    return rows


def aggregate_pattern_returns(results: Sequence[Mapping[str, Any]]) -> tuple[list[str], list[dict[str, Any]]]:
    """The named patterns evaluated (``by_pattern``, in first-seen order) and, per (method, training k, pattern),
    mean +- std over seeds of the per-policy mean returns."""
    patterns: list[str] = []
    for r in results:
        patterns += [x for x in r.get("by_pattern", {}) if x not in patterns]
    rows = []
    for method, train_k, rs in _policy_groups(results):
        for x in patterns:
            got = [r for r in rs if x in r.get("by_pattern", {})]
            if got:
                rows.append({**_seed_row(method, train_k, got, [r["by_pattern"][x]["mean"] for r in got]),
                             "pattern": x})
    return patterns, rows


def _table_markdown(rows: Sequence[Mapping[str, Any]], column: str, columns: Sequence[Any],
                    headers: Sequence[str]) -> str:
    """One row per (method, training k), one column per value of ``row[column]`` in ``columns``: mean ± std over
    seeds ('-' where a policy was not evaluated)."""
    lines = ["| method | trained with k | seeds | " + " | ".join(headers) + " |", "|" + "---|" * (3 + len(columns))]
    keyed: dict[tuple[str, str], dict[Any, Mapping[str, Any]]] = {}
    for r in rows:
        keyed.setdefault((r["method"], r["train_k"]), {})[r[column]] = r
    for (method, train_k), by in keyed.items():
        n = max(r["n_seeds"] for r in by.values())
        cells = [_fmt(by[c]["mean_return"], by[c]["std_return"]) if c in by else "-" for c in columns]
        lines.append(f"| {DISPLAY.get(method, method)} | {train_k} | {n} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def pattern_markdown(rows: Sequence[Mapping[str, Any]], patterns: Sequence[str]) -> str:
    """One row per (method, training k), one column per named pattern: mean ± std over seeds."""
    return _table_markdown(rows, "pattern", patterns, [f"`{x}`" for x in patterns])


def returns_markdown(rows: Sequence[Mapping[str, Any]], ks: Sequence[int]) -> str:
    """One row per (method, training k), one column per evaluation k: mean ± std over seeds."""
    return _table_markdown(rows, "eval_k", list(ks), [f"k={k}" for k in ks])


def f2c_vs_best_baseline(rows: Sequence[Mapping[str, Any]], ks: Sequence[int], n_boot: int = 10_000,
                         seed: int = 0) -> list[dict[str, Any]]:
    """Per evaluation k: F2C's mean return minus the best baseline's (the other method with the highest mean at
    that k), with a bootstrap 95 % interval of that difference (seeds resampled with replacement within each
    method, ``n_boot`` times, percentile interval; seeded). Policies trained at that k are compared (the paper's
    protocol); when there are none, those trained with ``random`` k. Ks without F2C or a baseline are left out."""
    rng = np.random.default_rng(seed)
    out = []
    for k in ks:
        at_k = [r for r in rows if r["eval_k"] == int(k)]
        pool = ([r for r in at_k if str(r["train_k"]) == str(k)]
                or [r for r in at_k if not _per_k(r["train_k"])])    # policies for every k (random, a mix)
        f2c = [r for r in pool if r["method"] == "f2c"]
        others = [r for r in pool if r["method"] != "f2c"]
        if not f2c or not others:
            continue
        best = max(others, key=lambda r: r["mean_return"])
        a, b = np.asarray(f2c[0]["per_seed"], float), np.asarray(best["per_seed"], float)
        boot = (rng.choice(a, (n_boot, len(a))).mean(1) - rng.choice(b, (n_boot, len(b))).mean(1))
        lo, hi = np.percentile(boot, [2.5, 97.5])
        out.append({"eval_k": int(k), "train_k": str(f2c[0]["train_k"]), "best_baseline": best["method"],
                    "difference": float(a.mean() - b.mean()), "ci95": [float(lo), float(hi)],
                    "f2c_seeds": len(a), "baseline_seeds": len(b), "above_zero": bool(lo > 0)})
    return out


def difference_markdown(diffs: Sequence[Mapping[str, Any]]) -> str:
    """The table of :func:`f2c_vs_best_baseline`."""
    lines = ["| k | trained with k | best baseline | F2C minus it | bootstrap 95 % interval | interval above 0 |",
             "|---|---|---|---|---|---|"]
    for d in diffs:
        lo, hi = d["ci95"]
        lines.append(f"| {d['eval_k']} | {d['train_k']} | {DISPLAY.get(d['best_baseline'], d['best_baseline'])} | "
                     f"{d['difference']:+.1f} | [{lo:+.1f}, {hi:+.1f}] | {'yes' if d['above_zero'] else 'no'} |")
    return "\n".join(lines)


def clamp_markdown(rows: Sequence[Mapping[str, Any]], ks: Sequence[int]) -> str:
    """One row per belief method (and training k), one column per evaluation k: the fraction of evaluation
    episodes whose belief mean hit the +-MEAN_LIMIT clamp (a diverging belief; paper E.1's SLAC caveat)."""
    head = "| method | trained with k | " + " | ".join(f"k={k}" for k in ks) + " |"
    lines = [head, "|" + "---|" * (2 + len(ks))]
    keyed: dict[tuple[str, str], dict[int, Mapping[str, Any]]] = {}
    for r in rows:
        if r.get("clamped_fraction") is not None:
            keyed.setdefault((r["method"], r["train_k"]), {})[r["eval_k"]] = r
    for (method, train_k), by_k in keyed.items():
        cells = [f"{100 * by_k[k]['clamped_fraction']:.0f} %" if k in by_k else "-" for k in ks]
        lines.append(f"| {DISPLAY.get(method, method)} | {train_k} | " + " | ".join(cells) + " |")
    return "\n".join(lines) if keyed else ""


def plot_returns(rows: Sequence[Mapping[str, Any]], path: Path, title: str) -> None:
    """Fig. 3 style: mean return vs number of missing views, one line per method, std-over-seeds bands. Policies
    trained per k (the paper's protocol) give a line through their own k; a random-k policy gives a line through
    every k (dashed, labelled "random k" when per-k policies exist too)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in rows:
        if not _per_k(r["train_k"]):        # one policy for every k: random k per step, or a pattern mix
            series.setdefault((r["method"], str(r["train_k"])), []).append(r)
        elif int(r["train_k"]) == r["eval_k"]:
            series.setdefault((r["method"], "matched"), []).append(r)
    has_matched = any(kind == "matched" for _, kind in series)
    order = {m: i for i, m in enumerate(METHOD_ORDER)}
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for (method, kind), rs in sorted(series.items(), key=lambda x: (order.get(x[0][0], 99), x[0][1])):
        rs = sorted(rs, key=lambda r: r["eval_k"])
        x = np.array([r["eval_k"] for r in rs])
        m = np.array([r["mean_return"] for r in rs])
        s = np.array([r["std_return"] for r in rs])
        color = colors[order.get(method, 0) % len(colors)]
        all_k = kind != "matched"
        label = DISPLAY.get(method, method) + (f" ({kind.replace('random', 'random k')})" if all_k and has_matched
                                               else "")
        ax.plot(x, m, marker="o", color=color, linestyle="--" if all_k and has_matched else "-", label=label)
        ax.fill_between(x, m - s, m + s, color=color, alpha=0.15)
    ax.set_xlabel("number of missing views (k)")
    ax.set_ylabel("mean episode return")
    ax.set_xticks(sorted({r["eval_k"] for r in rows}))
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def scenario_title(views: str | Path) -> str:
    """The simulator's name for table titles: the views YAML's gymnasium id without its module prefix."""
    from sim_bridges.multiview import load_scenario

    return load_scenario(views).env_id.rsplit(":", 1)[-1]


def write_returns(results: Sequence[Mapping[str, Any]], ks: Sequence[int], out_dir: Path,
                  title: str = "BipedalWalker-v3") -> dict[str, Path]:
    """returns.{json,csv,md,png} under ``out_dir``."""
    rows = aggregate_returns(results, ks)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {"returns_json": out_dir / "returns.json", "returns_csv": out_dir / "returns.csv",
             "returns_md": out_dir / "returns.md", "returns_png": out_dir / "returns.png"}
    diffs = f2c_vs_best_baseline(rows, ks)
    patterns, pattern_rows = aggregate_pattern_returns(results)
    _write_json(files["returns_json"], {"rows": rows, "f2c_vs_best_baseline": diffs, "pattern_rows": pattern_rows,
                                        "policies": list(results)})
    with open(files["returns_csv"], "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["method", "train_k", "eval_k", "mean_return", "std_return", "n_seeds", "seeds", "per_seed",
                    "clamped_fraction"])
        for r in rows:
            cf = r.get("clamped_fraction")
            w.writerow([r["method"], r["train_k"], r["eval_k"], f"{r['mean_return']:.4f}", f"{r['std_return']:.4f}",
                        r["n_seeds"], " ".join(map(str, r["seeds"])), " ".join(f"{x:.4f}" for x in r["per_seed"]),
                        "" if cf is None else f"{cf:.4f}"])
        for r in pattern_rows:             # a named pattern in the eval_k column
            w.writerow([r["method"], r["train_k"], r["pattern"], f"{r['mean_return']:.4f}", f"{r['std_return']:.4f}",
                        r["n_seeds"], " ".join(map(str, r["seeds"])), " ".join(f"{x:.4f}" for x in r["per_seed"]),
                        ""])
    md = (f"# {title}: episode return under missing views (paper 5.1 Fig. 3, 5.2 Fig. 5)\n\n"
          "Mean ± std over policy seeds of each policy's mean return over its evaluation episodes; column k = "
          "k views dropped uniformly at random at every step.\n\n" + returns_markdown(rows, ks) + "\n")
    if diffs:
        md += ("\n## F2C against the best baseline\n\nAt each k, F2C's mean return minus that of the baseline with "
               "the highest mean, with a bootstrap 95 % interval over the policy seeds (10,000 resamples).\n\n"
               + difference_markdown(diffs) + "\n")
    if pattern_rows:
        md += ("\n## Named missing-view patterns\n\nThe same policies under the patterns of `evaluate.patterns` "
               "(`fixed:V`: view V missing for whole episodes, the paper's \"last view missing\" of E.2.2), the same "
               "seeded episodes for every policy.\n\n" + pattern_markdown(pattern_rows, patterns) + "\n")
    clamp = clamp_markdown(rows, ks)
    if clamp:
        md += ("\n## Diverging beliefs\n\nFraction of evaluation episodes in which the belief mean reached the "
               "±1e3 clamp of the fusion (f2c_core/gaussian.py MEAN_LIMIT) at least once; the clamp keeps the numbers "
               "finite, this table says how often it had to.\n\n" + clamp + "\n")
    files["returns_md"].write_text(md)
    plot_returns(rows, files["returns_png"], f"{title} under missing views")
    return files


# ---------------------------------------------------------------------------------------------- (b) reconstruction
def record_held_out(run_dir: Path, cfg: EvalConfig, log: Callable[[str], None] = print) -> Path | None:
    """New complete-view episodes from the same expert checkpoints as the training data, another seed
    (RUN/data/held_out.npz); None when there are no expert checkpoints (data supplied by hand)."""
    from experiments.bipedal.collect import record_checkpoint
    from experiments.rl_training import checkpoint_paths
    from f2c_core.dataset import Trajectories
    from sim_bridges.bipedal.env import load_scenario

    manifest = _read_json(run_dir / "data" / "manifest.json")
    if manifest is None or cfg.held_out_episodes_per_checkpoint < 1:
        return None
    req = manifest["request"]
    ckpts = [checkpoint_paths(run_dir / "ppo", s) for s in req["checkpoints"]]
    if not all(c.zip_path.exists() and c.vecnormalize_path.exists() for c in ckpts):
        return None
    out = run_dir / "data" / "held_out.npz"
    request = {"checkpoints": req["checkpoints"], "episodes_per_checkpoint": cfg.held_out_episodes_per_checkpoint,
               "seed": cfg.held_out_seed, "max_episode_steps": req.get("max_episode_steps"),
               "deterministic": req.get("deterministic", False)}
    meta_path = run_dir / "data" / "held_out.json"
    if out.exists() and (_read_json(meta_path) or {}).get("request") == request:
        log(f"[evaluate] held-out data: {out} (already recorded)")
        return out
    if request["seed"] == req.get("seed"):
        raise ValueError(f"held_out_seed {request['seed']} equals the training data's recording seed: the episodes "
                         "would repeat the training episodes")
    scen = load_scenario(cfg.views)
    t0 = time.perf_counter()
    parts, returns = [], []
    for c in ckpts:
        traj, rets, _ = record_checkpoint(c, scen, request["episodes_per_checkpoint"], request["seed"],
                                          request["max_episode_steps"], request["deterministic"])
        parts.append(traj)
        returns += rets
    traj = Trajectories.concatenate(parts)
    tmp = out.with_name(".tmp_" + out.name)
    traj.save(tmp)
    tmp.replace(out)
    _write_json(meta_path, {"request": request, "n_steps": len(traj), "n_episodes": len(traj.episodes()),
                            "returns": returns})
    log(f"[evaluate] held-out data: recorded {len(traj.episodes())} episodes ({len(traj)} steps) in "
        f"{time.perf_counter() - t0:.1f} s -> {out}")
    return out


def _pretrained_unit(run_dir: Path, method: str, seed: int, held_out: Path | None) -> tuple[str, Path, dict[str, Any]]:
    """(unit name, best.pt, the part of a cache request naming the checkpoint and the data) of a finished
    pretraining unit."""
    unit = f"{method}_s{seed}"
    ckpt_path = run_dir / "pretrain" / unit / "best.pt"
    if not (run_dir / "pretrain" / unit / "metrics.json").exists():
        raise FileNotFoundError(f"pretraining unit {unit} is not finished; run stage 2 for it")
    stat = ckpt_path.stat()
    return unit, ckpt_path, {"checkpoint_mtime_ns": stat.st_mtime_ns, "checkpoint_size": stat.st_size,
                             "data": str(held_out) if held_out is not None else "val"}


def _unit_data(run_dir: Path, ckpt: Mapping[str, Any], held_out: Path | None) -> Trajectories:
    """The held-out episodes, or the validation split of the checkpoint's own training run (``held_out`` None)."""
    from f2c_core.dataset import Trajectories, split_episodes

    if held_out is not None:
        return Trajectories.load(held_out)
    full = Trajectories.load(run_dir / "data" / "trajectories.npz")
    tc = ckpt["train_config"]
    _, val_eps = split_episodes(full, float(tc["val_fraction"]), int(tc["seed"]))
    return full.select_episodes(val_eps) if val_eps else full


def reconstruction_unit(run_dir: Path, method: str, seed: int, cfg: EvalConfig, held_out: Path | None,
                        log: Callable[[str], None] = print) -> dict[str, Any]:
    """Table-3 rows of one pretrained MV-SSM (cached in RUN/eval/reconstruction/<method>_s<seed>.json)."""
    import torch

    from f2c_core.checkpoint import load_model
    from f2c_core.evaluate import fixed_subset_table, summarize_by_k
    from f2c_core.mvssm import MVSSM

    torch.set_num_threads(1)
    unit, ckpt_path, request = _pretrained_unit(run_dir, method, seed, held_out)
    request["max_steps_per_episode"] = cfg.recon_max_steps
    cache_path = run_dir / "eval" / "reconstruction" / f"{unit}.json"
    cache = _read_json(cache_path)
    if cache is not None and cache.get("request") == request:
        log(f"[evaluate] reconstruction {unit}: cached, skipping")
        return cache
    model, ck = load_model(ckpt_path)
    if not isinstance(model, MVSSM):
        raise TypeError(f"{ckpt_path}: {ck['method']} has no decoders; reconstruction needs an MV-SSM")
    traj = _unit_data(run_dir, ck, held_out)
    t0 = time.perf_counter()
    rows = fixed_subset_table(model, traj, cfg.recon_max_steps)
    by_k = summarize_by_k(rows)
    cache = {"unit": unit, "method": method, "seed": seed, "request": request, "n_episodes": len(traj.episodes()),
             "n_steps": len(traj), "subsets": rows, "by_k": {str(k): v for k, v in by_k.items()}}
    _write_json(cache_path, cache)
    log(f"[evaluate] reconstruction {unit}: {len(rows)} subsets on {len(traj.episodes())} episodes in "
        f"{time.perf_counter() - t0:.1f} s; avg error {by_k[0]:.4f}")
    return cache


def write_reconstruction(results: Sequence[Mapping[str, Any]], n_views: int, out_dir: Path, source: str,
                         title: str = "BipedalWalker-v3"
                         ) -> dict[str, Path]:
    """reconstruction.{json,csv,md,png}: per method, mean ± std over seeds of the per-subset-size errors."""
    from f2c_core.evaluate import plot_errors

    by_method: dict[str, list[Mapping[str, Any]]] = {}
    for r in results:
        by_method.setdefault(r["method"], []).append(r)
    cols = list(range(1, n_views)) + [0]
    rows = []
    for method in [m for m in METHOD_ORDER if m in by_method]:
        rs = sorted(by_method[method], key=lambda r: r["seed"])
        row: dict[str, Any] = {"method": method, "name": DISPLAY[method], "seeds": [r["seed"] for r in rs]}
        for k in cols:
            vals = [r["by_k"][str(k)] for r in rs]
            key = "avg" if k == 0 else f"k{k}"
            row[f"{key}_mean"], row[f"{key}_std"] = float(np.mean(vals)), float(np.std(vals))
        rows.append(row)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {f"reconstruction_{ext}": out_dir / f"reconstruction.{ext}" for ext in ("json", "csv", "md", "png")}
    _write_json(files["reconstruction_json"], {"data": source, "rows": rows, "units": list(results)})
    keys = [("avg" if k == 0 else f"k{k}") for k in cols]
    with open(files["reconstruction_csv"], "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["method", "n_seeds"] + [f"{k}_{s}" for k in keys for s in ("mean", "std")])
        for r in rows:
            w.writerow([r["method"], len(r["seeds"])] + [f"{r[f'{k}_{s}']:.6f}" for k in keys for s in ("mean", "std")])
    head = ("| method | seeds | " + " | ".join(f"{k} missing view{'s' if k > 1 else ''}" for k in cols if k)
            + " | avg. of all cases |")
    lines = [head, "|" + "---|" * (2 + len(cols))]
    for r in rows:
        lines.append(f"| {r['name']} | {len(r['seeds'])} | "
                     + " | ".join(_fmt(r[f"{k}_mean"], r[f"{k}_std"], 3) for k in keys) + " |")
    files["reconstruction_md"].write_text(
        f"# {title}: reconstruction error of views missing for whole episodes (Table 3 style, E.2.3)\n\n"
        f"Data: {source}. Every non-empty proper subset of the views is missing over whole episodes; the error of "
        "decoding the missing views from the belief (MSE in standardised units; Brier score for binary views) is "
        "averaged over subsets of equal size; mean ± std over pretraining seeds. Lower is better.\n\n"
        + "\n".join(lines) + "\n")
    plot_errors({r["name"]: {k: r[("avg" if k == 0 else f"k{k}") + "_mean"] for k in cols} for r in rows},
                files["reconstruction_png"], "views missing for whole episodes")
    return files


# ---------------------------------------------------------------------------------------------- (c) representation
def representation_unit(run_dir: Path, method: str, seed: int, cfg: EvalConfig, held_out: Path | None,
                        log: Callable[[str], None] = print) -> dict[str, Any]:
    """Latent quality of one pretrained unit (cached in RUN/eval/representation/<method>_s<seed>.json):
    f2c_core.representation.representation_quality (active dimensions, linear probe at k = 0..V-1) plus, for
    MV-SSMs, f2c_core.evaluate.random_k_table (reconstruction error of the missing views, k = 1..V-1)."""
    import torch

    from f2c_core.checkpoint import load_model
    from f2c_core.evaluate import random_k_table
    from f2c_core.mvssm import MVSSM
    from f2c_core.representation import representation_quality

    torch.set_num_threads(1)
    unit, ckpt_path, request = _pretrained_unit(run_dir, method, seed, held_out)
    request.update(max_steps_per_episode=cfg.recon_max_steps, active_threshold=cfg.repr_active_threshold,
                   seed=cfg.repr_seed)
    cache_path = run_dir / "eval" / "representation" / f"{unit}.json"
    cache = _read_json(cache_path)
    if cache is not None and cache.get("request") == request:
        log(f"[evaluate] representation {unit}: up to date, skipping")
        return cache
    model, ck = load_model(ckpt_path)
    traj = _unit_data(run_dir, ck, held_out)
    t0 = time.perf_counter()
    quality = representation_quality(model, traj, threshold=cfg.repr_active_threshold, seed=cfg.repr_seed,
                                     max_steps_per_episode=cfg.recon_max_steps)
    rand = (random_k_table(model, traj, seed=cfg.repr_seed, max_steps_per_episode=cfg.recon_max_steps)
            if isinstance(model, MVSSM) else None)
    cache = {"unit": unit, "method": method, "seed": seed, "request": request, **quality, "random_k": rand}
    _write_json(cache_path, cache)
    act = f"{quality['active']['count']}/{quality['latent_dim']} active dims" if quality["active"] else "no variance"
    r2 = ", ".join(f"k={r['k']}: {r['r2']:.3f}" for r in quality["probe"]["by_k"]) if quality["probe"] else "-"
    log(f"[evaluate] representation {unit}: {act}; probe R^2 {r2} ({time.perf_counter() - t0:.1f} s)")
    return cache


def representation_rows(results: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One flat row per unit, in METHOD_ORDER then seed order: active dims, probe R^2 / MSE and the random-k
    reconstruction error per k (None where a measure does not apply)."""
    order = {m: i for i, m in enumerate(METHOD_ORDER)}
    rows = []
    for r in sorted(results, key=lambda r: (order.get(r["method"], 99), r["seed"])):
        probe = {p["k"]: p for p in r["probe"]["by_k"]} if r["probe"] else {}
        recon = {x["k"]: x["error"] for x in r["random_k"] or ()}
        rows.append({"method": r["method"], "name": DISPLAY.get(r["method"], r["method"]), "seed": r["seed"],
                     "latent_dim": r["latent_dim"], "active": r["active"]["count"] if r["active"] else None,
                     "activity_ratio": r["active"]["ratio"] if r["active"] else None,
                     **{f"r2_k{k}": probe[k]["r2"] if k in probe else None for k in r["ks"]},
                     **{f"mse_k{k}": probe[k]["mse"] if k in probe else None for k in r["ks"]},
                     **{f"recon_k{k}": recon.get(k) for k in r["ks"] if k}})
    return rows


def _mean_std(rows: Sequence[Mapping[str, Any]], key: str) -> tuple[float, float] | None:
    vals = [r[key] for r in rows if r.get(key) is not None]
    return (float(np.mean(vals)), float(np.std(vals))) if vals else None


def plot_representation(rows: Sequence[Mapping[str, Any]], ks: Sequence[int], path: Path, threshold: float) -> None:
    """Left: probe R^2 against k (mean ± std over seeds per method). Right: each method's activity ratios sorted
    in decreasing order (mean over seeds), with the activity threshold."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_r2, ax_act) = plt.subplots(1, 2, figsize=(10, 3.8))
    by_method: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        by_method.setdefault(r["name"], []).append(r)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (name, rs) in enumerate(by_method.items()):
        color = colors[i % len(colors)]
        stats = [(k, _mean_std(rs, f"r2_k{k}")) for k in ks]
        stats = [(k, s) for k, s in stats if s is not None]
        if stats:
            x = np.array([k for k, _ in stats])
            m, s = np.array([s[0] for _, s in stats]), np.array([s[1] for _, s in stats])
            ax_r2.plot(x, m, marker="o", color=color, label=name)
            ax_r2.fill_between(x, m - s, m + s, color=color, alpha=0.15)
        ratios = [np.sort(r["activity_ratio"])[::-1] for r in rs if r["activity_ratio"] is not None]
        if ratios:
            ax_act.plot(np.arange(1, len(ratios[0]) + 1), np.mean(ratios, 0), marker=".", color=color, label=name)
    ax_r2.set_xlabel("views missing at random every step (k)")
    ax_r2.set_ylabel("linear probe R^2 (held-out episodes)")
    ax_r2.set_xticks(list(ks))
    ax_act.axhline(threshold, color="k", linestyle="--", linewidth=1, label=f"threshold {threshold:g}")
    ax_act.set_yscale("log")
    ax_act.set_xlabel("latent dimension (sorted)")
    ax_act.set_ylabel("std_t(mean) / posterior std")
    for ax in (ax_r2, ax_act):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_representation(results: Sequence[Mapping[str, Any]], out_dir: Path, source: str, threshold: float,
                         title: str = "BipedalWalker-v3"
                         ) -> dict[str, Path]:
    """representation.{json,md,png}: per method and seed, and mean ± std over seeds per method."""
    rows = representation_rows(results)
    ks = sorted({k for r in results for k in r["ks"]})
    methods = list(dict.fromkeys(r["method"] for r in rows))
    summary = []
    for method in methods:
        rs = [r for r in rows if r["method"] == method]
        keys = ["active"] + [f"r2_k{k}" for k in ks] + [f"mse_k{k}" for k in ks] + [f"recon_k{k}" for k in ks if k]
        summary.append({"method": method, "name": DISPLAY.get(method, method), "seeds": [r["seed"] for r in rs],
                        **{key: _mean_std(rs, key) for key in keys}})
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {f"representation_{ext}": out_dir / f"representation.{ext}" for ext in ("json", "md", "png")}
    _write_json(files["representation_json"], {"data": source, "active_threshold": threshold, "rows": rows,
                                               "summary": summary, "units": [r["unit"] for r in results]})
    cell = lambda x, d=3: "-" if x is None else (f"{x:.{d}f}" if isinstance(x, float) else str(x))  # noqa: E731
    ms = lambda x, d=3: "-" if x is None else _fmt(*x, d)  # noqa: E731
    r2_head = " | ".join(f"R² k={k}" for k in ks)
    per_unit = [f"| method | seed | active dims | {r2_head} |", "|" + "---|" * (3 + len(ks))]
    for r in rows:
        act = f"{r['active']}/{r['latent_dim']}" if r["active"] is not None else "-"
        per_unit.append(f"| {r['name']} | {r['seed']} | {act} | " + " | ".join(cell(r[f"r2_k{k}"]) for k in ks) + " |")
    per_method = [f"| method | seeds | active dims | {r2_head} |", "|" + "---|" * (3 + len(ks))]
    recon = ["| method | seeds | " + " | ".join(f"k={k}" for k in ks if k) + " |", "|" + "---|" * (1 + len(ks))]
    for s in summary:
        per_method.append(f"| {s['name']} | {len(s['seeds'])} | {ms(s['active'], 1)} | "
                          + " | ".join(ms(s[f"r2_k{k}"]) for k in ks) + " |")
        if any(s[f"recon_k{k}"] is not None for k in ks if k):
            recon.append(f"| {s['name']} | {len(s['seeds'])} | " + " | ".join(ms(s[f"recon_k{k}"]) for k in ks if k)
                         + " |")
    files["representation_md"].write_text(
        f"# {title}: quality of the pretrained beliefs, without RL\n\n"
        f"Data: {source}. **Active dims**: latent dimensions whose belief mean (all views present) varies over "
        f"the steps by more than {threshold:g} posterior standard deviations (std over steps of the mean / sqrt of "
        "the mean posterior variance; CMC has no variance). **R²**: a linear probe (ridge regression) from the "
        "belief mean to the flat observation (every view, standardised with the fit split's statistics), fitted "
        "on the all-views beliefs of half of the episodes (seeded split by episode) and scored on the other half "
        "with k views dropped at random at every step; averaged over observation dimensions. Higher is better. "
        "The JSON also has the probe's MSE in standardised units.\n\n"
        "## Per method, mean ± std over pretraining seeds\n\n" + "\n".join(per_method) + "\n\n"
        "## Per method and seed\n\n" + "\n".join(per_unit) + "\n\n"
        "## Reconstruction error of the missing views, k dropped at random every step (MV-SSMs)\n\n"
        "MSE in standardised units (Brier score for binary views) of decoding the missing views from the belief; "
        "mean ± std over seeds. Lower is better.\n\n" + "\n".join(recon) + "\n")
    plot_representation(rows, ks, files["representation_png"], threshold)
    return files


# ---------------------------------------------------------------------------------------------- driver
def run_evaluation(run_dir: str | Path, cfg: EvalConfig, units: Sequence[str] | None = None,
                   methods: Sequence[str] | None = None, returns: bool = True, reconstruction: bool = True,
                   log: Callable[[str], None] = print, representation: bool = True) -> dict[str, Any]:
    """Parts (a)-(c); ``units`` = policy units to evaluate (None: every finished one). Returns the output paths."""
    from tqdm import tqdm

    from sim_bridges.bipedal.env import load_scenario

    run_dir = Path(run_dir)
    out_dir = run_dir / "results"
    files: dict[str, Path] = {}
    title = scenario_title(cfg.views)
    if returns:
        if units is None:
            units = discover_units(run_dir)
            if methods:
                units = [u for u in units if u.rsplit("_k", 1)[0] in methods]
        missing = [u for u in units if not (run_dir / "policy" / u / "final.json").exists()]
        if missing:
            raise FileNotFoundError(f"unfinished policy unit(s) {missing}; run stage 3 for them first")
        if not units:
            raise FileNotFoundError(f"no finished policy under {run_dir / 'policy'}; run stage 3 first")
        results = []
        for u in tqdm(units, desc="evaluate policies", unit="policy", disable=not cfg.progress or len(units) < 2,
                      file=sys.stderr):
            results.append(evaluate_unit(run_dir, u, cfg, log))
        files.update(write_returns(results, cfg.ks, out_dir, title))
    held_out: Path | None = None
    if (reconstruction and cfg.recon_methods) or (representation and cfg.repr_methods):
        if cfg.recon_data == "held_out":
            held_out = record_held_out(run_dir, cfg, log)
            if held_out is None:
                log("[evaluate] no expert checkpoints to record held-out episodes from: reconstruction uses each "
                    "seed's validation split")
        elif cfg.recon_data != "val":
            held_out = Path(cfg.recon_data)
            if not held_out.exists():
                raise FileNotFoundError(f"reconstruction data {held_out} not found")
    source = str(held_out) if held_out is not None else "validation split of each pretraining seed"

    def pretrained_seeds(method: str) -> list[int]:
        if cfg.recon_seeds is not None:
            return list(cfg.recon_seeds)
        return sorted(int(p.name.rsplit("_s", 1)[1]) for p in (run_dir / "pretrain").glob(f"{method}_s*")
                      if (p / "metrics.json").exists() and p.name.rsplit("_s", 1)[0] == method)

    if reconstruction and cfg.recon_methods:
        recon = [reconstruction_unit(run_dir, method, seed, cfg, held_out, log)
                 for method in cfg.recon_methods for seed in pretrained_seeds(method)]
        if recon:
            n_views = len(load_scenario(cfg.views).views)
            files.update(write_reconstruction(recon, n_views, out_dir, source, title))
        else:
            log("[evaluate] no finished MV-SSM pretraining unit: no reconstruction table")
    if representation and cfg.repr_methods:
        quality = [representation_unit(run_dir, method, seed, cfg, held_out, log)
                   for method in cfg.repr_methods for seed in pretrained_seeds(method)]
        if quality:
            files.update(write_representation(quality, out_dir, source, cfg.repr_active_threshold, title))
        else:
            log("[evaluate] no finished pretraining unit: no representation table")
    for key, path in files.items():
        log(f"[evaluate] {key}: {path}")
    return {"files": {k: str(v) for k, v in files.items()}}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m experiments.bipedal.evaluate",
        description="Pipeline stage 4: (a) returns of every finished policy at k = 0..4 missing views (paper 5.1, "
                    "Fig. 3) -> RUN/results/returns.{md,csv,json,png}; (b) reconstruction error of views missing "
                    "for whole held-out episodes (E.2.3, Table 3 style) -> RUN/results/reconstruction.*; (c) "
                    "representation quality without RL (active latent dimensions, linear probe R^2 at k = 0..4, "
                    "random-k reconstruction) -> RUN/results/representation.*. Cached per unit under RUN/eval, so "
                    "reruns only evaluate what is new.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--run-dir", type=Path, required=True, help="run directory")
    p.add_argument("--config", type=Path, default=DEFAULT_PROTOCOL_CONFIG, help="protocol YAML")
    p.add_argument("--protocol", default=None, help="protocol block to apply (full, reduced, smoke)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override an evaluate field, e.g. --set episodes=3 --set reconstruction.data=val")
    p.add_argument("--methods", nargs="+", default=None, help="only the policies of these methods")
    p.add_argument("--units", nargs="+", default=None, help="only these policy units (<method>_k<k>_s<seed>)")
    p.add_argument("--skip-returns", action="store_true", help="no policy evaluation (part a)")
    p.add_argument("--skip-reconstruction", action="store_true", help="no reconstruction table (part b)")
    p.add_argument("--skip-representation", action="store_true",
                   help="no representation-quality table (part c: active dims, linear probe)")
    p.add_argument("--no-progress", action="store_true", help="no tqdm progress bars")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        proto = load_protocol(args.config, args.protocol, [parse_set(f"evaluate.{s}") for s in args.set])
        proto.get("pretrain", {}).pop("seeds", None)   # standalone: every finished pretraining seed
        cfg = EvalConfig.from_protocol(proto)
        cfg.progress = not args.no_progress
        run_evaluation(args.run_dir, cfg, args.units, args.methods, not args.skip_returns,
                       not args.skip_reconstruction, representation=not args.skip_representation)
    except (FileNotFoundError, ValueError, TypeError) as e:
        raise SystemExit(f"error: {e}") from None
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
