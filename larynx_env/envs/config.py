"""Environment configuration: defaults, validation and YAML loading."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from ..constants import FS
from ..presets import LESIONS
from ..registration import ENV_IDS, task_of
from ..variability import variability_levels
from ..vocal_tracts import canonical_vowel
from .tasks import TASKS, make_task

ACTION_MODES = ("absolute", "delta")
_NUMBER_FIELDS = ("control_period", "episode_length", "window", "max_delta", "warmup", "ps_min", "ps_max",
                  "spl_distance")
INTERPOLATIONS = ("hold", "ramp")
STARTS = ("phonating", "rest")


class UnknownOptionError(TypeError, ValueError):
    """An unknown env option (keyword argument): a ``TypeError``, as Python raises for an
    unexpected keyword (what wrappers such as TorchRL's ``GymEnv`` catch to drop a keyword
    the env does not take, e.g. ``frameskip``), and a ``ValueError`` as before (so that
    code catching the earlier ``ValueError`` still does; cf. ``io.UnsupportedOperation``)."""


@dataclass
class EnvConfig:
    """Options of :class:`larynx_env.envs.LarynxEnv` (keyword arguments or YAML ``env:``).

    Attributes
    ----------
    control_period : float
        Seconds per env step (default 0.01 = 441 samples at 44.1 kHz), rounded to whole samples (to a multiple of 5 samples for Posture-v0).
    episode_length : float or None
        Seconds until truncation (default null: the task's, 0.5 s; 1.2 s for VoicingGesture).
    window : float
        Analysis window of the observation features, s (default 0.04; at least one control period).
    action_mode : {"absolute", "delta"}
        Absolute activations in [0, 1], or changes in [-1, 1] scaled by ``max_delta``.
    normalize_action : bool
        Action space ``Box(-1, 1)`` in both modes (MyoSuite's convention): in absolute mode −1 → 0 and 1 → 1 linearly; delta mode is unchanged.
    max_delta : float
        Largest change per step in ``"delta"`` mode (activation units, and the same fraction of the lung-pressure range).
    interpolation : {"hold", "ramp"}
        Hold the new action over the step, or ramp linearly from the previous one.
    vowel : str
        Vocal tract (``larynx_env.VOWELS`` or alias), default ``"A"`` (/ɑ/).
    noise : bool
        Aspiration noise during episodes (the warm-up is noise-free and cached).
    start : {"phonating", "rest"}
        Start from the cached warm-up steady state, or from the rest posture (S0) with the lung-pressure onset ramp.
    warmup : float
        Warm-up duration, s (default 0.5), at the task's initial activation and lung pressure.
    ps_min, ps_max : float
        Lung-pressure range (Pa) mapped from the 6th action entry in [0, 1] (default 0–2500 Pa).
    params : str or None
        Tissue stress parameter set (default null = ``Alzamendi2020``; ``PaperTableA1``, ``Titze2006``, ``Palaparthi2019``).
    spl_distance : float
        Distance (m) of the far-field SPL feature (default 0.3).
    bilateral : bool
        Two posture models and two folds with 10 muscle actions (left, right) (default false).
    lesion : str or None
        A lesion of ``larynx_env.presets.LESIONS`` (e.g. ``left_rln``; implies ``bilateral``): the lesioned muscles ignore the agent.
    variability : None, "typical" or mapping
        Physiological variability of the simulator's inputs during episodes (:mod:`larynx_env.variability`;
        default null = off, the deterministic model), seeded by ``reset(seed=...)``.
    text_info : bool
        Add the text entries of bilateral envs' ``info``: ``lesion`` (the lesion's name, ``"none"`` without one) and ``lesioned_muscles`` (tuple of ``"<side>_<muscle>"``); default false: every ``info`` entry is a number (``lesion_id`` numbers the lesion), as array-based RL libraries (TorchRL, skrl) read them.
    clinical_info : bool
        Add ``info["clinical"]`` (:func:`larynx_env.clinical.measures` of the episode: Praat jitter, shimmer, HNR, CPPS, doses, RFF) at the last step of each episode of a phonation task (slow: seconds per episode; default false).
    """

    control_period: float = 0.01
    episode_length: float | None = None
    window: float = 0.04
    action_mode: str = "absolute"
    normalize_action: bool = False
    max_delta: float = 0.05
    interpolation: str = "hold"
    vowel: str = "A"
    noise: bool = True
    start: str = "phonating"
    warmup: float = 0.5
    ps_min: float = 0.0
    ps_max: float = 2500.0
    params: str | None = None
    spl_distance: float = 0.3
    bilateral: bool = False
    lesion: str | None = None
    variability: object = None
    text_info: bool = False
    clinical_info: bool = False

    def __post_init__(self):
        def need(cond, key, rng):
            if not cond:
                raise ValueError(f"{key}: invalid value {getattr(self, key)!r}; expected {rng}")
        for f in fields(self):        # numbers (NumPy's scalars too): no bools, no NaN
            v = getattr(self, f.name)
            if f.name in _NUMBER_FIELDS and v is not None:
                need(isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)
                     and math.isfinite(v), f.name, "a finite number")
                setattr(self, f.name, float(v))
            elif isinstance(v, np.bool_):                # a NumPy bool for a true/false option
                setattr(self, f.name, bool(v))
        need(self.params is None or isinstance(self.params, str), "params", "a tissue parameter set name or null")
        need(isinstance(self.vowel, str), "vowel", "a vowel name (larynx_env.VOWELS)")
        need(isinstance(self.control_period, (int, float)) and 5 / 44100 <= self.control_period <= 1.0,
             "control_period", "seconds in [5/44100, 1]")
        need(self.episode_length is None or isinstance(self.episode_length, (int, float))
             and self.episode_length >= self.control_period,
             "episode_length", f"seconds >= control_period ({self.control_period})")
        need(isinstance(self.window, (int, float)) and 0.005 <= self.window <= 1.0, "window", "seconds in [0.005, 1]")
        need(self.action_mode in ACTION_MODES, "action_mode", f"one of {ACTION_MODES}")
        need(isinstance(self.max_delta, (int, float)) and 0 < self.max_delta <= 1, "max_delta", "a number in (0, 1]")
        need(self.interpolation in INTERPOLATIONS, "interpolation", f"one of {INTERPOLATIONS}")
        self.vowel = canonical_vowel(self.vowel)
        need(isinstance(self.noise, bool), "noise", "true or false")
        need(isinstance(self.normalize_action, bool), "normalize_action", "true or false")
        need(self.start in STARTS, "start", f"one of {STARTS}")
        need(isinstance(self.warmup, (int, float)) and 0.0 <= self.warmup <= 5.0, "warmup", "seconds in [0, 5]")
        need(isinstance(self.ps_min, (int, float)) and 0.0 <= self.ps_min, "ps_min", "Pa >= 0")
        need(isinstance(self.ps_max, (int, float)) and self.ps_min < self.ps_max <= 10000.0, "ps_max",
             f"Pa in ({self.ps_min}, 10000]")
        need(isinstance(self.spl_distance, (int, float)) and self.spl_distance > 0, "spl_distance", "metres > 0")
        need(isinstance(self.bilateral, bool), "bilateral", "true or false")
        need(self.lesion is None or self.lesion in LESIONS, "lesion", f"null or one of {sorted(LESIONS)}")
        variability_levels(self.variability)           # raises ValueError naming the bad level
        if hasattr(self.variability, "to_dict"):
            self.variability = self.variability.to_dict()
        need(isinstance(self.text_info, bool), "text_info", "true or false")
        need(isinstance(self.clinical_info, bool), "clinical_info", "true or false")

    @classmethod
    def from_dict(cls, d: dict) -> "EnvConfig":
        """The config of the fields in ``d``; an unknown key raises :class:`UnknownOptionError`
        (a ``TypeError`` and a ``ValueError``) naming it and the valid keys."""
        if not isinstance(d, dict):
            raise ValueError(f"env config: expected a mapping of EnvConfig fields, got {d!r}")
        names = {f.name for f in fields(cls)}
        bad = [k for k in d if k not in names]
        if bad:
            what = (f"an unexpected keyword argument {bad[0]!r}" if len(bad) == 1 else
                    "unexpected keyword arguments " + ", ".join(repr(k) for k in bad))
            raise UnknownOptionError(f"LarynxEnv got {what} (unknown env config key(s) {bad}); "
                                     f"valid: {sorted(names)}")
        return cls(**d)

    def to_dict(self) -> dict:
        return asdict(self)


def control_samples(control_period: float, phonation: bool = True) -> int:
    """Samples (44.1 kHz) per env step: ``control_period`` rounded, to a multiple of 5 without phonation."""
    n = int(round(control_period * FS))
    if n % 5 and not phonation:
        # keep posture steps aligned: a step is a whole number of posture periods
        n = 5 * max(1, round(n / 5))
    return n


def gym_make_kwargs(env_id: str, env: dict) -> dict:
    """``gymnasium.make`` keyword arguments from an ``env:`` section (EnvConfig fields).

    Under ``gymnasium.make`` the episode length is ``max_episode_steps`` (Gymnasium's
    ``TimeLimit``), so a given ``episode_length`` (s) becomes ``max_episode_steps`` (steps of
    ``control_period``); the other fields pass through unchanged.
    """
    kwargs = dict(env)
    length = kwargs.pop("episode_length", None)
    if length is not None:
        cfg = EnvConfig.from_dict(env)
        task = TASKS.get(task_of(env_id))
        n_sub = control_samples(cfg.control_period, task.phonation if task is not None else True)
        kwargs["max_episode_steps"] = max(1, int(round(cfg.episode_length / (n_sub / FS))))
    return kwargs


def load_yaml(path) -> dict:
    """Read a YAML config file into a dict (``env_id``, ``env:``, ``task:``, ``train:``).

    A missing file, a YAML syntax error or an unknown tag raises a one-line ``ValueError``
    naming the file (and the line and column of the error).
    """
    import yaml
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"config: no such file {str(p)!r}")
    try:
        with p.open("r", encoding="utf-8") as fh:
            data = yaml.safe_load(fh) or {}
    except UnicodeDecodeError as exc:
        raise ValueError(f"config {str(p)!r}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"config {str(p)!r}: {_yaml_error(exc)}") from None
    if not isinstance(data, dict):
        raise ValueError(f"config: {str(p)!r} must hold a mapping at the top level")
    return data


def _yaml_error(exc) -> str:
    """One line from a PyYAML error: ``line L, column C: problem (context)``."""
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    context = getattr(exc, "context", None)
    msg = f"{where}{problem}" + (f" ({context})" if context else "")
    return " ".join(msg.split())


#: top-level keys of a YAML config: ``env_id`` and the ``env:`` / ``task:`` sections;
#: ``train:`` and ``eval:`` belong to the training and evaluation scripts and are ignored here
CONFIG_KEYS = ("env_id", "env", "task", "train", "eval", "description")


def env_args_from_config(config) -> tuple[str, dict]:
    """``(env_id, kwargs)`` for ``gymnasium.make(env_id, **kwargs)`` from a config file or dict.

    ``episode_length`` (s) of the ``env:`` section becomes ``max_episode_steps`` (steps; see
    :func:`gym_make_kwargs`).

    The config has a top-level ``env_id`` (e.g. ``Larynx/PitchTarget-v0``), an ``env:``
    section of :class:`EnvConfig` fields and a ``task:`` section of task options (the
    task's ``Config`` fields, including ``weights:``); both sections may be empty or
    missing. Training configs add ``train:`` (ignored here). Unknown keys raise
    ``ValueError`` naming them, and so do invalid values (the task options and the env
    config are validated here; no simulation runs).
    """
    data = load_yaml(config) if not isinstance(config, dict) else config
    bad = [k for k in data if k not in CONFIG_KEYS]
    if bad:
        raise ValueError(f"config: unknown top-level key(s) {bad}; valid: {list(CONFIG_KEYS)}")
    env_id = data.get("env_id")
    if not isinstance(env_id, str) or env_id not in ENV_IDS:
        raise ValueError(f"env_id: expected one of {', '.join(ENV_IDS)}, got {env_id!r}")
    env = data.get("env") or {}
    if not isinstance(env, dict):
        raise ValueError(f"env: expected a mapping of EnvConfig fields, got {env!r}")
    if "id" in env:
        raise ValueError("env: unknown key 'id' (the env id is the top-level key env_id)")
    try:
        EnvConfig.from_dict(env)
    except ValueError as exc:
        raise ValueError(f"config env: {exc}") from None
    task = data.get("task") or {}
    if not isinstance(task, dict):
        raise ValueError(f"task: expected a mapping of task options, got {task!r}")
    name = env_id.split("/", 1)[1].rsplit("-v", 1)[0]
    try:
        make_task(name, **task)
    except ValueError as exc:
        raise ValueError(f"config task: {exc}") from None
    kwargs = gym_make_kwargs(env_id, env)
    if task:
        kwargs["task_options"] = dict(task)
    return env_id, kwargs


def make_from_config(config, render_mode=None, **overrides):
    """Build the environment described by a YAML config file (path) or an equivalent dict.

    The config holds ``env_id``, ``env:`` and ``task:`` (see :func:`env_args_from_config`);
    training configs (with ``train:``) work as well. ``overrides`` replace entries of the
    ``env:`` section (EnvConfig fields). Returns the env made by ``gymnasium.make`` (with
    its standard wrappers).

    Example::

        env = make_from_config("larynx_env/configs/env_pitch_target.yaml", episode_length=1.0)
    """
    import gymnasium as gym
    data = load_yaml(config) if not isinstance(config, dict) else dict(config)
    if overrides:
        env = data.get("env")
        data["env"] = {**(env if isinstance(env, dict) else {}), **overrides}
    env_id, kwargs = env_args_from_config(data)
    return gym.make(env_id, render_mode=render_mode, **kwargs)
