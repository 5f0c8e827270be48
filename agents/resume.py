"""Choosing and checking the checkpoint a training run resumes from (see :mod:`agents.training`).

Security: checking a checkpoint unpickles its ``VecNormalize`` statistics and the pickled
parts of the SB3 zip, which can execute arbitrary code: resume only runs you trust.
"""
from __future__ import annotations

import json
import pickle
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from larynx_env.envs.config import gym_make_kwargs

_STEPS = re.compile(r"^model_(\d+)_steps$")


class ResumeError(ValueError):
    """A checkpoint cannot be resumed (missing, truncated, no statistics, other env or shape)."""


@dataclass
class ResumePoint:
    """An intact checkpoint to resume: the model zip, its statistics (or None) and its run directory."""

    model: Path
    stats: Path | None
    run_dir: Path
    timesteps: int

    def eval_file(self) -> Path:
        """The evaluation history of the run the checkpoint belongs to."""
        return self.run_dir / "eval" / "evaluations.npz"


def run_dir_of(model: Path) -> Path:
    """Run directory of ``model.zip`` or of ``checkpoints/model_<N>_steps.zip``."""
    return model.parent.parent if model.parent.name == "checkpoints" else model.parent


def stats_of(model: Path) -> Path:
    """Expected statistics file of a model zip (SB3 CheckpointCallback's or the run's name)."""
    m = _STEPS.match(model.stem)
    if m:
        return model.with_name(f"model_vecnormalize_{m[1]}_steps.pkl")
    return model.with_name("vecnormalize.pkl")


def _steps_of(model: Path) -> int:
    m = _STEPS.match(model.stem)
    return int(m[1]) if m else -1


def recorded_steps(model: Path) -> int | None:
    """The ``num_timesteps`` an SB3 zip records (its ``data`` member), or None if unreadable."""
    try:
        with zipfile.ZipFile(model) as zf:
            data = json.loads(zf.read("data"))
        n = data.get("num_timesteps")
        return int(n) if isinstance(n, (int, float)) else None
    except (OSError, KeyError, ValueError, zipfile.BadZipFile, AttributeError):
        return None


def _by_steps(models) -> list[Path]:
    """``models`` newest first by the step count each records (its name's when unreadable);
    ``model.zip`` before a checkpoint of as many steps."""
    def key(m):
        n = recorded_steps(m)
        return (n if n is not None else _steps_of(m), not _STEPS.match(m.stem))
    return sorted(models, key=key, reverse=True)


def candidates(path) -> list[Path]:
    """The checkpoints to try, in order.

    A run directory stands for all its models, ``model.zip`` and
    ``checkpoints/model_<N>_steps.zip``, newest first by the step count each records
    (so a checkpoint saved after ``model.zip``, by a resumed run that was interrupted,
    comes first). A file stands for itself, then the older checkpoints of its run.
    """
    p = Path(path)
    if p.is_dir():
        run = p
        ckpts = list((run / "checkpoints").glob("model_*_steps.zip"))
        out = _by_steps(ckpts + ([run / "model.zip"] if (run / "model.zip").exists() else []))
    elif p.is_file():
        run = run_dir_of(p)
        ckpts = sorted((run / "checkpoints").glob("model_*_steps.zip"), key=_steps_of, reverse=True)
        limit = _steps_of(p) if _STEPS.match(p.stem) else None
        out = [p] + [c for c in ckpts if c != p and (limit is None or _steps_of(c) < limit)]
    else:
        raise ResumeError(f"resume: no such checkpoint or run directory {str(p)!r}")
    if not out:
        raise ResumeError(f"resume: no model.zip or checkpoints/model_<N>_steps.zip in {str(p)!r}")
    return out


def check_intact(model: Path):
    """SB3 data dict of ``model`` and its statistics object (or None); raise ``ValueError`` if unreadable."""
    from stable_baselines3.common.save_util import load_from_zip_file
    if not zipfile.is_zipfile(model):
        raise ValueError("not a zip archive (truncated?)")
    with zipfile.ZipFile(model) as zf:
        bad = zf.testzip()
        if bad is not None:
            raise ValueError(f"member {bad} is corrupt")
    try:
        data, params, _ = load_from_zip_file(model, device="cpu", print_system_info=False)
    except Exception as exc:           # SB3 raises assertion and zip errors alike
        raise ValueError(f"SB3 cannot read it ({type(exc).__name__}: {exc})") from None
    if not data or params is None or "policy" not in params:
        raise ValueError("it holds no policy parameters")
    stats = None
    sfile = stats_of(model)
    if sfile.exists():
        try:
            with open(sfile, "rb") as fh:
                stats = pickle.load(fh)
        except Exception as exc:
            raise ValueError(f"its statistics {sfile.name} are unreadable ({type(exc).__name__})") from None
    return data, stats


def _space_shape(space):
    return tuple(getattr(space, "shape", ()) or ())


def find_resumable(path, cfg: dict, log=print) -> ResumePoint:
    """The newest intact checkpoint at ``path`` that fits ``cfg``; :class:`ResumeError` if none.

    A run directory resumes its newest model by recorded step count (:func:`candidates`).
    A truncated or unreadable checkpoint is skipped for the next older one of the same run
    (with a message through ``log``). The chosen one must have its normalisation
    statistics when the config normalises, and match the config's env id, algorithm and
    observation/action shapes.
    """
    tr = cfg["train"]
    chosen = None
    cands = candidates(path)
    for cand in cands:
        try:
            data, stats = check_intact(cand)
        except ValueError as exc:
            log(f"resume: checkpoint {cand} is truncated or unreadable: {exc}; trying an older one")
            continue
        if cand != cands[0]:
            log(f"resume: falling back to the newest intact checkpoint {cand}")
        chosen = (cand, data, stats)
        break
    if chosen is None:
        raise ResumeError(f"resume: no intact checkpoint at {str(path)!r} (every candidate is truncated or "
                          "unreadable)")
    model, data, stats = chosen
    sfile = stats_of(model)
    if (tr["normalize_obs"] or tr["normalize_reward"]) and stats is None:
        raise ResumeError(f"resume: checkpoint {model} has no normalisation statistics (expected {sfile}); "
                          "resuming would restart the VecNormalize statistics the policy was trained with. "
                          "Copy the matching *_vecnormalize_*.pkl next to it, or set train.normalize_obs and "
                          "train.normalize_reward to false")
    run = run_dir_of(model)
    saved = run / "config.yaml"
    if saved.exists():
        import yaml
        try:
            old = yaml.safe_load(saved.read_text()) or {}
        except yaml.YAMLError:
            old = {}
        if old.get("env_id") not in (None, cfg["env_id"]):
            raise ResumeError(f"resume: checkpoint {model} was trained on {old['env_id']}, the config asks for "
                              f"{cfg['env_id']}; use the run's own config ({saved})")
        old_algo = (old.get("train") or {}).get("algo")
        if old_algo not in (None, tr["algo"]):
            raise ResumeError(f"resume: checkpoint {model} is a {old_algo} model, the config's train.algo is "
                              f"{tr['algo']}")
    obs_space, act_space = _spaces(cfg)
    for what, saved_space, space in (("observation", data.get("observation_space"), obs_space),
                                     ("action", data.get("action_space"), act_space)):
        if saved_space is not None and _space_shape(saved_space) != _space_shape(space):
            raise ResumeError(f"resume: checkpoint {model} has {what} shape {_space_shape(saved_space)}, "
                              f"{cfg['env_id']} with this config has {_space_shape(space)}; it belongs to "
                              "another env or config")
    rms = getattr(stats, "obs_rms", None)
    if rms is not None and getattr(stats, "norm_obs", True) and np.shape(rms.mean) != _space_shape(obs_space):
        raise ResumeError(f"resume: statistics {sfile} have observation shape {np.shape(rms.mean)}, the env has "
                          f"{_space_shape(obs_space)}")
    return ResumePoint(model, sfile if stats is not None else None, run, int(data.get("num_timesteps", 0)))


def _spaces(cfg: dict):
    """Observation and (rescaled) action spaces of the config's env."""
    import gymnasium as gym
    env = gym.make(cfg["env_id"], task_options=cfg["task"] or None, **gym_make_kwargs(cfg["env_id"], cfg["env"]))
    try:
        return env.observation_space, env.action_space
    finally:
        env.close()


def seed_eval_history(eval_cb, src: Path, dest: Path, upto: int, log=print) -> int:
    """Put the evaluations of ``src`` up to ``upto`` steps into ``eval_cb`` and write them to ``dest``.

    SB3's ``EvalCallback`` rewrites its ``.npz`` from its own lists at every evaluation;
    seeding those lists keeps the earlier history in the file. Evaluations after ``upto``
    (the abandoned part of a run continued past the checkpoint) are dropped, with a note.
    Returns the number of evaluations kept.
    """
    if not src.exists():
        return 0
    try:
        with np.load(src, allow_pickle=False) as z:
            ts, res, lens = z["timesteps"], z["results"], z["ep_lengths"]
            succ = z["successes"] if "successes" in z.files else None
    except Exception as exc:
        log(f"resume: earlier evaluations {src} unreadable ({type(exc).__name__}); starting a new history")
        return 0
    keep = np.asarray(ts) <= upto
    if np.ndim(res) != 2 or res.shape[1] != eval_cb.n_eval_episodes:
        backup = dest.with_name(f"evaluations_before_{upto}.npz")
        backup.parent.mkdir(parents=True, exist_ok=True)
        np.savez(backup, timesteps=ts, results=res, ep_lengths=lens)
        log(f"resume: earlier evaluations used another episode count; kept them in {backup}")
        return 0
    if (~keep).any():
        log(f"resume: dropped {int((~keep).sum())} evaluation(s) after the checkpoint's {upto} steps")
    eval_cb.evaluations_timesteps = [int(t) for t in ts[keep]]
    eval_cb.evaluations_results = [list(r) for r in res[keep]]
    eval_cb.evaluations_length = [list(r) for r in lens[keep]]
    extra = {}
    if succ is not None and len(succ) == len(ts):
        eval_cb.evaluations_successes = [list(s) for s in succ[keep]]
        extra["successes"] = eval_cb.evaluations_successes
    dest.parent.mkdir(parents=True, exist_ok=True)
    np.savez(dest, timesteps=eval_cb.evaluations_timesteps, results=eval_cb.evaluations_results,
             ep_lengths=eval_cb.evaluations_length, **extra)
    return int(keep.sum())
