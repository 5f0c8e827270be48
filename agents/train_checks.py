"""Checks of a training config before a run directory is touched (see :mod:`agents.training`).

Every value of the ``train:`` section is checked against its type and valid range
(:func:`check_train`), every hyperparameter against the SB3 algorithm's arguments and,
for the common ones, their ranges (:data:`HYPERPARAM_RANGES`), the policy against the
algorithm's policy names, and the evaluation baselines against the non-learned agents
(and, with an env, whether each applies to it). Each refusal is one
:class:`ConfigError` naming the parameter and its valid values.
"""
from __future__ import annotations

import inspect
import math

import numpy as np

from larynx_env.presets import ACTIVATION_SETS

from .registry import agent_classes, make_agent

#: largest training seed: the training envs are seeded seed + rank, the evaluation env
#: seed + 10000, and NumPy seeds must be < 2**32
SEED_OFFSET = 10_000
MAX_SEED = 2**32 - 1 - SEED_OFFSET - 4096

#: hyperparameters with a checked range: name -> (kind, low, high, low open, high open);
#: kind "int" or "float" (a float may also be a "lin_<x>" schedule, see agents.training)
HYPERPARAM_RANGES = {
    "learning_rate": ("float", 0.0, math.inf, True, True),
    "n_steps": ("int", 1, math.inf, False, True),
    "batch_size": ("int", 2, math.inf, False, True),
    "n_epochs": ("int", 1, math.inf, False, True),
    "gamma": ("float", 0.0, 1.0, True, False),
    "gae_lambda": ("float", 0.0, 1.0, False, False),
    "clip_range": ("float", 0.0, math.inf, True, True),
    "vf_coef": ("float", 0.0, math.inf, False, True),
    "max_grad_norm": ("float", 0.0, math.inf, True, True),
    "buffer_size": ("int", 1, math.inf, False, True),
    "learning_starts": ("int", 0, math.inf, False, True),
    "tau": ("float", 0.0, 1.0, True, False),
    "gradient_steps": ("int", -1, math.inf, False, True),
    "target_update_interval": ("int", 1, math.inf, False, True),
}


class ConfigError(ValueError):
    """A training config value is invalid (the message names it and its valid range)."""


def _is_int(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, np.integer))


def _is_number(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float, np.integer, np.floating)) and math.isfinite(v)


def _interval(lo, hi, lo_open, hi_open) -> str:
    hi_s = "inf)" if hi == math.inf else f"{hi:g}{')' if hi_open else ']'}"
    return f"{'(' if lo_open else '['}{lo:g}, {hi_s}"


def _int_at_least(train: dict, key: str, low: int) -> None:
    v = train[key]
    if not _is_int(v) or v < low:
        raise ConfigError(f"train.{key}: must be an integer >= {low}, got {v!r}")


def check_train(train: dict) -> None:
    """Check the types and ranges of a ``train:`` section (defaults filled in); raise :class:`ConfigError`."""
    for key in ("total_timesteps", "n_envs", "eval_freq", "eval_episodes", "final_eval_episodes"):
        _int_at_least(train, key, 1)
    _int_at_least(train, "checkpoint_freq", 0)
    if train["n_envs"] > 4096:
        raise ConfigError(f"train.n_envs: must be an integer in [1, 4096], got {train['n_envs']!r}")
    seed = train["seed"]
    if not _is_int(seed) or not 0 <= seed <= MAX_SEED:
        raise ConfigError(f"train.seed: must be an integer in [0, {MAX_SEED}], got {seed!r}")
    for key in ("normalize_obs", "normalize_reward"):
        if not isinstance(train[key], bool):
            raise ConfigError(f"train.{key}: expected true or false, got {train[key]!r}")
    if not isinstance(train["policy"], str) or not train["policy"]:
        raise ConfigError(f"train.policy: expected a policy name such as MlpPolicy, got {train['policy']!r}")
    for key in ("policy_kwargs", "hyperparams"):
        if not isinstance(train[key] or {}, dict):
            raise ConfigError(f"train.{key}: expected a mapping, got {train[key]!r}")
    check_hyperparam_values(train["hyperparams"] or {})
    check_baseline_names(train["baselines"])


def check_hyperparam_values(hyperparams: dict) -> None:
    """The ranges of :data:`HYPERPARAM_RANGES` (schedules ``"lin_<x>"`` are checked by ``sb3_hyperparams``)."""
    for key, v in hyperparams.items():
        spec = HYPERPARAM_RANGES.get(key)
        if spec is None or (isinstance(v, str) and v.startswith("lin_")):
            continue
        kind, lo, hi, lo_open, hi_open = spec
        ok = _is_int(v) if kind == "int" else _is_number(v)
        if ok:
            ok = (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
        if not ok:
            what = "an integer" if kind == "int" else "a number"
            raise ConfigError(f"train.hyperparams.{key}: must be {what} in {_interval(lo, hi, lo_open, hi_open)}, "
                              f"got {v!r}")


def check_algorithm(algo_cls, train: dict) -> None:
    """The policy name and the hyperparameter names against the SB3 algorithm ``algo_cls``."""
    names = sorted(getattr(algo_cls, "policy_aliases", {}) or {})
    if names and train["policy"] not in names:
        raise ConfigError(f"train.policy: unknown {train['policy']!r} for {algo_cls.__name__}; valid: "
                          f"{', '.join(names)}")
    params = inspect.signature(algo_cls.__init__).parameters
    fixed = {"self", "policy", "env", "seed", "device", "verbose", "tensorboard_log", "policy_kwargs",
             "_init_setup_model"}
    valid = sorted(k for k in params if k not in fixed)
    bad = [k for k in (train["hyperparams"] or {}) if k not in valid]
    if bad:
        raise ConfigError(f"train.hyperparams: unknown key(s) {bad} for {algo_cls.__name__}; valid: {valid}")


def check_baseline_names(baselines) -> None:
    """Every evaluation baseline names a non-learned agent (``constant:<set>`` a known set)."""
    if isinstance(baselines, str) or not isinstance(baselines, (list, tuple)):
        raise ConfigError(f"train.baselines: expected a list of agent names, got {baselines!r}")
    classes = agent_classes()
    for name in baselines:
        base, _, arg = str(name).partition(":")
        if not isinstance(name, str) or base not in classes or (arg and (base != "constant"
                                                                         or arg not in ACTIVATION_SETS)):
            raise ConfigError(f"train.baselines: unknown agent {name!r}; valid: {', '.join(classes)} "
                              f"(constant:{'|'.join(ACTIVATION_SETS)})")


def check_baselines_apply(baselines, env) -> None:
    """Every evaluation baseline can act in ``env`` (a task reference may not apply to it)."""
    for name in baselines:
        kw = {"seed": 0} if name == "random" else {}
        try:
            make_agent(name, env, **kw)
        except ValueError as exc:
            raise ConfigError(f"train.baselines: {name!r} cannot run on {env.spec.id if env.spec else env}: "
                              f"{exc}") from None
