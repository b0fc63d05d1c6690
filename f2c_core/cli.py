"""``f2c``: the command line of the model side (no ROS here).

  f2c synth     write a synthetic multi-view trajectory dataset (.npz)
  f2c train     pretrain F2C / SLAC / MVTCAE / CMC from a YAML config (f2c_core.train)
  f2c evaluate  missing-view reconstruction tables (+ plot) of trained checkpoints
  f2c demo      synth -> train F2C and SLAC briefly -> missing-view evaluation, printed
"""
from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from . import train as train_mod


def _cmd_synth(args: argparse.Namespace) -> int:
    from .synthetic import make_synthetic

    traj = make_synthetic(args.episodes, (args.min_len, args.max_len), seed=args.seed)
    traj.save(args.out)
    print(f"wrote {args.out}: {len(traj.episodes())} episodes, {len(traj)} steps, "
          f"views {[v.name for v in traj.views]}")
    return 0


def evaluate_checkpoints(checkpoints: Sequence[str], data: Sequence[str], out: str | None,
                         max_steps: int = 0, seed: int = 0) -> dict:
    from .checkpoint import load_model
    from .evaluate import fixed_subset_table, format_table, plot_errors, random_k_table, summarize_by_k
    from .mvssm import MVSSM

    traj = train_mod.load_data(data)
    results: dict = {}
    fixed_by_k: dict[str, dict[int, float]] = {}
    for path in checkpoints:
        model, ckpt = load_model(path, traj.views)
        if not isinstance(model, MVSSM):
            print(f"{path}: {ckpt['method']} has no decoders; skipped (reconstruction needs an MV-SSM)")
            continue
        label = f"{ckpt['method']} ({Path(path).parent.name})"
        fixed = fixed_subset_table(model, traj, max_steps)
        rand = random_k_table(model, traj, seed=seed, max_steps_per_episode=max_steps)
        by_k = summarize_by_k(fixed)
        fixed_by_k[label] = by_k
        results[label] = {"fixed_subsets": fixed, "fixed_by_k": by_k, "random_k": rand}
    if not results:
        raise SystemExit("no MV-SSM checkpoint to evaluate")
    V = len(traj.views)
    heads = ["model"] + [f"{k} missing" for k in range(1, V)] + ["avg of all cases"]
    rows = [[label] + [r["fixed_by_k"][k] for k in range(1, V)] + [r["fixed_by_k"][0]]
            for label, r in results.items()]
    print("\nReconstruction error of views missing for whole episodes (Table 3 style; lower is better)")
    print(format_table(heads, rows))
    heads = ["model"] + [f"k={r['k']}" for r in next(iter(results.values()))["random_k"]]
    rows = [[label] + [r["error"] for r in res["random_k"]] for label, res in results.items()]
    print("\nReconstruction error of the missing views, k views dropped at random every step")
    print(format_table(heads, rows))
    if out:
        Path(out).mkdir(parents=True, exist_ok=True)
        with open(Path(out) / "missing_view_eval.json", "w") as f:
            json.dump(results, f, indent=1)
        plot_errors(fixed_by_k, Path(out) / "missing_view_eval.png", "views missing for whole episodes")
        print(f"\nwrote {Path(out) / 'missing_view_eval.json'} and {Path(out) / 'missing_view_eval.png'}")
    return results


def _cmd_evaluate(args: argparse.Namespace) -> int:
    evaluate_checkpoints(args.checkpoint, args.data, args.out, args.max_steps, args.seed)
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from .synthetic import make_synthetic

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    data = out / "synthetic.npz"
    make_synthetic(args.episodes, (80, 160), seed=0).save(data)
    held_out = out / "held_out.npz"
    make_synthetic(8, (80, 160), seed=1).save(held_out)
    print(f"[demo] data: {data} (train/val), {held_out} (held-out episodes)")
    ckpts = []
    for preset in ("f2c", "slac"):
        cfg = train_mod.load_config(presets=[preset], overrides=[f"epochs={args.epochs}", "batch_size=128"])
        res = train_mod.train(cfg, train_mod.load_data([data]), out / preset)
        v0 = res["history"]["val"][0]
        print(f"[demo] {preset}: {res['steps']} steps in {res['seconds']:.0f} s; validation loss "
              f"{v0['loss']:.3f} (step {v0['step']}) -> best {res['best_val_loss']:.3f}")
        ckpts.append(res["best_checkpoint"])
    evaluate_checkpoints(ckpts, [str(held_out)], str(out))
    return 0


def build_parser(description: str = __doc__) -> tuple[argparse.ArgumentParser, argparse._SubParsersAction]:
    """The parser and its subcommands (f2c_ros.cli adds the ROS ones)."""
    p = argparse.ArgumentParser(prog="f2c", description=description,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("synth", help="write a synthetic multi-view dataset")
    s.add_argument("--out", required=True)
    s.add_argument("--episodes", type=int, default=50)
    s.add_argument("--min-len", type=int, default=60)
    s.add_argument("--max-len", type=int, default=120)
    s.add_argument("--seed", type=int, default=0)
    s.set_defaults(fn=_cmd_synth)
    t = sub.add_parser("train", help="pretrain a representation", description=train_mod.__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    train_mod.build_parser(t)
    t.set_defaults(fn=lambda a: train_mod.main(args=a))
    e = sub.add_parser("evaluate", help="missing-view reconstruction of checkpoints")
    e.add_argument("--checkpoint", nargs="+", required=True)
    e.add_argument("--data", nargs="+", required=True, help="held-out trajectories (.npz)")
    e.add_argument("--out", help="directory for missing_view_eval.json / .png")
    e.add_argument("--max-steps", type=int, default=0, help="evaluate at most this many steps per episode")
    e.add_argument("--seed", type=int, default=0)
    e.set_defaults(fn=_cmd_evaluate)
    d = sub.add_parser("demo", help="short pretraining + missing-view evaluation on synthetic data")
    d.add_argument("--out", default="runs/demo")
    d.add_argument("--episodes", type=int, default=60)
    d.add_argument("--epochs", type=int, default=8)
    d.set_defaults(fn=_cmd_demo)
    return p, sub


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser()[0].parse_args(argv)
    return int(args.fn(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
