"""Gymnasium environments of larynx-env, registered as ``Larynx/<Task>-v0``."""
from __future__ import annotations

import gymnasium as gym

from .config import EnvConfig, env_args_from_config, load_yaml, make_from_config
from .larynx import LarynxEnv
from .tasks import TASKS, make_task

ENV_IDS = tuple(f"Larynx/{name}-v0" for name in TASKS)


def register_envs() -> None:
    """Register every task (idempotent)."""
    for name in TASKS:
        env_id = f"Larynx/{name}-v0"
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point="larynx_env.envs.larynx:LarynxEnv", kwargs={"task": name})


register_envs()

__all__ = ["LarynxEnv", "EnvConfig", "ENV_IDS", "TASKS", "make_task", "register_envs", "make_from_config",
           "env_args_from_config", "load_yaml"]
