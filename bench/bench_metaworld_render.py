"""Offscreen rendering speed of the Metaworld cameras (sim_bridges.metaworld.env) on this machine's OpenGL.

For each renderer (``MUJOCO_GL`` = egl, osmesa; each in its own process, since mujoco picks its OpenGL
platform at import) and 1 or 3 cameras (``corner``; ``corner``, ``corner2``, ``corner3``) at ``--size``
(84) pixels, drawn from the drawer-close-v3 scene after a reset:

* ``fast``: the env's settings (no shadows, no reflections, ``offsamples = 0``: no multisampling)
* ``default``: MuJoCo's defaults for the Metaworld model (shadows, reflections, 4x multisampling)
* ``env step``: ``env.step`` of a random action (physics + the cameras' images, ``fast``)

Prints frames/s (camera images per second), observations/s (frames/s / cameras: one multi-view observation
renders every camera once) and the CPU milliseconds per frame (all threads of the process; on a busy machine
the CPU time says what a quiet core would do). A renderer that cannot start (no ``libOSMesa``) gets a row
saying why.

    python bench/bench_metaworld_render.py --seconds 3
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RENDERERS = ("egl", "osmesa")
CAMERA_SETS = {1: ("corner",), 3: ("corner", "corner2", "corner3")}


def _gl_renderer_string(renderer) -> str:
    try:
        renderer._gl_context.make_current()
        from OpenGL import GL

        return GL.glGetString(GL.GL_RENDERER).decode()
    except Exception as e:   # noqa: BLE001 - informative only
        return f"? ({type(e).__name__})"


def _time_frames(fn, n_frames: int, seconds: float) -> tuple[float, float, int]:
    """(frames/s, CPU ms per frame, frames) of ``fn()`` (which renders ``n_frames``) repeated for ``seconds``."""
    fn()   # warm-up
    frames, t0, c0 = 0, time.perf_counter(), time.process_time()
    while time.perf_counter() - t0 < seconds:
        fn()
        frames += n_frames
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return frames / wall, 1000.0 * cpu / frames, frames


def _stepper(env):
    """A function doing one ``env.step`` of a random action (a reset every 400 steps)."""
    import numpy as np

    rng, steps = np.random.default_rng(0), [0]

    def step() -> None:
        steps[0] += 1
        if steps[0] % 400 == 0:
            env.reset()
        env.step(rng.uniform(-1, 1, 4).astype(np.float32))

    return step


def worker(size: int, seconds: float) -> list[dict]:
    sys.path.insert(0, str(ROOT))
    import mujoco

    from sim_bridges.metaworld.env import RENDER_FLAGS_OFF, MetaworldCamerasEnv, gl_backend, orient

    rows = []
    for n, cams in CAMERA_SETS.items():
        env = MetaworldCamerasEnv(cameras=cams, image_size=size)
        env.reset(seed=0)
        model, data = env.sim.model, env.sim.data
        for settings in ("fast", "default"):
            model.vis.quality.offsamples = 0 if settings == "fast" else 4
            r = mujoco.Renderer(model, size, size)
            if settings == "fast":
                for flag in RENDER_FLAGS_OFF:
                    r.scene.flags[flag] = 0
            gl = _gl_renderer_string(r)

            def frames(r=r, cams=cams, data=data, flips=env.upside_down):
                for c in cams:
                    r.update_scene(data, camera=c)
                    orient(r.render(), flips[c])

            fps, cpu_ms, count = _time_frames(frames, len(cams), seconds)
            r.close()
            rows.append(dict(renderer=gl_backend(), gl=gl, cameras=n, what=settings, fps=fps, cpu_ms=cpu_ms,
                             frames=count))
        model.vis.quality.offsamples = 0
        fps, cpu_ms, count = _time_frames(_stepper(env), len(cams), seconds)
        rows.append(dict(renderer=gl_backend(), gl=rows[-1]["gl"], cameras=n, what="env step", fps=fps,
                         cpu_ms=cpu_ms, frames=count))
        env.close()
    return rows


def run(renderer: str, size: int, seconds: float) -> list[dict]:
    env = dict(os.environ, MUJOCO_GL=renderer)
    env.pop("PYOPENGL_PLATFORM", None)
    p = subprocess.run([sys.executable, __file__, "--worker", "--size", str(size), "--seconds", str(seconds)],
                       env=env, capture_output=True, text=True, timeout=600)
    for line in p.stdout.splitlines():
        if line.startswith("ROWS "):
            return json.loads(line[5:])
    err = (p.stderr.strip().splitlines() or ["no output"])[-1]
    return [dict(renderer=renderer, gl="-", cameras=n, what=f"failed: {err[:90]}", fps=float("nan"),
                 cpu_ms=float("nan"), frames=0) for n in CAMERA_SETS]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--renderers", nargs="+", default=list(RENDERERS), choices=RENDERERS)
    ap.add_argument("--size", type=int, default=84)
    ap.add_argument("--seconds", type=float, default=3.0, help="timed seconds per row")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        print("ROWS " + json.dumps(worker(args.size, args.seconds)))
        return
    rows = [row for r in args.renderers for row in run(r, args.size, args.seconds)]
    load = os.getloadavg()[0]
    print(f"Metaworld cameras, {args.size}x{args.size}, drawer-close-v3; load average {load:.1f} on "
          f"{os.cpu_count()} CPUs")
    print("| renderer | GL_RENDERER | cameras | settings | frames/s | observations/s | CPU ms/frame |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['renderer']} | {r['gl']} | {r['cameras']} | {r['what']} | {r['fps']:.1f} | "
              f"{r['fps'] / r['cameras']:.1f} | {r['cpu_ms']:.1f} |")


if __name__ == "__main__":
    main()
