"""Natively batched larynx environments (one compiled, parallel step for many envs).

``LarynxVectorEnv`` is a ``gymnasium.vector.VectorEnv``; ``larynx_env.vector.sb3.LarynxVecEnv``
adapts it to Stable-Baselines3 (needs the ``train`` extra).
"""
from .env import LarynxVectorEnv
from .kernel import set_threads

__all__ = ["LarynxVectorEnv", "set_threads"]
