"""``f2c``: the command line of the model side (no ROS here).

  f2c synth     write a synthetic multi-view trajectory dataset (.npz)
  f2c train     pretrain F2C / SLAC / MVTCAE / CMC from a YAML config (f2c_core.train)
  f2c evaluate  missing-view reconstruction tables (+ plot) and representation quality of trained checkpoints
  f2c demo      synth -> train F2C and SLAC briefly -> missing-view evaluation, printed
"""
from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from . import train as train_mod
from .errors import UserError, require_paths, run_command

EVALUATE_HELP = """Evaluate trained checkpoints on held-out episodes (no RL).

Reconstruction (MV-SSMs: f2c, slac, mvtcae; f2c_core.evaluate, paper E.2.3 / 5.1): the belief of the available
views is decoded into the missing ones; error = MSE in standardised units (real views) or Brier score (binary
views), (a) for every subset of views missing for whole episodes (Table 3 style) and (b) with k views dropped
at random at every step. -> missing_view_eval.json / .png

Representation quality (every checkpoint, CMC included; f2c_core.representation):
  active dims   per latent dimension d, std over all steps of the all-views belief mean mu_d divided by the
                posterior std of d (sqrt of the mean posterior variance); active when > --active-threshold
                (MV-SSMs only: CMC's representation has no variance)
  linear probe  ridge regression from the belief mean to the flat observation (all vector views concatenated,
                standardised), fitted on the all-views beliefs of half the episodes (seeded split by episode)
                and scored on the other half with k = 0..V-1 views dropped at random at every step: R^2
                averaged over target dimensions and MSE in standardised units
-> representation.json
"""


def _cmd_synth(args: argparse.Namespace) -> int:
    from .synthetic import make_synthetic

    if Path(args.out).is_dir():
        raise UserError(f"--out {args.out}: is a directory; give the .npz file to write")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    traj = make_synthetic(args.episodes, (args.min_len, args.max_len), seed=args.seed)
    traj.save(args.out)
    print(f"wrote {args.out}: {len(traj.episodes())} episodes, {len(traj)} steps, "
          f"views {[v.name for v in traj.views]}")
    return 0


def evaluate_checkpoints(checkpoints: Sequence[str], data: Sequence[str], out: str | None,
                         max_steps: int = 0, seed: int = 0, representation: bool = True,
                         active_threshold: float = 0.5, loader=None, views_yaml: str | None = None) -> dict:
    """Missing-view reconstruction (MV-SSMs) and, unless ``representation`` is False, the latent quality measures
    of f2c_core.representation (every checkpoint, CMC included) -> {"reconstruction": ..., "representation": ...}.
    ``loader(paths, views_yaml) -> Trajectories`` reads ``data``, as in ``f2c train`` (default
    :func:`f2c_core.train.load_data`; the f2c command passes :func:`f2c_ros.bags.bag_dataset.load_data`)."""
    from .checkpoint import load_model
    from .evaluate import fixed_subset_table, format_table, plot_errors, random_k_table, summarize_by_k
    from .mvssm import MVSSM
    from .representation import representation_quality

    traj = (loader or train_mod.load_data)(data, views_yaml)
    results: dict = {}
    quality: dict = {}
    fixed_by_k: dict[str, dict[int, float]] = {}
    for path in checkpoints:
        model, ckpt = load_model(path, traj.views)
        label = f"{ckpt['method']} ({Path(path).parent.name})"
        if representation:
            quality[label] = representation_quality(model, traj, threshold=active_threshold, seed=seed,
                                                    max_steps_per_episode=max_steps)
        if not isinstance(model, MVSSM):
            print(f"{path}: {ckpt['method']} has no decoders; no reconstruction (it needs an MV-SSM)")
            continue
        fixed = fixed_subset_table(model, traj, max_steps)
        rand = random_k_table(model, traj, seed=seed, max_steps_per_episode=max_steps)
        by_k = summarize_by_k(fixed)
        fixed_by_k[label] = by_k
        results[label] = {"fixed_subsets": fixed, "fixed_by_k": by_k, "random_k": rand}
    if not results and not quality:
        raise UserError("no MV-SSM checkpoint to evaluate (CMC has no decoders; drop --no-representation)")
    V = len(traj.views)
    if results:
        heads = ["model"] + [f"{k} missing" for k in range(1, V)] + ["avg of all cases"]
        rows = [[label] + [r["fixed_by_k"][k] for k in range(1, V)] + [r["fixed_by_k"][0]]
                for label, r in results.items()]
        print("\nReconstruction error of views missing for whole episodes (Table 3 style; lower is better)")
        print(format_table(heads, rows))
        heads = ["model"] + [f"k={r['k']}" for r in next(iter(results.values()))["random_k"]]
        rows = [[label] + [r["error"] for r in res["random_k"]] for label, res in results.items()]
        print("\nReconstruction error of the missing views, k views dropped at random every step")
        print(format_table(heads, rows))
    if quality:
        print_representation(quality)
    if out:
        Path(out).mkdir(parents=True, exist_ok=True)
        if results:
            with open(Path(out) / "missing_view_eval.json", "w") as f:
                json.dump(results, f, indent=1)
            plot_errors(fixed_by_k, Path(out) / "missing_view_eval.png", "views missing for whole episodes")
            print(f"\nwrote {Path(out) / 'missing_view_eval.json'} and {Path(out) / 'missing_view_eval.png'}")
        if quality:
            with open(Path(out) / "representation.json", "w") as f:
                json.dump(quality, f, indent=1)
            print(f"wrote {Path(out) / 'representation.json'}")
    return {"reconstruction": results, "representation": quality}


def print_representation(quality: dict) -> None:
    """The active-dimension counts and the linear probe's R^2 / MSE per k of representation_quality results."""
    from .evaluate import format_table

    ks = next(iter(quality.values()))["ks"]
    heads = ["model", "active dims"] + [f"R2 k={k}" for k in ks] + [f"MSE k={k}" for k in ks]
    rows = []
    for label, q in quality.items():
        act = f"{q['active']['count']}/{q['latent_dim']}" if q["active"] else "-"
        by_k = {r["k"]: r for r in q["probe"]["by_k"]} if q["probe"] else {}
        rows.append([label, act] + [by_k[k]["r2"] if k in by_k else "-" for k in ks]
                    + [by_k[k]["mse"] if k in by_k else "-" for k in ks])
    print("\nRepresentation quality: active latent dimensions (all views) and a linear probe from the belief mean "
          "to the standardised flat observation, fitted on all-views beliefs, scored with k views missing at random "
          "every step (R2 higher, MSE lower is better)")
    print(format_table(heads, rows))


def _cmd_evaluate(args: argparse.Namespace, loader=None) -> int:
    """``loader``: as in :func:`f2c_core.train.main` (the f2c command passes the one that reads bags)."""
    require_paths("--checkpoint", args.checkpoint)
    require_paths("--data", args.data)
    require_paths("--views", [args.views])
    evaluate_checkpoints(args.checkpoint, args.data, args.out, args.max_steps, args.seed,
                         not args.no_representation, args.active_threshold, loader, args.views)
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
    e = sub.add_parser("evaluate", help="missing-view reconstruction and representation quality of checkpoints",
                       description=EVALUATE_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    e.add_argument("--checkpoint", nargs="+", required=True)
    e.add_argument("--data", nargs="+", required=True,
                   help="held-out trajectory .npz file(s); with the f2c command also rosbag2 directories")
    e.add_argument("--views", help="scenario YAML for bags (default config/bipedal_ros.yaml)")
    e.add_argument("--out", help="directory for missing_view_eval.json / .png and representation.json")
    e.add_argument("--max-steps", type=int, default=0, help="evaluate at most this many steps per episode")
    e.add_argument("--seed", type=int, default=0, help="seed of the random missing views and of the probe's split")
    e.add_argument("--no-representation", action="store_true",
                   help="skip the representation quality measures (active dimensions, linear probe)")
    e.add_argument("--active-threshold", type=float, default=0.5,
                   help="a latent dimension is active when std_t(mu_d) / posterior std_d exceeds this")
    e.set_defaults(fn=_cmd_evaluate)
    d = sub.add_parser("demo", help="short pretraining + missing-view evaluation on synthetic data")
    d.add_argument("--out", default="runs/demo")
    d.add_argument("--episodes", type=int, default=60)
    d.add_argument("--epochs", type=int, default=8)
    d.set_defaults(fn=_cmd_demo)
    return p, sub


def run_parsed(parser: argparse.ArgumentParser, sub: argparse._SubParsersAction,
               argv: Sequence[str] | None) -> int:
    """Parse ``argv`` and run the subcommand; bad input (:class:`f2c_core.errors.UserError`) becomes one
    stderr line ``f2c <cmd>: error: ...`` and exit status 2."""
    args = parser.parse_args(argv)
    return run_command(sub.choices[args.cmd], args.fn, args)


def main(argv: Sequence[str] | None = None) -> int:
    return run_parsed(*build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
