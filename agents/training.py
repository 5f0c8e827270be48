"""Training of SB3 agents (PPO, SAC) on the larynx environments, from a config dict.

``scripts/train.py`` is a command line over this module; benchmarks and notebooks call it
directly::

    from agents.training import resolve_config, train
    cfg = resolve_config(DEFAULT_CONFIG, total_timesteps=20_000)   # larynx_env/configs/train_pitch_target.yaml
    summary = train(cfg, "runs/pt-quick")          # dict: timesteps, train_seconds, ...

Config
------
A training config has four top-level keys: ``env_id`` (required), ``env`` (``EnvConfig``
fields), ``task`` (task options) and ``train`` (:data:`TRAIN_KEYS`, defaults filled in by
:func:`resolve_config`). ``train.hyperparams`` go to the SB3 algorithm as keyword
arguments; ``learning_rate`` and ``clip_range`` may be ``"lin_<x>"``, rl-zoo's notation
for a linear schedule from x at the start of training to 0 at its end. ``train.pretrain``
(optional, PPO) names a non-learned reference whose demonstrations initialise the policy,
value head and normalisation statistics before training (behaviour cloning,
:mod:`agents.pretrain`), e.g. ``pretrain: {agent: schedule, episodes: 40, noise: 0.3}``.

Run directory
-------------
:func:`train` writes ``model.zip``, ``vecnormalize.pkl`` (the ``VecNormalize`` statistics),
``config.yaml`` (the resolved config), ``run.json`` (the summary: versions, timings),
TensorBoard logs in ``tb/``, checkpoints ``checkpoints/model_<N>_steps.zip`` with
``model_vecnormalize_<N>_steps.pkl``, and the periodic evaluations in
``eval/evaluations.npz`` (SB3's ``EvalCallback`` format).

Resuming
--------
``train(cfg, out, resume=CKPT)`` continues a checkpoint (or a run directory's newest
model by the step count it records, ``model.zip`` or a checkpoint, so that a segment
interrupted after an earlier ``model.zip`` is never lost) *to the configured*
``total_timesteps`` (not that many more), keeps the
evaluation history of the run (``eval/evaluations.npz`` is extended, not overwritten) and
refuses, with a :class:`ResumeError` naming the file, a checkpoint without its normalisation
statistics (when the config normalises), one of another env, algorithm or observation /
action shape, and a truncated or unreadable checkpoint; in that last case it falls back to
the newest intact checkpoint of the same directory and says so.

Faults
------
A run is transactional: every config value, the env and task options, the policy and
the hyperparameters are checked (:mod:`agents.train_checks`; the envs and the model are
built) before the run directory is touched, each bad value refused with one
:class:`ConfigError` naming it and its range; a failing training never leaves a half-made
directory nor rewrites another run's ``config.yaml``. A directory holding another run is
refused without ``resume`` or ``overwrite=True``. One writer at a time: the run directory
is locked (``<out>/.lock``, :mod:`larynx_env.runlock`, holding the owner's pid and host; a
stale lock of a dead process is taken over with a note). SIGINT or SIGTERM during training
stops at the next step, saves ``checkpoints/model_<N>_steps.zip`` (and its statistics) at
the interrupt and raises :class:`TrainingInterrupted`.

Security: resuming or loading a run directory unpickles its ``vecnormalize.pkl`` and the
pickled parts of SB3's model zip, which can execute arbitrary code. Load only run
directories you trust.

Needs the ``train`` extra (torch, stable-baselines3); the module itself imports them only
inside its functions.
"""
from __future__ import annotations

import json
import os
import platform
import shutil
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np

import larynx_env
from larynx_env.configs import CONFIG_DIR
from larynx_env.envs.config import gym_make_kwargs, load_yaml
from larynx_env.progress import Progress
from larynx_env.runlock import LockError, RunLock  # noqa: F401  (LockError re-exported)

from .evaluation import evaluate
from .pretrain import pretrain, resolve_pretrain
from .registry import make_agent
from .resume import ResumeError, find_resumable, seed_eval_history  # noqa: F401  (ResumeError re-exported)
from .sb3 import load_policy
from .train_checks import ConfigError, check_algorithm, check_baselines_apply, check_train
from .vec import VEC_MODES, make_env_fn, make_vec  # noqa: F401  (make_env_fn re-exported)

#: keys of the ``train:`` section and their defaults
TRAIN_KEYS = {
    "algo": "ppo", "total_timesteps": 100000, "n_envs": 8, "vec": "dummy", "normalize_obs": True,
    "normalize_reward": True, "seed": 0, "policy": "MlpPolicy", "policy_kwargs": {}, "hyperparams": {},
    "eval_freq": 20000, "eval_episodes": 10, "checkpoint_freq": 50000, "final_eval_episodes": 20,
    "baselines": ["random", "constant:I", "feedback"], "pretrain": None,
}
#: the project's default training config (the README's main job)
DEFAULT_CONFIG = CONFIG_DIR / "train_pitch_target.yaml"


# ----------------------------------------------------------------------------- config
#: hyperparameters that may be given as a linear schedule, ``"lin_<initial value>"``
#: (rl-zoo's notation): the value falls linearly from the initial value to 0 over training
SCHEDULE_KEYS = ("learning_rate", "clip_range")


def linear_schedule(initial: float):
    """SB3 schedule falling linearly from ``initial`` (start of training) to 0 (end)."""
    initial = float(initial)

    def schedule(progress_remaining: float) -> float:
        return progress_remaining * initial

    return schedule


def sb3_hyperparams(hyperparams: dict | None) -> dict:
    """The ``train.hyperparams`` section as SB3 keyword arguments: ``"lin_<x>"`` values of
    :data:`SCHEDULE_KEYS` become :func:`linear_schedule` (x > 0); other values pass as given.

    Raises ``ValueError`` naming the key for a string that is not ``lin_<positive number>``.
    """
    out = dict(hyperparams or {})
    for key in SCHEDULE_KEYS:
        v = out.get(key)
        if not isinstance(v, str):
            continue
        x = None
        if v.startswith("lin_"):
            try:
                x = float(v[4:])
            except ValueError:
                x = None
        if x is None or not np.isfinite(x) or x <= 0.0:
            raise ConfigError(f"train.hyperparams.{key}: expected a positive number or 'lin_<positive number>' "
                             f"(a linear schedule from that value to 0), got {v!r}")
        out[key] = linear_schedule(x)
    return out


def resolve_config(source=DEFAULT_CONFIG, **overrides) -> dict:
    """Read a training config (YAML path or dict) and fill the defaults of its ``train`` section.

    Parameters
    ----------
    source : path or dict
        A YAML file, or a dict with the same keys.
    **overrides
        ``train`` keys replacing the config's (``None`` values are ignored), e.g.
        ``total_timesteps=20000, n_envs=4``.

    Returns
    -------
    dict with keys ``env_id``, ``env``, ``task``, ``train`` (all keys of :data:`TRAIN_KEYS`).

    Raises
    ------
    ConfigError
        (a ``ValueError``) Unknown keys, a missing ``env_id``, or a ``train`` value of the
        wrong type or out of its range (:func:`agents.train_checks.check_train`: seeds,
        step counts, hyperparameter ranges, baseline names), each named with its range.
    """
    if isinstance(source, dict):
        cfg = dict(source)
    else:
        cfg = load_yaml(source)
    bad = [k for k in cfg if k not in ("env_id", "env", "task", "train")]
    if bad:
        raise ConfigError(f"config: unknown top-level key(s) {bad}; valid: env_id, env, task, train")
    if "env_id" not in cfg:
        raise ConfigError("env_id: missing (e.g. Larynx/PitchTarget-v0)")
    train = dict(TRAIN_KEYS)
    user = dict(cfg.get("train") or {})
    user.update({k: v for k, v in overrides.items() if v is not None})
    bad = [k for k in user if k not in TRAIN_KEYS]
    if bad:
        raise ConfigError(f"train: unknown key(s) {bad}; valid: {sorted(TRAIN_KEYS)}")
    train.update(user)
    if train["algo"] not in ("ppo", "sac"):
        raise ConfigError(f"train.algo: expected ppo or sac, got {train['algo']!r}")
    if train["vec"] not in VEC_MODES:
        raise ConfigError(f"train.vec: expected one of {VEC_MODES}, got {train['vec']!r}")
    sb3_hyperparams(train["hyperparams"])          # raises on a malformed schedule
    try:
        train["pretrain"] = resolve_pretrain(train["pretrain"], train["algo"])   # raises on a bad key or value
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    check_train(train)                              # types and ranges, each named (ConfigError)
    return {"env_id": cfg["env_id"], "env": dict(cfg.get("env") or {}), "task": dict(cfg.get("task") or {}),
            "train": train}


# ----------------------------------------------------------------------------- envs
def versions() -> dict:
    """Versions of Python and the packages a run depends on."""
    import gymnasium
    import numba
    import numpy
    import stable_baselines3
    import torch
    return {"python": platform.python_version(), "larynx_env": larynx_env.__version__, "numpy": numpy.__version__,
            "numba": numba.__version__, "gymnasium": gymnasium.__version__,
            "stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__,
            "platform": platform.platform()}


def evaluate_run(cfg: dict, run_dir, episodes: int, baselines=(), seed: int = 10_000) -> dict:
    """Evaluate a run's saved model and scripted baselines on the same seeds.

    Returns ``{"trained": summary, <baseline>: summary, ...}`` (see
    :func:`agents.evaluation.evaluate`). Loads the run directory's pickles (trusted runs only).
    """
    import gymnasium as gym
    env = gym.make(cfg["env_id"], task_options=cfg["task"] or None, **gym_make_kwargs(cfg["env_id"], cfg["env"]))
    agents = [("trained", lambda: load_policy(run_dir, env=env))]
    for name in baselines:
        kw = {"seed": seed} if name == "random" else {}
        agents.append((name, lambda name=name, kw=kw: make_agent(name, env, **kw)))
    results = {}
    for label, factory in agents:
        results[label], _ = evaluate(env, factory(), episodes=episodes, seed=seed)
    env.close()
    return results


def check_evaluation(cfg: dict) -> None:
    """Build the config's env (its options checked) and check that every evaluation baseline applies to it.

    Raises :class:`ConfigError` naming the option or the baseline; ``scripts/train.py`` calls
    it before training so that a misspelt or inapplicable baseline is found at once, not
    after the whole training.
    """
    import gymnasium as gym
    try:
        env = gym.make(cfg["env_id"], task_options=cfg["task"] or None, **gym_make_kwargs(cfg["env_id"], cfg["env"]))
    except gym.error.Error as exc:
        raise ConfigError(f"env_id: {exc}") from None
    except (ValueError, TypeError, KeyError) as exc:
        raise ConfigError(f"env/task options of {cfg['env_id']}: {exc}") from None
    try:
        check_baselines_apply(cfg["train"]["baselines"], env)
    finally:
        env.close()


# ----------------------------------------------------------------------------- training
def _progress_callback(progress, eval_cb):
    """SB3 callback that feeds a :class:`larynx_env.progress.Progress` (steps and the latest evaluation)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class ProgressCallback(BaseCallback):
        def __init__(self):
            super().__init__()
            self._seen = 0

        def _on_step(self) -> bool:
            progress.set(self.num_timesteps)
            ts = eval_cb.evaluations_timesteps
            if len(ts) != self._seen:
                self._seen = len(ts)
                progress.note(eval=f"mean return {float(np.mean(eval_cb.evaluations_results[-1])):.2f} "
                                   f"at {int(ts[-1])} steps")
            return True

    return ProgressCallback()


#: files and directories of a run (what ``overwrite=True`` clears; the lock file is kept)
RUN_FILES = ("model.zip", "vecnormalize.pkl", "config.yaml", "run.json", "evaluation.json", "evaluation.csv",
             "checkpoints", "eval", "tb")
#: the lock file of a run directory (:class:`larynx_env.runlock.RunLock`)
LOCK_NAME = ".lock"


class RunExistsError(ValueError):
    """A fresh training was asked to write into a directory that holds another run."""


class TrainingInterrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped a training; a checkpoint was saved at the interrupt.

    Attributes ``signum``, ``timesteps`` (env steps in all) and ``checkpoint`` (the saved
    zip, or None when the signal came before any training step).
    """

    def __init__(self, message: str, signum: int | None = None, timesteps: int | None = None,
                 checkpoint: str | None = None):
        super().__init__(message, signum, timesteps, checkpoint)
        self.message, self.signum, self.timesteps, self.checkpoint = message, signum, timesteps, checkpoint

    def __str__(self) -> str:
        return self.message


def existing_run(out: Path) -> str | None:
    """What ``out`` holds of an earlier run (a model or checkpoints), or None."""
    if not out.is_dir():
        return None
    ckpts = list((out / "checkpoints").glob("model_*_steps.zip"))
    parts = (["model.zip"] if (out / "model.zip").exists() else []) + (
        [f"{len(ckpts)} checkpoint(s)"] if ckpts else [])
    return ", ".join(parts) or None


def default_out(runs: Path, name: str, reuse: bool = False) -> Path:
    """The default run directory ``runs/name``; when it already holds a run (and ``reuse`` is
    false: no resume or overwrite asked for), the first free ``runs/name.<k>``, k = 2, 3, ...,
    so that running the same command again never touches an earlier run."""
    out = runs / name
    k = 2
    while not reuse and existing_run(out):
        out = runs / f"{name}.{k}"
        k += 1
    return out


def _refuse_existing(out: Path, overwrite: bool) -> None:
    held = existing_run(out)
    if held and not overwrite:
        raise RunExistsError(f"out: {out} already holds a run ({held}); resume it (--resume {out}), replace it "
                             "(--overwrite) or choose another --out")


class _SignalStop:
    """While active, SIGINT and SIGTERM ask the training to stop (a second signal stops at once).

    Installed only in the main thread, and not for a signal this process ignores (a worker
    of a pool ignores SIGINT: its parent handles Ctrl-C).
    """

    def __init__(self):
        self.signum = None
        self._old = {}

    def _handler(self, signum, frame):
        if self.signum is not None:           # the second one: do not wait for the step
            raise KeyboardInterrupt
        self.signum = signum

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                old = signal.getsignal(sig)
                if old is not signal.SIG_IGN:
                    self._old[sig] = old
                    signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc):
        for sig, old in self._old.items():
            signal.signal(sig, old if old is not None else signal.SIG_DFL)
        return False

    def callback(self):
        """SB3 callback that ends ``learn`` at the next step once a signal came."""
        from stable_baselines3.common.callbacks import BaseCallback
        stop = self

        class StopOnSignal(BaseCallback):
            def _on_step(self) -> bool:
                return stop.signum is None

        return StopOnSignal()


def _save_checkpoint(model, venv, ckpt_dir: Path) -> Path:
    """``model`` and its statistics as ``model_<N>_steps.zip`` (CheckpointCallback's names), atomically."""
    from stable_baselines3.common.vec_env import VecNormalize
    ckpt_dir.mkdir(parents=True, exist_ok=True)
    n = int(model.num_timesteps)
    path = ckpt_dir / f"model_{n}_steps.zip"
    tmp = ckpt_dir / f".model_{n}_steps.tmp.zip"
    model.save(str(tmp))
    if isinstance(venv, VecNormalize):
        stmp = ckpt_dir / f".model_vecnormalize_{n}_steps.tmp.pkl"
        venv.save(str(stmp))
        os.replace(stmp, ckpt_dir / f"model_vecnormalize_{n}_steps.pkl")
    os.replace(tmp, path)
    return path


def _write_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def train(cfg: dict, out_dir, resume=None, progress="auto", log=print, callbacks=(), overwrite: bool = False) -> dict:
    """Train the agent a config describes and save the run; return the run summary.

    The run is transactional: the config, the env and task options, the policy and the
    hyperparameters are all checked (the envs and the model are built) before the run
    directory is touched; then the directory is locked (:class:`larynx_env.runlock.RunLock`,
    a second writer is refused) and ``config.yaml`` written. A training that fails before
    its first checkpoint removes the directory it created. SIGINT or SIGTERM during
    training saves a checkpoint at the interrupt and raises :class:`TrainingInterrupted`.

    Parameters
    ----------
    cfg : dict
        A resolved config (:func:`resolve_config`).
    out_dir : path
        Run directory (created; see the module docstring for its files).
    resume : path, optional
        Checkpoint ``.zip`` (or a run directory: its newest intact model by recorded step
        count) to continue from, up to ``cfg["train"]["total_timesteps"]`` in all.
    progress : {"auto", "bar", "log", "off"} or Progress
        Progress display (:class:`larynx_env.progress.Progress`): a bar on a terminal, else
        a start line and a line every 30 s with steps, steps/s and the latest evaluation.
    log : callable
        Receives the one-line messages (resume notes, the final line); default ``print``.
    callbacks : sequence of SB3 callbacks
        Extra callbacks run after the built-in ones (e.g. the benchmark's learning curve).
    overwrite : bool
        Without ``resume``, a directory holding another run (a model or checkpoints) is
        refused unless ``overwrite``, which clears that run's files once all is checked.

    Returns
    -------
    dict
        The summary also written to ``run.json``: ``algo``, ``env_id``, ``timesteps`` (in
        all), ``trained_timesteps`` (this call), ``resumed_from``, ``train_seconds``,
        ``steps_per_second``, ``versions``, ``command``, ``out``.

    Raises
    ------
    ConfigError
        A config value is invalid (named, with its range), or the env refuses its options.
    ResumeError
        The checkpoint cannot be resumed (see the module docstring).
    RunExistsError
        ``out_dir`` holds another run and neither ``resume`` nor ``overwrite`` is given.
    LockError
        Another live process writes to ``out_dir``.
    TrainingInterrupted
        SIGINT or SIGTERM; the checkpoint at the interrupt is saved first.
    """
    import gymnasium as gym
    import yaml
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback, EvalCallback
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    tr = cfg["train"]
    out = Path(out_dir)
    check_train(tr)
    algo_cls = {"ppo": PPO, "sac": SAC}[tr["algo"]]
    check_algorithm(algo_cls, tr)
    hyperparams = sb3_hyperparams(tr["hyperparams"])
    start = None
    pretrained = None
    if resume is not None:
        start = find_resumable(resume, cfg, log=log)      # raises ResumeError
    torch.set_num_threads(1)
    venv = eval_env = lock = None
    created = not out.exists()
    try:
        # ------------------------------------------------------------ build (nothing written)
        try:
            venv = make_vec(cfg, tr["n_envs"], tr["seed"], tr["vec"])
            native = tr["vec"] == "native"
            eval_env = make_vec(cfg, 1, tr["seed"] + 10_000, "dummy", monitor=not native)
        except gym.error.Error as exc:
            raise ConfigError(f"env_id: {exc}") from None
        except (ValueError, TypeError, KeyError) as exc:
            raise ConfigError(f"env/task options of {cfg['env_id']}: {exc}") from None
        if native:                      # same wrapper stack as the training env (normalisation sync)
            eval_env = VecMonitor(eval_env)
        if start is not None:
            if start.stats is not None:
                venv = VecNormalize.load(str(start.stats), venv)
            model = algo_cls.load(str(start.model), env=venv, device="cpu", tensorboard_log=str(out / "tb"))
        else:
            if tr["normalize_obs"] or tr["normalize_reward"]:
                venv = VecNormalize(venv, norm_obs=tr["normalize_obs"], norm_reward=tr["normalize_reward"],
                                    gamma=tr["hyperparams"].get("gamma", 0.99))
            try:
                model = algo_cls(tr["policy"], venv, seed=tr["seed"], device="cpu", verbose=0,
                                 tensorboard_log=str(out / "tb"), policy_kwargs=tr["policy_kwargs"] or None,
                                 **hyperparams)
            except (ValueError, TypeError, AssertionError, RuntimeError) as exc:
                raise ConfigError(f"train.hyperparams / train.policy_kwargs: {tr['algo'].upper()} refuses them: "
                                  f"{' '.join(str(exc).split())}") from None
        # ------------------------------------------------------------ the run directory
        if start is None:
            _refuse_existing(out, overwrite)
        out.mkdir(parents=True, exist_ok=True)
        lock = RunLock(out / LOCK_NAME, f"run directory {out}", log=log).acquire()     # raises LockError
        if start is None:
            _refuse_existing(out, overwrite)            # again, now that no one else can write
            for name in RUN_FILES if overwrite else ():
                f = out / name
                if f.is_dir():
                    shutil.rmtree(f)
                elif f.exists():
                    f.unlink()
        _write_text(out / "config.yaml", yaml.safe_dump(cfg, sort_keys=False))
        if start is not None:
            log(f"resumed from {start.model} at {model.num_timesteps} steps"
                + (f" (normalisation statistics {start.stats.name})" if start.stats is not None else ""))
        elif tr.get("pretrain"):
            pretrained = pretrain(model, venv, cfg, tr["pretrain"], log=log)
        if isinstance(venv, VecNormalize):
            eval_env = VecNormalize(eval_env, norm_obs=venv.norm_obs, norm_reward=False, training=False)
        done0 = int(model.num_timesteps)
        remaining = max(0, int(tr["total_timesteps"]) - done0)
        eval_cb = EvalCallback(eval_env, n_eval_episodes=tr["eval_episodes"],
                               eval_freq=max(1, tr["eval_freq"] // tr["n_envs"]), log_path=str(out / "eval"),
                               best_model_save_path=None, deterministic=True, verbose=0)
        if start is not None:
            n_old = seed_eval_history(eval_cb, start.eval_file(), out / "eval" / "evaluations.npz", done0, log=log)
            if n_old:
                log(f"kept {n_old} earlier evaluation(s) up to {done0} steps in {out / 'eval' / 'evaluations.npz'}")
        bar = progress if isinstance(progress, Progress) else Progress(
            tr["total_timesteps"], f"train {out.name} ({tr['algo']}, {cfg['env_id']})", unit="steps", initial=done0,
            mode=progress or "off")
        extra = list(callbacks)
        stop = _SignalStop()
        callbacks = [eval_cb, _progress_callback(bar, eval_cb)]
        if tr["checkpoint_freq"]:
            callbacks.append(CheckpointCallback(save_freq=max(1, tr["checkpoint_freq"] // tr["n_envs"]),
                                                save_path=str(out / "checkpoints"), name_prefix="model",
                                                save_vecnormalize=True))
        callbacks += extra + [stop.callback()]
        t0 = time.time()
        if remaining > 0:
            with stop, bar:
                model.learn(total_timesteps=remaining, callback=CallbackList(callbacks), progress_bar=False,
                            reset_num_timesteps=start is None, tb_log_name=tr["algo"])
        else:
            log(f"the checkpoint is already at {done0} >= total_timesteps {tr['total_timesteps']}: nothing to train")
        train_s = time.time() - t0
        if stop.signum is not None:
            ckpt = _save_checkpoint(model, venv, out / "checkpoints")
            name = signal.Signals(stop.signum).name
            raise TrainingInterrupted(f"{name} at {model.num_timesteps} steps: saved the checkpoint {ckpt}; "
                                      f"continue with --resume {out}", stop.signum, int(model.num_timesteps),
                                      str(ckpt))
        model.save(str(out / "model.zip"))
        if isinstance(venv, VecNormalize):
            venv.save(str(out / "vecnormalize.pkl"))
        trained = int(model.num_timesteps) - done0
        run = {"algo": tr["algo"], "env_id": cfg["env_id"], "timesteps": int(model.num_timesteps),
               "trained_timesteps": trained, "resumed_from": None if start is None else str(start.model),
               "train_seconds": round(train_s, 1), "steps_per_second": round(trained / max(train_s, 1e-9), 1),
               "versions": versions(), "command": list(sys.argv)}
        if pretrained is not None:
            run["pretrain"] = pretrained
        _write_text(out / "run.json", json.dumps(run, indent=2))
    except BaseException:
        if created and lock is not None and existing_run(out) is None:
            shutil.rmtree(out, ignore_errors=True)       # nothing of value: leave no half-made directory
        elif created and lock is None and out.is_dir() and not any(out.iterdir()):
            out.rmdir()
        raise
    finally:
        for e in (venv, eval_env):
            if e is not None:
                e.close()
        if lock is not None:
            lock.release()
    log(f"trained {tr['algo'].upper()} on {cfg['env_id']} for {trained} steps ({model.num_timesteps} in all) "
        f"in {train_s:.0f} s ({run['steps_per_second']:.0f} steps/s); saved to {out}")
    run["out"] = str(out)
    return run
