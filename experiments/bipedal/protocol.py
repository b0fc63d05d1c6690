"""The whole BipedalWalker protocol of Fuse2Control (paper section 5.1, appendix D.1, E.1.4, E.2.3) in ONE command.

    python -m experiments.bipedal.protocol --protocol reduced            # fits this 2-core machine
    python -m experiments.bipedal.protocol --protocol full               # the paper's protocol (days here)
    python -m experiments.bipedal.protocol --protocol smoke              # tiny budgets, CI

Stages (settings: ``config/bipedal_protocol.yaml``, ``defaults`` + the protocol's block + ``--set`` overrides):

1. ``collect``   experiments.bipedal.collect: PPO expert on the full state, complete-view trajectories
                 -> RUN/data/trajectories.npz (skipped when that file exists without a collect run, i.e. data
                 supplied by hand)
2. ``pretrain``  experiments.bipedal.pretrain: methods x seeds -> RUN/pretrain/<method>_s<seed>/best.pt
3. ``policy``    experiments.bipedal.policy: PPO per (method, k, seed) -> RUN/policy/<method>_k<k>_s<seed>/
4. ``evaluate``  experiments.bipedal.evaluate: returns at every k -> RUN/results/returns.{md,csv,json,png};
                 missing-view reconstruction (Table 3 style) -> RUN/results/reconstruction.{md,csv,json}

Every stage resumes, so rerunning the same command finishes what is missing and skips what is done.
The protocol-config loader the stage commands share is :mod:`experiments.bipedal.protocol_config`.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from experiments.bipedal.protocol_config import DEFAULT_PROTOCOL_CONFIG, load_protocol, parse_set, repo_path

STAGES = ("collect", "pretrain", "policy", "evaluate")


# ---------------------------------------------------------------------------------------------- stages
def collect_argv(run_dir: Path, cfg: Mapping[str, Any], views: str, progress: bool) -> list[str]:
    """experiments.bipedal.collect flags from the ``collect:`` section."""
    c = cfg.get("collect", {})
    argv = ["--run-dir", str(run_dir), "--timesteps", str(c.get("timesteps", 3_000_000)),
            "--n-envs", str(c.get("n_envs", 4)), "--seed", str(c.get("seed", 0)),
            "--checkpoint-every", str(c.get("checkpoint_every", 100_000)),
            "--record-checkpoints", str(c.get("record_checkpoints", 6)),
            "--episodes-per-checkpoint", str(c.get("episodes_per_checkpoint", 10)), "--views", views]
    if c.get("max_episode_steps"):
        argv += ["--max-episode-steps", str(c["max_episode_steps"])]
    for key in ("vec_env", "algo", "log_chunk_steps"):
        if c.get(key):
            argv += [f"--{key.replace('_', '-')}", str(c[key])]
    if c.get("record_noise"):
        argv += ["--record-noise", str(c["record_noise"])]
    if not c.get("log_training", True):
        argv.append("--no-log-training")
    for k, v in (c.get("ppo") or {}).items():
        argv += ["--ppo", f"{k}={v}"]
    if not progress:
        argv.append("--no-progress")
    return argv


def run_collect(run_dir: Path, cfg: Mapping[str, Any], progress: bool, log: Callable[[str], None]) -> None:
    """Stage 1 (D.1 step 1) through experiments.bipedal.collect (resumes/skips by itself)."""
    data = run_dir / "data" / "trajectories.npz"
    if data.exists() and not (run_dir / "data" / "manifest.json").exists():
        log(f"[protocol] stage 1 skipped: {data} exists and was not made by collect (data supplied by hand)")
        return
    from experiments.bipedal import collect

    argv = collect_argv(run_dir, cfg, repo_path(cfg.get("views", "config/bipedal.yaml")), progress)
    log("[protocol] stage 1: python -m experiments.bipedal.collect " + " ".join(argv))
    collect.main(argv)


def run_pretrain_stage(run_dir: Path, cfg: Mapping[str, Any], progress: bool, log: Callable[[str], None]) -> None:
    """Stage 2 (D.1 step 2)."""
    from experiments.bipedal.pretrain import run_pretrain

    p = cfg.get("pretrain", {})
    log(f"[protocol] stage 2: pretrain {p.get('methods')} x seeds {p.get('seeds')}")
    run_pretrain(run_dir, p.get("methods", ()), p.get("seeds", ()), p.get("presets") or (),
                 p.get("overrides") or (), int(p.get("workers", 1)), int(p.get("threads", 1)), progress=progress,
                 log=log)


def policy_units(p: Mapping[str, Any]) -> list[tuple[str, int | str, int]]:
    """The (method, k, seed) units of a ``policy:`` section. ``ks`` is a list for every method, or a mapping
    method -> list with an optional ``default`` list for the methods it does not name (the paper's grid: k = 0..4
    for F2C and Vanilla-RL, k = 2 and 4 for the other representations)."""
    from experiments.bipedal.policy import parse_k

    ks = p.get("ks", ())
    if isinstance(ks, Mapping):
        unknown = set(ks) - set(p.get("methods", ())) - {"default"}
        if unknown:
            raise ValueError(f"policy.ks names method(s) {sorted(unknown)} not in policy.methods {p.get('methods')}")
        per = {m: ks.get(m, ks.get("default", ())) for m in p.get("methods", ())}
    else:
        per = {m: ks for m in p.get("methods", ())}
    return [(m, parse_k(k), int(s)) for m in p.get("methods", ()) for k in per[m] for s in p.get("seeds", ())]


def _policy_worker(args: tuple[str, str, Any, int, dict[str, Any]]) -> dict[str, Any]:
    from experiments.bipedal.policy import PolicyConfig, train_policy

    run_dir, method, k, seed, proto = args
    cfg = PolicyConfig.from_protocol(proto)
    cfg.progress = False
    return train_policy(run_dir, method, k, seed, cfg, log=lambda s: print(s, flush=True))


def run_policy_stage(run_dir: Path, cfg: Mapping[str, Any], progress: bool, log: Callable[[str], None]) -> None:
    """Stage 3 (D.1 step 3): one PPO unit per (method, k, seed); ``policy.workers`` parallel processes."""
    from tqdm import tqdm

    from experiments.bipedal.parallel import run_units
    from experiments.bipedal.policy import PolicyConfig, representation_for, train_policy, unit_name

    p = cfg.get("policy", {})
    units = policy_units(p)
    for m, _, s in units:   # fail before training anything when a representation is missing
        representation_for(run_dir, m, s)
    workers = int(p.get("workers", 1))
    log(f"[protocol] stage 3: {len(units)} policy unit(s) ({p.get('methods')} x k {p.get('ks')} x seeds "
        f"{p.get('seeds')}), {p.get('timesteps')} timesteps each, {workers} worker(s)")
    if workers <= 1:
        pcfg = PolicyConfig.from_protocol(cfg)
        pcfg.progress = progress
        for m, k, s in units:
            train_policy(run_dir, m, k, s, pcfg, log=log)
        return
    bar = tqdm(total=len(units), desc="policy units", unit="unit", disable=not progress, file=sys.stderr)

    def done(name: str, res: dict[str, Any] | None) -> None:
        bar.update(1)
        if res is not None:
            log(f"[protocol] policy {name}: {'skipped (done)' if res['skipped'] else 'trained'}")

    try:
        run_units(_policy_worker, {unit_name(m, k, s): (str(run_dir), m, k, s, dict(cfg)) for m, k, s in units},
                  workers, done, log, "policy")
    finally:
        bar.close()

def run_evaluate_stage(run_dir: Path, cfg: Mapping[str, Any], progress: bool, log: Callable[[str], None]
                       ) -> dict[str, Any]:
    """Stage 4: returns at every k (Fig. 3) and the reconstruction table (Table 3 style)."""
    from experiments.bipedal.evaluate import EvalConfig, run_evaluation
    from experiments.bipedal.policy import unit_name

    ecfg = EvalConfig.from_protocol(cfg)
    ecfg.progress = progress
    units = [unit_name(m, k, s) for m, k, s in policy_units(cfg.get("policy", {}))]
    log(f"[protocol] stage 4: evaluate {len(units)} policies at k = {ecfg.ks}, reconstruction of "
        f"{ecfg.recon_methods}")
    return run_evaluation(run_dir, ecfg, units=units, log=log)


def _link_or_copy(src: str, dst: str) -> None:
    try:
        os.link(src, dst)
    except OSError:                                      # another file system: copy
        shutil.copy2(src, dst)


def reuse_stage1(src: Path, run_dir: Path, log: Callable[[str], None] = print) -> None:
    """Give ``run_dir`` the stage-1 outputs of another run directory (``--stage1-from``): ``ppo/`` as a symlink
    to ``src/ppo`` (the expert checkpoints, also used for the held-out reconstruction data) and ``data/`` as
    hard links (copies across file systems), so stage 1 finds its work done and skips it. Existing entries of
    ``run_dir`` are kept when they already are these, else it stops rather than mix two experts.

    Raises:
        FileNotFoundError: ``src`` lacks ``ppo/`` or ``data/trajectories.npz`` + ``data/manifest.json``.
        ValueError: ``run_dir`` already has other stage-1 outputs.
    """
    src, run_dir = Path(src).resolve(), Path(run_dir)
    need = [src / "ppo", src / "data" / "trajectories.npz", src / "data" / "manifest.json"]
    missing = [str(p) for p in need if not p.exists()]
    if missing:
        raise FileNotFoundError(f"--stage1-from {src}: no finished stage 1 there (missing {', '.join(missing)})")
    run_dir.mkdir(parents=True, exist_ok=True)
    ppo = run_dir / "ppo"
    if ppo.exists() or ppo.is_symlink():
        if ppo.resolve() != (src / "ppo"):
            raise ValueError(f"{ppo} exists and is not {src / 'ppo'}: use a fresh --run-dir")
    else:
        ppo.symlink_to(src / "ppo", target_is_directory=True)
    data = run_dir / "data"
    if data.exists():
        same = (data / "manifest.json").exists() and (
            (data / "manifest.json").read_bytes() == (src / "data" / "manifest.json").read_bytes())
        if not same:
            raise ValueError(f"{data} exists with other trajectories than {src / 'data'}: use a fresh --run-dir")
    else:
        shutil.copytree(src / "data", data, copy_function=_link_or_copy)
    if (src / "collect_summary.json").exists() and not (run_dir / "collect_summary.json").exists():
        shutil.copy2(src / "collect_summary.json", run_dir / "collect_summary.json")
    log(f"[protocol] stage 1 outputs of {src} linked into {run_dir} (ppo/ -> {src / 'ppo'}, data/ hard links)")


def run_protocol(cfg: Mapping[str, Any], stages: Sequence[str] = STAGES, progress: bool = True,
                 log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run the selected stages in order; returns the evaluation's output paths (when stage 4 ran)."""
    run_dir = Path(cfg["run_dir"])
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "protocol.json").write_text(json.dumps(cfg, indent=1) + "\n")
    t0 = time.perf_counter()
    out: dict[str, Any] = {}
    times: dict[str, float] = {}
    for stage in STAGES:
        if stage not in stages:
            continue
        ts = time.perf_counter()
        if stage == "collect":
            run_collect(run_dir, cfg, progress, log)
        elif stage == "pretrain":
            run_pretrain_stage(run_dir, cfg, progress, log)
        elif stage == "policy":
            run_policy_stage(run_dir, cfg, progress, log)
        else:
            out = run_evaluate_stage(run_dir, cfg, progress, log)
        times[stage] = round(time.perf_counter() - ts, 2)
        log(f"[protocol] stage {stage} finished in {times[stage]:.1f} s")
    log(f"[protocol] done in {time.perf_counter() - t0:.1f} s ({times})")
    log(f"[protocol] run directory: {run_dir}")
    for key, path in out.get("files", {}).items():
        log(f"[protocol]   {key}: {path}")
    return {**out, "stage_seconds": times}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m experiments.bipedal.protocol", description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--protocol", required=True, help="protocol block of the YAML: full, reduced or smoke")
    p.add_argument("--config", type=Path, default=DEFAULT_PROTOCOL_CONFIG, help="protocol YAML")
    p.add_argument("--run-dir", type=Path, default=None, help="override the protocol's run_dir")
    p.add_argument("--stages", default=",".join(STAGES),
                   help=f"comma-separated subset of {','.join(STAGES)} (run in this order)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a setting, e.g. --set policy.timesteps=100000 --set pretrain.workers=2")
    p.add_argument("--stage1-from", type=Path, default=None, metavar="RUN_DIR",
                   help="reuse the expert and trajectories of another run directory (e.g. runs/bipedal from the "
                        "standalone collect command): links them in, so stage 1 skips")
    p.add_argument("--dry-run", action="store_true", help="print the merged config and the unit counts, run nothing")
    p.add_argument("--no-progress", action="store_true", help="no tqdm progress bars")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    stages = [s.strip() for s in args.stages.split(",") if s.strip()]
    bad = set(stages) - set(STAGES)
    if bad:
        raise SystemExit(f"error: unknown stage(s) {sorted(bad)}; choose from {', '.join(STAGES)}")
    try:
        sets = [parse_set(s) for s in args.set]
        if args.run_dir is not None:
            sets.append((["run_dir"], str(args.run_dir)))
        cfg = load_protocol(args.config, args.protocol, sets)
    except (ValueError, FileNotFoundError) as e:
        raise SystemExit(f"error: {e}") from None
    if args.dry_run:
        print(yaml.safe_dump(cfg, sort_keys=False))
        pre, pol = cfg.get("pretrain", {}), cfg.get("policy", {})
        n_pre = len(pre.get("methods", ())) * len(pre.get("seeds", ()))
        n_pol = len(policy_units(pol))
        print(f"# {n_pre} pretraining units, {n_pol} policy units x {pol.get('timesteps')} timesteps")
        return 0
    try:
        if args.stage1_from is not None:
            reuse_stage1(args.stage1_from, Path(cfg["run_dir"]))
        run_protocol(cfg, stages, progress=not args.no_progress)
    except (FileNotFoundError, ValueError, RuntimeError) as e:
        raise SystemExit(f"error: {e}") from None
    return 0


if __name__ == "__main__":
    sys.exit(main())
