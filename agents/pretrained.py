"""Pretrained agents in a pickle-free format, and the NumPy policy that runs them.

A pretrained agent is a directory (``agents/pretrained/<Task>-v<N>/`` for the shipped ones,
named after the env id it was trained on):

| file | content |
|---|---|
| ``policy.npz`` | the actor's weights as plain arrays (the SB3 ``state_dict`` entries, e.g. ``mlp_extractor.policy_net.0.weight``, ``action_net.bias``) |
| ``normalization.npz`` | observation normalisation: ``obs_mean``, ``obs_var`` (``VecNormalize`` running statistics), ``clip_obs``, ``epsilon``; the reward statistics ``ret_mean``, ``ret_var`` (training only) |
| ``pretrained.json`` | ``env_id``, ``algo``, the network (``layers``, ``activation``, ``squash``), the training config (``config``: env, task, train sections), package versions, training steps and seconds, and the evaluation the agent was chosen by |
| ``manifest.json`` | the env contract the agent was trained on (spaces, observation names, reward terms and weights, options, a golden seeded rollout) and its hash, package version, commit, training config, held-out results (:mod:`agents.manifest`) |

Nothing is unpickled on loading: the weights are read with ``numpy.load(allow_pickle=False)``
and the network is rebuilt from ``pretrained.json``: the policy MLP (``Linear`` then the
activation, per hidden layer) and the mean head, ``tanh``-squashed for SAC. The
deterministic action (the Gaussian's mean) in [-1, 1] is mapped to the env's action space
as during training (``RescaleAction``); a policy trained in delta action mode can also act
in an absolute-mode env (:class:`PretrainedAgent`). Torch is not needed to act.

:func:`load_pretrained` refuses an env that differs from the agent's contract (its manifest;
without one, the contract of the env :func:`make_pretrained_env` makes): another id or
version, other spaces, observation entries, reward terms or weights, or env or task options
that differ from those of training, also options left at their defaults in training. The
error names every entry that differs; ``ignore`` accepts named differences explicitly.

:func:`export_pretrained` writes the format from a training run (``model.zip`` +
``vecnormalize.pkl`` of ``scripts/train.py``; it needs the ``train`` extra and reads
the run's own pickle, which must be trusted); :func:`load_pretrained` reads it back.
"""
from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from larynx_env.contracts import env_contract
from larynx_env.envs.config import gym_make_kwargs

from . import manifest as M
from .base import Agent
from .protocol import evaluation_config
from .sb3 import _algo_class, find_model_files
from .training import versions

#: where the shipped pretrained agents live
PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"
FORMAT_VERSION = 1
ACTIVATIONS = {"tanh": np.tanh, "relu": lambda x: np.maximum(x, 0.0), "elu": lambda x: np.where(x > 0, x, np.expm1(x)),
               "leakyrelu": lambda x: np.where(x > 0, x, 0.01 * x), "identity": lambda x: x}
#: state_dict prefixes of the actor (hidden layers, mean head) per algorithm
ACTOR_KEYS = {"ppo": ("mlp_extractor.policy_net.", "action_net."), "sac": ("actor.latent_pi.", "actor.mu.")}


def _linear_layers(weights: dict, prefix: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """The ``(W, b)`` of ``prefix<i>.weight`` / ``.bias`` in order of ``i``."""
    idx = sorted({int(k[len(prefix):].split(".")[0]) for k in weights if k.startswith(prefix)
                  and k[len(prefix):].split(".")[0].isdigit()})
    return [(weights[f"{prefix}{i}.weight"], weights[f"{prefix}{i}.bias"]) for i in idx]


class NumpyPolicy:
    """The deterministic actor of an SB3 MLP policy, in NumPy: obs (normalised) -> action in [-1, 1]."""

    def __init__(self, weights: dict, algo: str, activation: str):
        if algo not in ACTOR_KEYS:
            raise ValueError(f"algo: expected one of {tuple(ACTOR_KEYS)}, got {algo!r}")
        if activation not in ACTIVATIONS:
            raise ValueError(f"activation: expected one of {tuple(ACTIVATIONS)}, got {activation!r}")
        hidden, head = ACTOR_KEYS[algo]
        self.hidden = [(W.astype(np.float64), b.astype(np.float64)) for W, b in _linear_layers(weights, hidden)]
        try:
            self.head = (weights[head + "weight"].astype(np.float64), weights[head + "bias"].astype(np.float64))
        except KeyError as exc:
            raise ValueError(f"policy.npz: missing {exc.args[0]!r} (the {algo.upper()} actor's mean head)") from None
        self.act_fn = ACTIVATIONS[activation]
        self.squash = algo == "sac"

    @property
    def obs_dim(self) -> int:
        return (self.hidden[0][0] if self.hidden else self.head[0]).shape[1]

    @property
    def act_dim(self) -> int:
        return self.head[0].shape[0]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        h = np.asarray(x, dtype=np.float64)
        for W, b in self.hidden:
            h = self.act_fn(h @ W.T + b)
        a = h @ self.head[0].T + self.head[1]
        return np.tanh(a) if self.squash else np.clip(a, -1.0, 1.0)


class PretrainedAgent(Agent):
    """A pretrained policy (see the module docstring) acting in ``env``.

    ``env`` must have the env options the policy was trained with (its config's ``env:``
    section), with one exception: a policy trained with ``action_mode="delta"`` also acts in
    an absolute-mode env, its changes added to the activations and lung pressure it
    observes (``a_LCA`` … ``a_TA``, or ``a_left_*`` and ``a_right_*`` in a bilateral env, and
    ``lung_pressure``), which is what the delta-mode env does.
    """

    name = "pretrained"

    def __init__(self, env, policy: NumpyPolicy, obs_mean=None, obs_var=None, clip_obs: float = 10.0,
                 epsilon: float = 1e-8, meta: dict | None = None):
        super().__init__(env)
        n_obs = int(np.prod(env.observation_space.shape))
        if policy.obs_dim != n_obs or policy.act_dim != self.n_act:
            raise ValueError(f"env: the pretrained policy maps {policy.obs_dim} observations to {policy.act_dim} "
                             f"actions, the env has {n_obs} and {self.n_act}; use the env it was trained on "
                             f"({(meta or {}).get('env_id', '?')})")
        trained = dict(((meta or {}).get("config") or {}).get("env") or {})
        cfg = getattr(env.unwrapped, "cfg", None)
        self.delta_to_absolute = None
        if cfg is not None:
            mode = trained.pop("action_mode", "absolute")
            max_delta = float(trained.pop("max_delta", 0.05))
            bad = {k: v for k, v in trained.items() if getattr(cfg, k, v) != v}
            if bad or (mode == "absolute" and cfg.action_mode != "absolute"):
                want = dict(bad, **({"action_mode": mode} if mode != cfg.action_mode else {}))
                raise ValueError(f"env: the pretrained agent was trained with env options {want}; make the env with "
                                 "them (agents.load_pretrained(name) without env does)")
            if mode == "delta" and cfg.action_mode == "absolute":
                self.delta_to_absolute = (max_delta, float(cfg.ps_min), float(cfg.ps_max))
            elif mode == "delta" and cfg.max_delta != max_delta:
                raise ValueError(f"env: the pretrained agent was trained with max_delta {max_delta}, the env has "
                                 f"{cfg.max_delta}")
        self.policy = policy
        self.obs_mean = None if obs_mean is None else np.asarray(obs_mean, dtype=np.float64)
        self.obs_std = None if obs_var is None else np.sqrt(np.asarray(obs_var, dtype=np.float64) + epsilon)
        self.clip_obs = float(clip_obs)
        self.meta = dict(meta or {})
        self.lo = env.action_space.low.astype(np.float64)
        self.hi = env.action_space.high.astype(np.float64)

    def act(self, obs):
        o = np.asarray(obs, dtype=np.float32).astype(np.float64)
        if self.obs_mean is not None:
            # VecNormalize works in float32; round the same way
            o = np.clip((o - self.obs_mean) / self.obs_std, -self.clip_obs, self.clip_obs).astype(np.float32)
        a = self.policy(np.asarray(o, dtype=np.float32))
        if self.delta_to_absolute is not None:
            return self._absolute(obs, a)
        return (self.lo + 0.5 * (a + 1.0) * (self.hi - self.lo)).astype(np.float32)

    def _absolute(self, obs, a: np.ndarray) -> np.ndarray:
        """The absolute action that applies the change ``a`` (delta mode) to the observed activations."""
        max_delta, ps_min, ps_max = self.delta_to_absolute
        muscles = ("LCA", "IA", "PCA", "CT", "TA")
        if self.has("a_left_LCA"):      # bilateral env: the commanded activations, left then right
            names = [f"a_{side}_{m}" for side in ("left", "right") for m in muscles]
        else:
            names = [f"a_{m}" for m in muscles]
        k = len(names)
        cur = np.array([self.obs_value(obs, n) for n in names])
        out = list(np.clip(cur + max_delta * a[:k], 0.0, 1.0))
        if self.n_act == k + 1:
            span = ps_max - ps_min
            ps = np.clip(1e3 * self.obs_value(obs, "lung_pressure") + max_delta * span * a[k], ps_min, ps_max)
            out.append((ps - ps_min) / span)
        return np.asarray(out, dtype=np.float32)


# ----------------------------------------------------------------------------- files
def pretrained_path(name) -> Path:
    """Directory of a pretrained agent: an env id (``Larynx/PitchTarget-v0``), a task id (``PitchTarget-v0``) or a path."""
    p = Path(str(name))
    if p.is_dir():
        return p
    key = str(name).split("/", 1)[1] if str(name).startswith("Larynx/") else str(name)
    cand = PRETRAINED_DIR / key
    if cand.is_dir():
        return cand
    have = ", ".join(f"Larynx/{d}" for d in available_pretrained()) or "none"
    raise ValueError(f"pretrained: no pretrained agent {str(name)!r}; available: {have}")


def available_pretrained() -> list[str]:
    """Task ids (``<Task>-v<N>``) of the shipped pretrained agents."""
    if not PRETRAINED_DIR.is_dir():
        return []
    return sorted(d.name for d in PRETRAINED_DIR.iterdir() if (d / "pretrained.json").is_file())


def read_meta(path) -> dict:
    f = Path(path) / "pretrained.json"
    if not f.is_file():
        raise ValueError(f"pretrained: no pretrained.json in {str(path)!r}")
    return json.loads(f.read_text(encoding="utf-8"))


def make_pretrained_env(name, render_mode=None):
    """The environment a pretrained agent acts in: its env id with its config's ``env:`` section.

    The config's ``task:`` section is not applied (in the benchmark configs it is training-time
    reward shaping, and the agents are evaluated on the registered task), except for the
    options that shape only the observation (``agents.benchmark.OBSERVATION_TASK_OPTIONS``).
    """
    import gymnasium as gym
    meta = read_meta(pretrained_path(name))
    ec = evaluation_config(meta.get("config", {}))
    return gym.make(meta["env_id"], render_mode=render_mode, task_options=ec.get("task"),
                    **gym_make_kwargs(meta["env_id"], ec["env"]))


def _load_arrays(path: Path, what: str) -> dict:
    """The arrays of an ``.npz`` written by :func:`export_pretrained`; ``ValueError`` naming the file otherwise."""
    try:
        with np.load(path, allow_pickle=False) as z:
            if not hasattr(z, "files"):
                raise ValueError("a single .npy array, not an .npz archive")
            arrays = {k: z[k] for k in z.files}
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        reason = "it holds pickled (object) data" if "pickle" in str(exc) else str(exc) or type(exc).__name__
        raise ValueError(f"pretrained: {path} is not a valid {what} file (an .npz archive of plain numeric arrays "
                         f"written by agents.pretrained.export_pretrained): {reason}; restore it from the "
                         "package or re-export the agent") from None
    bad = [k for k, v in arrays.items() if v.dtype.kind not in "fiub"]
    if bad:
        raise ValueError(f"pretrained: {path}: entries {bad} are not numeric arrays")
    return arrays


def _check_normalization(norm: dict, n_obs: int, path: Path) -> None:
    """Raise ``ValueError`` unless ``norm`` holds a usable observation normalisation for ``n_obs`` entries."""
    if ("obs_mean" in norm) != ("obs_var" in norm):
        raise ValueError(f"pretrained: {path} has only one of obs_mean and obs_var; it needs both or neither")
    for key in ("obs_mean", "obs_var"):
        if key in norm and (norm[key].shape != (n_obs,) or not np.all(np.isfinite(norm[key]))):
            raise ValueError(f"pretrained: {path}: {key} must be {n_obs} finite values (the observation size), "
                             f"got shape {norm[key].shape}")
    if "obs_var" in norm and np.any(norm["obs_var"] < 0):
        raise ValueError(f"pretrained: {path}: obs_var has negative entries")
    for key, lo in (("clip_obs", 0.0), ("epsilon", -1.0)):
        if key in norm and (norm[key].size != 1 or not np.isfinite(norm[key]).all() or float(norm[key]) <= lo):
            raise ValueError(f"pretrained: {path}: {key} must be one finite number > {max(lo, 0.0):g}, "
                             f"got {norm[key]!r}")


def load_pretrained(name, env=None, ignore=(), verify_rollout: bool | None = None) -> PretrainedAgent:
    """A pretrained agent by env id (``"Larynx/PitchTarget-v0"``) or directory, acting in ``env``.

    Parameters
    ----------
    name : str or path
        An env id, a task id (``PitchTarget-v0``) or a pretrained agent's directory.
    env : gymnasium.Env, optional
        The env to act in; default: the agent's own env (:func:`make_pretrained_env`),
        returned as ``agent.env``.
    ignore : iterable of str
        Contract entries or option names whose difference from the agent's contract is
        accepted (:func:`agents.manifest.check_env`), e.g. ``("reward_weights",)``.
    verify_rollout : bool or None
        Replay the manifest's golden rollout on a fresh env of ``env``'s id and options
        (default ``None``: only when the installed ``larynx_env`` version differs from the
        manifest's).

    Raises
    ------
    ValueError
        No agent for ``name`` (naming the available ones); a broken ``manifest.json``,
        ``policy.npz`` or ``normalization.npz``; or an ``env`` that differs from the
        agent's contract (naming every entry that differs: id, spaces, observation names,
        reward weights, env or task options, the golden rollout).
    """
    path = pretrained_path(name)
    meta = read_meta(path)
    if meta.get("format") != FORMAT_VERSION:
        raise ValueError(f"pretrained: {path} has format {meta.get('format')!r}; this version reads {FORMAT_VERSION}")
    manifest = M.read_manifest(path)
    if manifest is not None:
        M.check_files(manifest, path)
    weights = _load_arrays(path / "policy.npz", "policy")
    norm = _load_arrays(path / "normalization.npz", "normalization") if (path / "normalization.npz").is_file() else {}
    made = env is None
    if made:
        env = make_pretrained_env(path)
    if manifest is None:          # no manifest (an agent exported before they existed): the contract of its env
        reference = env if made else make_pretrained_env(path)
        manifest = {"env_id": meta.get("env_id"), "contract": env_contract(reference),
                    "package": {"version": M.package_version()}}
        if not made:
            reference.close()
    M.check_env(manifest, env, ignore=ignore, rollout=verify_rollout, name=path.name)
    _check_normalization(norm, int(np.prod(env.observation_space.shape)), path / "normalization.npz")
    policy = NumpyPolicy(weights, meta["algo"], meta["network"]["activation"])
    agent = PretrainedAgent(env, policy, norm.get("obs_mean"), norm.get("obs_var"),
                            float(norm.get("clip_obs", 10.0)), float(norm.get("epsilon", 1e-8)), meta)
    if made:
        agent.env = env
    return agent


def export_pretrained(run_dir, out_dir, evaluation: dict | None = None, extra: dict | None = None,
                      benchmarks=None) -> Path:
    """Write the pretrained format from a ``scripts/train.py`` run directory (needs the ``train`` extra).

    Returns the directory written. ``evaluation`` (e.g. the held-out metrics the run was
    chosen by) and ``extra`` are stored in ``pretrained.json``; ``manifest.json`` is written
    too (:func:`write_manifest`), with the results of ``benchmarks`` (a benchmarks.json) when
    given.
    """
    import pickle

    import torch.nn as nn
    import yaml

    run = Path(run_dir)
    model_file, stats_file, algo = find_model_files(run)
    model = _algo_class(algo).load(str(model_file), device="cpu")
    sd = {k: v.detach().cpu().numpy() for k, v in model.policy.state_dict().items()}
    prefixes = ACTOR_KEYS[algo]
    weights = {k: v.astype(np.float32) for k, v in sd.items() if k.startswith(prefixes)}
    if algo == "ppo" and "log_std" in sd:
        weights["log_std"] = sd["log_std"].astype(np.float32)
    actor = model.policy if algo == "ppo" else model.policy.actor
    act_cls = actor.activation_fn
    names = {nn.Tanh: "tanh", nn.ReLU: "relu", nn.ELU: "elu", nn.LeakyReLU: "leakyrelu", nn.Identity: "identity"}
    if act_cls not in names:
        raise ValueError(f"activation: {act_cls.__name__} is not supported by the NumPy policy")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out / "policy.npz", **weights)
    norm = {}
    if stats_file is not None:
        with open(stats_file, "rb") as fh:       # the run's own statistics (trusted)
            vn = pickle.load(fh)
        if getattr(vn, "norm_obs", True):
            norm.update(obs_mean=vn.obs_rms.mean.astype(np.float64), obs_var=vn.obs_rms.var.astype(np.float64))
        norm.update(clip_obs=np.float64(vn.clip_obs), epsilon=np.float64(vn.epsilon))
        if getattr(vn, "norm_reward", False):
            norm.update(ret_mean=np.float64(vn.ret_rms.mean), ret_var=np.float64(vn.ret_rms.var))
    if norm:
        np.savez(out / "normalization.npz", **norm)
    cfg = yaml.safe_load((run / "config.yaml").read_text()) if (run / "config.yaml").is_file() else {}
    runinfo = json.loads((run / "run.json").read_text()) if (run / "run.json").is_file() else {}
    hidden = _linear_layers(weights, prefixes[0])
    meta = {
        "format": FORMAT_VERSION,
        "env_id": cfg.get("env_id") or runinfo.get("env_id"),
        "algo": algo,
        "network": {"layers": [int(W.shape[0]) for W, _ in hidden], "activation": names[act_cls],
                    "squash": algo == "sac", "obs_dim": int(hidden[0][0].shape[1]),
                    "act_dim": int(weights[prefixes[1] + "weight"].shape[0])},
        "config": cfg,
        "timesteps": runinfo.get("timesteps"),
        "train_seconds": runinfo.get("train_seconds"),
        "versions": runinfo.get("versions") or versions(),
        "evaluation": evaluation or {},
        **(extra or {}),
    }
    (out / "pretrained.json").write_text(json.dumps(meta, indent=2, default=_jsonable) + "\n", encoding="utf-8")
    write_manifest(out, benchmarks=benchmarks)
    return out


def write_manifest(name, benchmarks=M.BENCHMARKS_JSON) -> Path:
    """(Re)write ``manifest.json`` of a pretrained agent (:mod:`agents.manifest`) from its files and a fresh env.

    The golden rollout steps a fresh :func:`make_pretrained_env`; the held-out results come from
    ``pretrained.json`` and, where it has the agent's id, ``benchmarks`` (docs/benchmarks.json).
    Returns the path written.
    """
    path = pretrained_path(name)
    meta = read_meta(path)
    env = make_pretrained_env(path)
    try:
        manifest = M.build_manifest(path, meta, env, benchmarks=benchmarks)
    finally:
        env.close()
    return M.save_manifest(path, manifest)


def _jsonable(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return str(v)
