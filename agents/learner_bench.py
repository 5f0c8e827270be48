"""A learner's throughput with each vector env: SB3 PPO env-steps per second, side by side.

The env-only benchmark (``scripts/bench_env.py``) times the env alone; beside a learner the
env shares the process with torch (its OpenMP threads) and the machine with other work.
:func:`ppo_rate` times ``PPO.learn`` (rollouts and updates) over one vector env in a fresh
process; :func:`side_by_side` runs the vector envs in alternating rounds, optionally with
CPU-bound competitor processes beside them, so that the ratios of the rounds are what a
loaded machine shows (needs the ``train`` extra).
"""
from __future__ import annotations

import json
import multiprocessing as mp
import os
import subprocess
import sys
import time

from .vec import make_vec

#: vector envs compared: SB3's ``DummyVecEnv`` (sequential, as ``gymnasium.vector.SyncVectorEnv``)
#: and the batched ``LarynxVectorEnv`` through ``larynx_env.vector.sb3.LarynxVecEnv``
VECS = ("dummy", "native")


def parse_config(name: str) -> tuple[str, int | str | None]:
    """``(vec, threads)`` of a configuration name: ``dummy``, ``native`` (the batched env's
    default thread policy), ``native-<k>t`` (``k`` threads, fixed) or ``native-adaptive``."""
    vec, _, mode = str(name).partition("-")
    if vec == "dummy" and not mode:
        return "dummy", None
    if vec == "native":
        if not mode:
            return "native", None
        if mode == "adaptive":
            return "native", "adaptive"
        if mode.endswith("t") and mode[:-1].isdigit() and int(mode[:-1]) >= 1:
            return "native", int(mode[:-1])
    raise ValueError(f"config: expected dummy, native, native-<k>t (k >= 1) or native-adaptive, got {name!r}")


def ppo_rate(env_id: str, vec: str, n_envs: int = 8, steps: int = 4096, seed: int = 0,
             torch_threads: int | None = None, threads: int | str | None = None) -> dict:
    """Env-steps per second of ``PPO.learn(steps)`` (``n_steps`` 64 per env, 4 epochs of
    minibatches of 128) over ``n_envs`` envs of ``env_id`` in vector env ``vec``
    (``threads``: the batched env's ``threads`` argument; ``None``: its default).

    Returns the rate (wall clock and process CPU time), the wall time spent in the vector
    env's steps (``env_s``, of ``wall_s``), torch's thread count before the env was built
    and after learning, and the batched env's numba thread count at the end and the
    counts its steps used.
    """
    import torch
    from stable_baselines3 import PPO
    if torch_threads is not None:
        torch.set_num_threads(int(torch_threads))
    torch_before = torch.get_num_threads()
    cfg = {"env_id": env_id, "env": {} if threads is None else {"threads": threads}, "task": {}}
    venv = make_vec(cfg, n_envs, seed, vec, monitor=False)
    native = getattr(getattr(venv, "venv", None), "venv", None)    # VecMonitor -> LarynxVecEnv -> LarynxVectorEnv
    used: set = set()
    spent = [0.0]
    step_wait = venv.step_wait

    def timed_step_wait():
        t = time.perf_counter()
        out = step_wait()
        spent[0] += time.perf_counter() - t
        if native is not None:
            used.add(native.threads)
        return out

    venv.step_wait = timed_step_wait
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=128, n_epochs=4, seed=seed, device="cpu", verbose=0)
    model.learn(n_envs * 64)                       # warm-up: compiled code, caches, first update
    spent[0] = 0.0
    used.clear()
    t0, c0 = time.perf_counter(), time.process_time()
    model.learn(steps, reset_num_timesteps=False)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    out = {"vec": vec, "threads": threads, "env_id": env_id, "n_envs": n_envs, "steps": steps,
           "steps_per_s": steps / wall, "steps_per_cpu_s": steps / cpu, "wall_s": wall, "env_s": spent[0],
           "torch_threads_before": torch_before, "torch_threads_after": torch.get_num_threads(),
           "numba_threads": getattr(native, "threads", None), "numba_threads_used": sorted(used)}
    venv.close()
    return out


_CHILD = """
import json, sys
from agents.learner_bench import ppo_rate
print(json.dumps(ppo_rate(*json.loads(sys.argv[1]))))
"""


def run_isolated(env_id: str, vec: str, n_envs: int, steps: int, seed: int = 0, root=None,
                 torch_threads: int | None = None, env_vars: dict | None = None,
                 threads: int | str | None = None) -> dict:
    """:func:`ppo_rate` in a fresh Python process (``root``: another checkout's package first)."""
    env = dict(os.environ, **(env_vars or {}))
    if root is not None:
        env["PYTHONPATH"] = str(root) + os.pathsep + env.get("PYTHONPATH", "")
    args = json.dumps([env_id, vec, n_envs, steps, seed, torch_threads] + ([threads] if threads is not None else []))
    out = subprocess.run([sys.executable, "-c", _CHILD, args], env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"{vec}: the benchmark process failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _busy(parent: int) -> None:
    """A CPU-bound competitor; it ends when its parent ``parent`` does (even if killed)."""
    n = 0
    while True:
        n += 1
        if n % 10_000_000 == 0 and os.getppid() != parent:
            return


def side_by_side(env_id: str, configs: dict, n_envs: int = 8, steps: int = 4096, rounds: int = 3,
                 competitors: int = 1, torch_threads: int | None = None, env_vars: dict | None = None,
                 progress=None) -> dict:
    """Each of ``configs`` (name -> (config name of :func:`parse_config`, root or None))
    once per round, in turn, with ``competitors`` busy processes running throughout;
    ``{name: [result per round]}`` (``progress(round, name, result)`` is called after each run).

    Rounds alternate the order (ABAB then BABA) so that a drift of the machine's load
    affects every configuration alike; compare the per-round ratios.
    """
    ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
    procs = [ctx.Process(target=_busy, args=(os.getpid(),), daemon=True) for _ in range(competitors)]
    for p in procs:
        p.start()
    results: dict = {name: [] for name in configs}
    try:
        names = list(configs)
        for r in range(rounds):
            for name in (names if r % 2 == 0 else names[::-1]):
                config, root = configs[name]
                vec, threads = parse_config(config)
                results[name].append(run_isolated(env_id, vec, n_envs, steps, seed=r, root=root,
                                                  torch_threads=torch_threads, env_vars=env_vars,
                                                  threads=threads))
                if progress is not None:
                    progress(r, name, results[name][-1])
    finally:
        for p in procs:
            p.terminate()
            p.join()
    return results
