"""Latency of ONE belief step (Eq. 11) at batch 1: torch ``MVSSM.step`` vs ``NumpyBeliefFilter.step``.

Builds the Bipedal Walker 5-view spec (angles 5, angular_speeds 5, hull_velocity 2, contacts 2 binary,
lidar 10; latent 24, action 4, default ModelConfig) and, for larger V, the same 5 views duplicated up to
V views. Everything runs on one thread. Prints p50/p99 in microseconds over ``--repeats`` timed steps
(after a warm-up) and saves a plot to bench/out/belief_step.png.

    python bench/bench_belief_step.py --views 5 50 --repeats 3000
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # before numpy / torch load their BLAS

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from f2c_core.fast_step import NumpyBeliefFilter  # noqa: E402
from f2c_core.mvssm import MVSSM, ModelConfig  # noqa: E402
from f2c_core.views import ViewSpec  # noqa: E402

BIPEDAL = [("angles", "real", 5), ("angular_speeds", "real", 5), ("hull_velocity", "real", 2),
           ("contacts", "binary", 2), ("lidar", "real", 10)]
ACTION_DIM = 4
TARGET_P50_US = {5: 50.0, 50: 200.0}
WARMUP = 300
POOL = 64          # distinct random inputs cycled through the timed steps
RESET_EVERY = 1000  # episode length: a reset (N(0, I) prior) every this many steps


def bipedal_views(n: int) -> list[ViewSpec]:
    """The Bipedal 5-view spec, duplicated (names suffixed) up to ``n`` views."""
    views = []
    for i in range(n):
        name, kind, size = BIPEDAL[i % len(BIPEDAL)]
        suffix = "" if i < len(BIPEDAL) else f"_{i // len(BIPEDAL)}"
        views.append(ViewSpec(name + suffix, kind, size=size))
    return views


def build_model(n_views: int, transition: str, seed: int = 0) -> MVSSM:
    torch.manual_seed(seed)
    model = MVSSM(bipedal_views(n_views), ACTION_DIM, ModelConfig(transition=transition)).eval()
    V, d = len(model.vector_views), model.d_max
    mean, std = 0.1 * torch.randn(V, d), 0.5 + torch.rand(V, d)
    for i, v in enumerate(model.vector_views):
        if v.kind == "binary":
            mean[i], std[i] = 0.0, 1.0
    model.set_normalization(mean, std)
    return model


def time_steps(step: Callable[[int], object], reset: Callable[[], object], repeats: int) -> np.ndarray:
    """Per-call latency in microseconds of ``step(i)`` for i in range(repeats), after a warm-up."""
    for i in range(WARMUP):
        step(i)
    reset()
    out = np.empty(repeats)
    clock = time.perf_counter_ns
    for i in range(repeats):
        if i % RESET_EVERY == 0:
            reset()
        t0 = clock()
        step(i)
        out[i] = clock() - t0
    return out / 1e3


def bench_one(n_views: int, transition: str, repeats: int) -> dict[str, np.ndarray]:
    model = build_model(n_views, transition)
    filt = NumpyBeliefFilter.from_model(model)
    V, d = len(model.vector_views), model.d_max
    g = torch.Generator().manual_seed(1)
    vec_t = torch.randn(POOL, 1, V, d, generator=g) * model.dim_mask.view(1, 1, V, d)
    act_t = torch.randn(POOL, 1, ACTION_DIM, generator=g)
    mask_t = torch.ones(POOL, 1, V)
    vec_n, act_n, mask_n = vec_t.numpy(), act_t.numpy(), mask_t.numpy().astype(bool)
    obs = [{v.name: vec_n[k, 0, i, : v.size] for i, v in enumerate(model.vector_views)} for k in range(POOL)]

    # agreement check on a short episode before timing
    belief = None
    err = 0.0
    with torch.inference_mode():
        filt.reset()
        for k in range(POOL):
            belief = model.step(belief, act_t[k], vec_t[k], mask=mask_t[k])
            mu, lv = filt.step(act_n[k, 0], vec_n[k, 0], mask_n[k, 0])
            err = max(err, float(np.abs(mu - belief.mean[0].numpy()).max()),
                      float(np.abs(lv - belief.logvar[0].numpy()).max()))
    print(f"V={n_views:3d} {transition}: max |numpy - torch| over {POOL} steps = {err:.2e}")

    state: dict[str, object] = {"belief": None}

    def torch_step(i: int) -> None:
        k = i % POOL
        state["belief"] = model.step(state["belief"], act_t[k], vec_t[k], mask=mask_t[k])

    def torch_reset() -> None:
        state["belief"] = None

    def numpy_step(i: int) -> None:
        k = i % POOL
        filt.step(act_n[k, 0], vec_n[k, 0], mask_n[k, 0])

    def numpy_pack_step(i: int) -> None:
        k = i % POOL
        vec, mask = filt.pack(obs[k])
        filt.step(act_n[k, 0], vec, mask)

    res = {}
    with torch.inference_mode():
        res["torch MVSSM.step"] = time_steps(torch_step, torch_reset, repeats)
    res["numpy step"] = time_steps(numpy_step, filt.reset, repeats)
    res["numpy pack+step"] = time_steps(numpy_pack_step, filt.reset, repeats)
    return res


def layer_variants(n_views: int, hidden: int = 64, number: int = 5000) -> dict[str, float]:
    """Mean us per call of one stacked per-view layer [V, 1, h+1] x [V, h+1, h] (bias folded in), three ways:
    stacked ``np.matmul`` (what NumpyBeliefFilter uses), ``np.einsum`` and, for V <= 10, one block-diagonal
    [1, V (h+1)] x [V (h+1), V h] matmul."""
    import timeit

    rng = np.random.default_rng(0)
    x = rng.standard_normal((n_views, 1, hidden + 1)).astype(np.float32)
    w = rng.standard_normal((n_views, hidden + 1, hidden)).astype(np.float32)
    out = np.ones((n_views, 1, hidden + 1), np.float32)[..., :hidden]
    x2, out2 = x[:, 0], out[:, 0]
    cands: dict[str, Callable[[], object]] = {
        "stacked np.matmul": lambda: np.matmul(x, w, out=out),
        "np.einsum": lambda: np.einsum("vi,vio->vo", x2, w, out=out2),
    }
    if n_views <= 10:
        blk = np.zeros((n_views * (hidden + 1), n_views * hidden), np.float32)
        for v in range(n_views):
            blk[v * (hidden + 1):(v + 1) * (hidden + 1), v * hidden:(v + 1) * hidden] = w[v]
        xf, of = x.reshape(-1), np.empty(n_views * hidden, np.float32)
        cands["block-diagonal np.dot"] = lambda: np.dot(xf, blk, out=of)
    return {k: min(timeit.repeat(f, number=number, repeat=3)) / number * 1e6 for k, f in cands.items()}


def plot(results: dict[int, dict[str, np.ndarray]], path: Path, transition: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(next(iter(results.values())))
    vs = list(results)
    x = np.arange(len(vs))
    width = 0.8 / len(names)
    fig, ax = plt.subplots(figsize=(7, 4))
    for j, name in enumerate(names):
        p50 = np.array([np.percentile(results[v][name], 50) for v in vs])
        p99 = np.array([np.percentile(results[v][name], 99) for v in vs])
        pos = x + (j - (len(names) - 1) / 2) * width
        ax.bar(pos, p50, width, label=f"{name} (p50; whisker p99)")
        ax.errorbar(pos, p50, yerr=[np.zeros_like(p50), p99 - p50], fmt="none", ecolor="k", capsize=3)
    for i, v in enumerate(vs):
        if v in TARGET_P50_US:
            ax.hlines(TARGET_P50_US[v], i - 0.45, i + 0.45, colors="r", linestyles="--",
                      label="p50 target" if i == 0 else None)
    ax.set_xticks(x, [f"V = {v}" for v in vs])
    ax.set_yscale("log")
    ax.set_ylabel("latency per belief step [us]")
    ax.set_title(f"One belief step (Eq. 11), batch 1, 1 thread, transition={transition}")
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--views", type=int, nargs="+", default=[5, 50], help="numbers of views V")
    ap.add_argument("--repeats", type=int, default=3000, help="timed steps per method (>= 2000 advised)")
    ap.add_argument("--transition", choices=["mlp", "gru", "none"], default="mlp",
                    help="prior r^0 (default: ModelConfig's default, mlp)")
    ap.add_argument("--layer-variants", action="store_true",
                    help="also time the alternatives for one stacked per-view layer (matmul, einsum, block-diag)")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "belief_step.png")
    args = ap.parse_args(argv)
    if args.repeats < 2000:
        print(f"note: --repeats {args.repeats} < 2000, p99 is noisy", file=sys.stderr)
    torch.set_num_threads(1)

    results = {v: bench_one(v, args.transition, args.repeats) for v in args.views}
    print()
    print(f"one belief step, batch 1, 1 thread, transition={args.transition}, {args.repeats} timed steps, "
          f"numpy {np.__version__}, torch {torch.__version__}")
    header = f"{'V':>4}  {'method':<18} {'p50 [us]':>9} {'p99 [us]':>9} {'mean [us]':>9}  target p50"
    print(header)
    print("-" * len(header))
    for v, res in results.items():
        for name, t in res.items():
            target = TARGET_P50_US.get(v)
            mark = ""
            if target is not None and name.startswith("numpy step"):
                mark = f"<= {target:.0f}: " + ("ok" if np.percentile(t, 50) <= target else "MISSED")
            print(f"{v:>4}  {name:<18} {np.percentile(t, 50):9.1f} {np.percentile(t, 99):9.1f} "
                  f"{t.mean():9.1f}  {mark}")
        speedup = np.percentile(res["torch MVSSM.step"], 50) / np.percentile(res["numpy step"], 50)
        print(f"{v:>4}  speed-up (p50, torch / numpy step): {speedup:.1f}x")
    if args.layer_variants:
        print()
        print("one stacked per-view hidden layer [V, 1, 65] x [V, 65, 64], mean us per call:")
        for v in args.views:
            for name, us in layer_variants(v).items():
                print(f"{v:>4}  {name:<22} {us:7.2f}")
    plot(results, args.out, args.transition)
    print(f"plot: {args.out}")


if __name__ == "__main__":
    main()
