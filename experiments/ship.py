"""Ship a scenario's trained pair into ``models/``: the MV-SSM a latent policy was trained on, and the policy.

    python -m experiments.ship --run-dir runs/sumo --unit 'f2c_mix-none-random_k-1-random_k-2_s0' --name sumo

Copies, for ``--name NAME``:

    RUN/pretrain/<method>_s<seed>/best.pt           -> models/NAME_f2c.pt        (the belief node's model)
    RUN/policy/<unit>/ppo_<steps>_steps.zip         -> models/NAME_latent_ppo.zip (the policy node's policy)
    RUN/policy/<unit>/ppo_<steps>_steps_vecnormalize.pkl -> models/NAME_latent_ppo_vecnormalize.pkl

and writes ``models/NAME_latent_ppo.json``: the unit's settings (run.json), its timesteps and wall time, the
pretraining unit's config and validation loss, the stage-4 evaluation of the unit (returns per number of missing
views, ``RUN/eval/returns/<unit>.json``, run ``experiments.bipedal.evaluate`` first), and the commands to remake
it (``--command`` lines, recorded as given). The scenario YAML of the ROS service names these files
(``config/sumo_ros.yaml``: ``model: ../models/sumo_f2c.pt``, ``policy: ../models/sumo_latent_ppo.zip``).
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from experiments.bipedal.policy import latest_policy, resolve_in_run
from experiments.bipedal.shipped import float_platform
from experiments.rl_training import read_json, write_json

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"


def ship(run_dir: str | Path, unit: str, name: str, commands: Sequence[str] = (), models: Path = MODELS
         ) -> dict[str, Any]:
    """Copy the unit's representation and final policy into ``models`` and write the provenance JSON."""
    run_dir = Path(run_dir)
    unit_dir = run_dir / "policy" / unit
    run = read_json(unit_dir / "run.json")
    final = read_json(unit_dir / "final.json")
    if run is None or final is None:
        raise FileNotFoundError(f"{unit_dir} is not a finished policy unit (run.json and final.json needed)")
    if run["representation"] == "vanilla":
        raise ValueError(f"{unit} is a Vanilla-RL policy: ship a policy trained on an MV-SSM belief")
    rep = Path(resolve_in_run(run["representation"], run_dir))
    metrics = read_json(rep.parent / "metrics.json") or {}
    evaluation = read_json(run_dir / "eval" / "returns" / f"{unit}.json")
    if evaluation is None:
        raise FileNotFoundError(f"no stage-4 evaluation of {unit} ({run_dir / 'eval' / 'returns'}); run "
                                f"python -m experiments.bipedal.evaluate --run-dir {run_dir} first")
    ckpt = latest_policy(unit_dir)
    models.mkdir(parents=True, exist_ok=True)
    out = {"model": models / f"{name}_f2c.pt", "policy": models / f"{name}_latent_ppo.zip",
           "vecnormalize": models / f"{name}_latent_ppo_vecnormalize.pkl", "json": models / f"{name}_latent_ppo.json"}
    shutil.copyfile(rep, out["model"])
    shutil.copyfile(ckpt.zip_path, out["policy"])
    shutil.copyfile(ckpt.vecnormalize_path, out["vecnormalize"])
    info = {
        "what": f"the {name} scenario's shipped pair: the MV-SSM {rep.parent.name} (belief node) and the PPO policy "
                f"{unit} on its belief mean (policy node)",
        "model": {"source": str(rep.relative_to(run_dir)), "config": metrics.get("config"),
                  "best_val_loss": metrics.get("best_val_loss"), "steps": metrics.get("steps"),
                  "seconds": metrics.get("seconds")},
        "policy": {"source": str(ckpt.zip_path.relative_to(run_dir)), "timesteps": ckpt.steps,
                   "wall_s_total": final.get("wall_s_total"), "steps_per_s": final.get("steps_per_s"),
                   "settings": run},
        "evaluation": {"by_missing_views": evaluation["by_k"], "request": evaluation["request"],
                       "what": "deterministic returns, random_k:K = K views dropped uniformly at random at every "
                               "step (experiments.bipedal.evaluate)",
                       "float_platform": float_platform()},
        "commands": list(commands),
    }
    write_json(out["json"], info)
    return {k: str(v) for k, v in out.items()}


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m experiments.ship", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--run-dir", type=Path, required=True, help="the protocol's run directory")
    p.add_argument("--unit", required=True, help="policy unit (RUN/policy/<unit>) trained on an MV-SSM belief")
    p.add_argument("--name", required=True, help="scenario name: models/NAME_f2c.pt, models/NAME_latent_ppo.zip")
    p.add_argument("--command", action="append", default=[], help="a command that made it (repeatable)")
    args = p.parse_args(argv)
    try:
        out = ship(args.run_dir, args.unit, args.name, args.command)
    except (FileNotFoundError, ValueError) as e:
        raise SystemExit(f"error: {e}") from None
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
