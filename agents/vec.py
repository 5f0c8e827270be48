"""The environments of a training run: one env's thunk and the SB3 ``VecEnv`` of a config.

Stable-Baselines3 is imported where a ``VecEnv`` is built (the ``train`` extra), so that
this module, and the modules that import it, load without torch.
"""
from __future__ import annotations

import platform

import numpy as np

from larynx_env.envs.config import gym_make_kwargs

__all__ = ["VEC_MODES", "make_env_fn", "make_vec"]

#: how the envs of a run are stepped: SB3's DummyVecEnv or SubprocVecEnv, or the natively
#: batched larynx_env.vector.sb3.LarynxVecEnv
VEC_MODES = ("dummy", "subproc", "native")


def make_env_fn(env_id: str, env_cfg: dict, task_cfg: dict, seed: int, rank: int, monitor: bool = True):
    """A thunk building one env: ``RescaleAction`` to [-1, 1], ``Monitor``, seeded ``seed + rank``."""
    def _init():
        import gymnasium as gym
        from gymnasium.wrappers import RescaleAction
        from stable_baselines3.common.monitor import Monitor
        env = gym.make(env_id, task_options=task_cfg or None, **gym_make_kwargs(env_id, env_cfg))
        n = env.action_space.shape[0]
        env = RescaleAction(env, np.full(n, -1.0, np.float32), np.full(n, 1.0, np.float32))
        if monitor:
            env = Monitor(env)
        env.reset(seed=seed + rank)
        env.action_space.seed(seed + rank)
        return env
    return _init


def make_vec(cfg: dict, n_envs: int, seed: int, vec: str, monitor: bool = True):
    """The SB3 ``VecEnv`` of ``n_envs`` envs of ``cfg`` (``vec`` one of :data:`VEC_MODES`)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv
    if vec not in VEC_MODES:
        raise ValueError(f"vec: expected one of {VEC_MODES}, got {vec!r}")
    if vec == "native":
        from stable_baselines3.common.vec_env import VecMonitor
        from larynx_env.vector.sb3 import LarynxVecEnv  # optional: stable_baselines3
        return VecMonitor(LarynxVecEnv(cfg["env_id"], n_envs, seed=seed, rescale_actions=True,
                                       task_options=cfg["task"] or None, **cfg["env"]))
    fns = [make_env_fn(cfg["env_id"], cfg["env"], cfg["task"], seed, i, monitor) for i in range(n_envs)]
    if vec == "subproc" and n_envs > 1:
        return SubprocVecEnv(fns, start_method="fork" if platform.system() == "Linux" else "spawn")
    return DummyVecEnv(fns)


# ----------------------------------------------------------------------------- checkpoints
