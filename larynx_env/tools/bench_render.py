"""Time of one ``render()`` (``render_mode="rgb_array"``) of each environment, and sample frames.

    python scripts/bench_render.py [--frames 50] [--png-dir DIR]

Steps each env a few times with a fixed mid-range action, then times ``--frames``
renders (median and 90th percentile, ms) and, with ``--png-dir``, saves the last frame of
each env as ``<Task>.png`` (look at them: the layout is checked by eye, not by a test).
The goal of issue 11 is at most 20 ms per frame.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from larynx_env import ENV_IDS


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--frames", type=int, default=50, help="renders timed per env")
    p.add_argument("--png-dir", help="save each env's last frame as <Task>.png here")
    args = p.parse_args(argv)
    if args.frames < 1:
        p.error("--frames: expected an integer >= 1")
    import gymnasium as gym

    out = Path(args.png_dir) if args.png_dir else None
    if out:
        out.mkdir(parents=True, exist_ok=True)
    print(f"{'env':>28} {'median ms':>10} {'p90 ms':>8}")
    worst = 0.0
    for env_id in ENV_IDS:
        env = gym.make(env_id, render_mode="rgb_array")
        env.reset(seed=0)
        a = np.full(env.action_space.shape, 0.4, dtype=np.float32)
        for _ in range(6):
            env.step(a)
        env.render()                                   # the first frame builds the cached background
        times = []
        for _ in range(args.frames):
            t = time.perf_counter()
            frame = env.render()
            times.append(time.perf_counter() - t)
        med, p90 = 1e3 * float(np.median(times)), 1e3 * float(np.percentile(times, 90))
        worst = max(worst, med)
        print(f"{env_id:>28} {med:10.2f} {p90:8.2f}")
        if out:
            from PIL import Image
            Image.fromarray(frame).save(out / f"{env_id.split('/')[1].rsplit('-v', 1)[0]}.png")
        env.close()
    print(f"slowest median: {worst:.2f} ms per frame (goal <= 20 ms)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
