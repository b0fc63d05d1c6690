"""Time one Adam iteration of F2C (and CMC, MVTCAE) against the number of views V.

Setting (issue: f2c_core benchmarks): 1 thread, batch 512, H = 8, latent 24, 4-dim actions.
  --split   24 input dims split evenly into V views (V = 1 .. 24)
  --dup     the 5 Bipedal views (5, 5, 2, 2 binary, 10) duplicated up to V views (V = 5 .. 50)
Prints a table of medians over --repeats iterations (after warm-up), fits ms = a + b V by least
squares for F2C, and saves a plot to bench/out/train_step.png. CMC is timed while an iteration stays
under --cmc-limit ms, to show its quadratic growth (paper Fig. 4).

    python bench/bench_train_step.py                      # full table (~5 min here)
    python bench/bench_train_step.py --views 5 24 --repeats 10
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from f2c_core.allocator import keep_freed_memory
from f2c_core.cmc import CMC
from f2c_core.mvssm import MVSSM, ModelConfig
from f2c_core.objectives import Coefficients, MVSSMObjective
from f2c_core.train import compile_loss
from f2c_core.views import ViewSpec

BIPEDAL = [("angles", 5, "real"), ("angular_speeds", 5, "real"), ("hull_velocity", 2, "real"),
           ("contacts", 2, "binary"), ("lidar", 10, "real")]


def split_views(V: int, total: int = 24) -> list[ViewSpec]:
    sizes = [total // V + (1 if i < total % V else 0) for i in range(V)]
    return [ViewSpec(f"v{i}", "real", size=s) for i, s in enumerate(sizes)]


def dup_views(V: int) -> list[ViewSpec]:
    return [ViewSpec(f"{BIPEDAL[i % 5][0]}_{i // 5}", BIPEDAL[i % 5][2], size=BIPEDAL[i % 5][1]) for i in range(V)]


def make_batch(model, H: int, B: int, A: int, seed: int = 0) -> dict:
    g = torch.Generator().manual_seed(seed)
    vec, _ = model.pack_views({}, (H, B)) if isinstance(model, MVSSM) else (torch.zeros(H, B, len(model.views),
                                                                                       model.d_max), None)
    vec.normal_(generator=g)
    for i, v in enumerate(model.views):
        if v.kind == "binary":
            vec[..., i, :] = (vec[..., i, :] > 0).float()
        vec[..., i, v.size:] = 0
    ones = torch.ones(H, B, len(model.views))
    return {"vec": vec, "images": [], "prev_action": torch.randn(H, B, A, generator=g), "mask": ones,
            "target_mask": ones}


def time_method(method: str, views: list[ViewSpec], repeats: int, mode: str = "eager-fp32", H: int = 8,
                B: int = 512, A: int = 4) -> float:
    """Median ms of one Adam iteration; mode 'eager-fp32' or 'compiled-bf16' (the trainer's `fast` preset)."""
    torch.manual_seed(0)
    cfg = ModelConfig(latent_dim=24, transition="none" if method == "mvtcae" else "mlp")
    if method == "cmc":
        model = CMC(views, A, cfg)
        loss_fn = lambda b: model(b)["loss"]  # noqa: E731
    else:
        model = MVSSM(views, A, cfg)
        obj = MVSSMObjective(Coefficients.for_method(method, len(views)))
        loss_fn = lambda b: obj(model, b)["loss"]  # noqa: E731
        if mode == "compiled-bf16":
            torch._dynamo.reset()  # a fresh compile per configuration (no recompile-limit fallback to eager)
            model.set_precision("bf16")
            loss_fn = compile_loss(loss_fn, dynamic=False)
    opt = torch.optim.Adam(model.parameters(), 3e-4, fused=True)
    batch = make_batch(model, H, B, A)
    times = []
    for i in range(repeats + 3):
        t0 = time.perf_counter()
        loss = loss_fn(batch)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if i >= 3:
            times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e3)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--split", nargs="*", type=int, default=[1, 2, 3, 4, 5, 8, 12, 24], help="V values, 24 dims split")
    p.add_argument("--dup", nargs="*", type=int, default=[5, 10, 20, 30, 40, 50], help="V values, Bipedal duplicated")
    p.add_argument("--views", nargs="*", type=int, help="shortcut: only these V (split setting)")
    p.add_argument("--repeats", type=int, default=15)
    p.add_argument("--methods", nargs="*", default=["f2c", "mvtcae", "cmc"])
    p.add_argument("--modes", nargs="*", default=["eager-fp32", "compiled-bf16"],
                   help="eager-fp32 and/or compiled-bf16")
    p.add_argument("--compiled-methods", nargs="*", default=["f2c"], help="methods also timed compiled-bf16")
    p.add_argument("--cmc-limit", type=float, default=1500.0, help="stop timing CMC past this many ms")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--no-keep-freed-memory", action="store_true",
                   help="leave glibc malloc as it is (the trainer calls f2c_core.allocator.keep_freed_memory: no page "
                        "faults on each iteration's big buffers); for comparison")
    p.add_argument("--out", default=str(Path(__file__).resolve().parent / "out"))
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    if not args.no_keep_freed_memory:
        print(f"keep_freed_memory (as the trainer): {keep_freed_memory()}")
    settings = {"split": args.views if args.views else args.split, "dup": [] if args.views else args.dup}
    reference = {1: 45.7, 2: 55.9, 3: 70.9, 4: 81.6, 5: 95.0, 8: 129.1, 12: 196.0, 24: 327.2}
    results: dict[str, dict[str, dict[int, float]]] = {}
    for setting, Vs in settings.items():
        keys = [f"{m}@{mode}" for m in args.methods for mode in args.modes
                if mode == "eager-fp32" or m in args.compiled_methods]
        results[setting] = {k: {} for k in keys}
        for V in Vs:
            views = split_views(V) if setting == "split" else dup_views(V)
            for k in keys:
                m, mode = k.split("@")
                prev = results[setting][k]
                if m == "cmc" and prev and max(prev.values()) > args.cmc_limit:
                    continue
                prev[V] = time_method(m, views, args.repeats, mode)
            row = "  ".join(f"{k}={results[setting][k].get(V, float('nan')):6.1f}" for k in keys)
            ref = f"  reference={reference[V]:.1f}" if setting == "split" and V in reference else ""
            print(f"[{setting:5s}] V={V:3d}  {row} ms{ref}", flush=True)
    print("\nF2C ms/iteration, least-squares fit ms = a + b*V:")
    fits = {}
    for setting in settings:
        for mode in args.modes:
            f2c = results[setting].get(f"f2c@{mode}", {})
            if len(f2c) >= 2:
                Vs = np.array(sorted(f2c))
                ms = np.array([f2c[v] for v in Vs])
                b, a = np.polyfit(Vs, ms, 1)
                r2 = 1 - ((ms - (a + b * Vs)) ** 2).sum() / ((ms - ms.mean()) ** 2).sum()
                print(f"  {setting:5s} {mode:14s}: a = {a:.1f} ms, b = {b:.2f} ms/view, R^2 = {r2:.4f}")
                fits[f"{setting}/{mode}"] = {"a": a, "b": b, "r2": r2}
    results["fits"] = fits  # type: ignore[assignment]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "train_step.json").write_text(json.dumps(results, indent=1, default=float))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, setting in zip(axes, settings):
        for k, d in results[setting].items():
            if d:
                ax.plot(sorted(d), [d[v] for v in sorted(d)], marker="o", label=k)
        if setting == "split":
            ax.plot(sorted(reference), [reference[v] for v in sorted(reference)], "k--", label="reference impl.")
        ax.set_xlabel("number of views V")
        ax.set_ylabel("ms per Adam iteration")
        ax.set_title({"split": "24 dims split into V views", "dup": "5 Bipedal views duplicated"}[setting])
        ax.grid(alpha=0.3)
        ax.set_yscale("log")
        ax.legend(fontsize=7)
    fig.suptitle("MV-SSM training iteration, batch 512, H = 8, latent 24, 1 thread")
    fig.tight_layout()
    fig.savefig(out / "train_step.png", dpi=120)
    print(f"\nwrote {out / 'train_step.png'} and {out / 'train_step.json'}")


if __name__ == "__main__":
    main()
