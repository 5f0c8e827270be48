#!/usr/bin/env python
"""Environment throughput: env-steps per second of the ways to run many larynx envs.

    python scripts/bench_env.py [--env Larynx/PitchTarget-v0] [--num-envs 1,8,64,256]
                                [--seconds 2] [--json F]

Modes (random actions, 10 ms control period, observation features included):

* ``single``    one ``LarynxEnv`` (``gym.make``) stepped in a Python loop (the reference)
* ``sync``      ``gymnasium.vector.SyncVectorEnv`` of ``num_envs`` envs
* ``subproc``   2 worker processes, each stepping its half of the envs (a SyncVectorEnv)
                and sending observations, rewards, flags and infos back through a pipe
* ``native-1t`` ``larynx_env.vector.LarynxVectorEnv``, numba kernel on 1 thread
* ``native-2t`` the same on 2 threads

Each number is the best of 3 runs sharing ``--seconds``. Also the single env's reset time after the first (the cached warm-up). Prints a table
with the ratio of each mode to ``single``; ``--json F`` writes
``{"rows": [{"mode", "num_envs", "steps_per_s", "ratio_to_single"}], "reset_ms": ...}``.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

MODES = ("single", "sync", "subproc", "native-1t", "native-2t")


REPEATS = 3


def _timed(step, seconds: float, per_call: int) -> float:
    """env-steps per second of repeated ``step()`` calls: the best of ``REPEATS`` runs of
    about ``seconds / REPEATS`` each (the machine's other load only ever slows a run down)."""
    for _ in range(3):
        step()
    best = 0.0
    for _ in range(REPEATS):
        n = 0
        t0 = time.perf_counter()
        while True:
            step()
            n += 1
            dt = time.perf_counter() - t0
            if dt >= seconds / REPEATS and n >= 5:
                best = max(best, n * per_call / dt)
                break
    return best


def bench_single(env_id: str, seconds: float, rng) -> tuple[float, float]:
    import gymnasium as gym
    env = gym.make(env_id)
    env.reset(seed=0)
    shape = env.action_space.shape

    def step():
        _, _, term, trunc, _ = env.step(rng.uniform(0, 1, shape).astype(np.float32))
        if term or trunc:
            env.reset()
    sps = _timed(step, seconds, 1)
    t0 = time.perf_counter()
    for k in range(20):
        env.reset(seed=k)
    reset_ms = (time.perf_counter() - t0) / 20 * 1e3
    env.close()
    return sps, reset_ms


def bench_sync(env_id: str, n: int, seconds: float, rng) -> float:
    import gymnasium as gym
    venv = gym.vector.SyncVectorEnv([lambda: gym.make(env_id) for _ in range(n)])
    venv.reset(seed=0)
    shape = venv.action_space.shape
    sps = _timed(lambda: venv.step(rng.uniform(0, 1, shape).astype(np.float32)), seconds, n)
    venv.close()
    return sps


def _worker(conn, env_id: str, n: int, seed: int):
    import gymnasium as gym
    import larynx_env.envs  # noqa: F401
    venv = gym.vector.SyncVectorEnv([lambda: gym.make(env_id) for _ in range(n)])
    venv.reset(seed=seed)
    conn.send(venv.single_action_space.shape)
    while True:
        msg = conn.recv()
        if msg is None:
            break
        conn.send(venv.step(msg))
    venv.close()


def bench_subproc(env_id: str, n: int, seconds: float, rng, workers: int = 2) -> float:
    ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
    w = min(workers, n)
    sizes = [len(a) for a in np.array_split(np.arange(n), w)]
    pipes, procs = [], []
    for k, m in enumerate(sizes):
        a, b = ctx.Pipe()
        p = ctx.Process(target=_worker, args=(b, env_id, m, 1000 * k), daemon=True)
        p.start()
        pipes.append(a)
        procs.append(p)
    shape = pipes[0].recv()
    for c in pipes[1:]:
        c.recv()

    def step():
        for c, m in zip(pipes, sizes):
            c.send(rng.uniform(0, 1, (m,) + tuple(shape)).astype(np.float32))
        for c in pipes:
            c.recv()
    sps = _timed(step, seconds, n)
    for c in pipes:
        c.send(None)
    for p in procs:
        p.join(timeout=10)
    return sps


def bench_native(env_id: str, n: int, threads: int, seconds: float, rng) -> float:
    from larynx_env.vector import LarynxVectorEnv
    venv = LarynxVectorEnv(env_id, n, threads=threads)
    venv.reset(seed=0)
    shape = venv.action_space.shape
    sps = _timed(lambda: venv.step(rng.uniform(0, 1, shape).astype(np.float32)), seconds, n)
    venv.close()
    return sps


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="Larynx/PitchTarget-v0")
    p.add_argument("--num-envs", default="1,8,64,256", help="comma-separated numbers of envs")
    p.add_argument("--modes", default=",".join(MODES), help=f"comma-separated subset of {MODES}")
    p.add_argument("--seconds", type=float, default=3.0, help="measuring time per configuration (3 runs)")
    p.add_argument("--json", help="write the numbers as JSON")
    args = p.parse_args(argv)
    try:
        sizes = [int(x) for x in args.num_envs.split(",")]
    except ValueError:
        p.error(f"--num-envs: expected comma-separated integers, got {args.num_envs!r}")
    if any(s < 1 for s in sizes):
        p.error("--num-envs: every number must be >= 1")
    modes = [m.strip() for m in args.modes.split(",")]
    bad = [m for m in modes if m not in MODES]
    if bad:
        p.error(f"--modes: unknown {bad}; valid: {MODES}")
    import larynx_env.envs  # noqa: F401
    from larynx_env.envs import ENV_IDS
    if args.env not in ENV_IDS:
        p.error(f"--env: unknown {args.env!r}; valid: {', '.join(ENV_IDS)}")

    rng = np.random.default_rng(0)
    single, reset_ms = bench_single(args.env, args.seconds, rng)
    rows = []
    for n in sizes:
        for mode in modes:
            if mode == "single":
                sps = single
            elif mode == "sync":
                sps = bench_sync(args.env, n, args.seconds, rng)
            elif mode == "subproc":
                sps = bench_subproc(args.env, n, args.seconds, rng)
            else:
                sps = bench_native(args.env, n, 1 if mode == "native-1t" else 2, args.seconds, rng)
            rows.append({"mode": mode, "num_envs": n, "steps_per_s": round(sps, 1),
                         "ratio_to_single": round(sps / single, 3)})
            print(f"{mode:>10} {n:>5} envs: {sps:9.0f} steps/s  ({sps / single:5.2f} x single)", flush=True)

    print(f"\n{args.env}: env-steps per second (random actions, 10 ms steps)")
    print(f"single-env reset after the first: {reset_ms:.2f} ms")
    head = f"{'num_envs':>8} " + " ".join(f"{m:>17}" for m in modes)
    print(head)
    print("-" * len(head))
    for n in sizes:
        cells = []
        for m in modes:
            r = next(r for r in rows if r["mode"] == m and r["num_envs"] == n)
            cells.append(f"{r['steps_per_s']:8.0f} ({r['ratio_to_single']:5.2f}x)")
        print(f"{n:>8} " + " ".join(f"{c:>17}" for c in cells))
    by = {(r["mode"], r["num_envs"]): r["steps_per_s"] for r in rows}
    if ("native-2t", 64) in by:
        print(f"\nnative-2t at 64 envs: {by[('native-2t', 64)] / single:.2f} x single (goal >= 3)", end="")
        if ("subproc", 64) in by:
            print(f", {by[('native-2t', 64)] / by[('subproc', 64)]:.2f} x subproc (goal >= 1.5)")
        else:
            print()
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"env": args.env, "reset_ms": round(reset_ms, 3),
                                               "single_steps_per_s": round(single, 1), "rows": rows}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
