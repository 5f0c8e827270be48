"""Environment configuration: defaults, validation and YAML loading."""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from pathlib import Path

from ..vocal_tracts import canonical_vowel

ACTION_MODES = ("absolute", "delta")
INTERPOLATIONS = ("hold", "ramp")
STARTS = ("phonating", "rest")


@dataclass
class EnvConfig:
    """Options of :class:`larynx_env.envs.LarynxEnv` (keyword arguments or YAML ``env:``).

    Attributes
    ----------
    control_period : float
        Seconds per env step (default 0.01 = 441 samples); a multiple of 5 samples.
    episode_length : float or None
        Seconds until truncation (default: the task's, 0.5 s for all but VoicingGesture-v0).
    window : float
        Analysis window of the observation features, s (default 0.04); >= control_period.
    action_mode : {"absolute", "delta"}
        Absolute activations in [0, 1], or changes in [-1, 1] scaled by ``max_delta``.
    max_delta : float
        Largest change per step in ``"delta"`` mode (activation units, and the same
        fraction of the lung-pressure range).
    interpolation : {"hold", "ramp"}
        Hold the new action over the step, or ramp linearly from the previous one.
    vowel : str
        Vocal tract (``larynx_env.VOWELS`` or alias), default ``"A"`` (/ɑ/).
    noise : bool
        Aspiration noise during episodes (the warm-up is noise-free and cached).
    start : {"phonating", "rest"}
        Start from the cached warm-up steady state, or from the cadaveric rest posture.
    warmup : float
        Warm-up duration, s (default 0.5), with the task's initial activation.
    ps_min, ps_max : float
        Lung-pressure range (Pa) mapped from the 6th action entry in [0, 1].
    params : str or None
        Tissue parameter set.
    spl_distance : float
        Distance (m) of the far-field SPL feature.
    """

    control_period: float = 0.01
    episode_length: float | None = None
    window: float = 0.04
    action_mode: str = "absolute"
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

    def __post_init__(self):
        def need(cond, key, rng):
            if not cond:
                raise ValueError(f"{key}: invalid value {getattr(self, key)!r}; expected {rng}")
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
        need(self.start in STARTS, "start", f"one of {STARTS}")
        need(isinstance(self.warmup, (int, float)) and 0.0 <= self.warmup <= 5.0, "warmup", "seconds in [0, 5]")
        need(isinstance(self.ps_min, (int, float)) and 0.0 <= self.ps_min, "ps_min", "Pa >= 0")
        need(isinstance(self.ps_max, (int, float)) and self.ps_min < self.ps_max <= 10000.0, "ps_max",
             f"Pa in ({self.ps_min}, 10000]")
        need(isinstance(self.spl_distance, (int, float)) and self.spl_distance > 0, "spl_distance", "metres > 0")

    @classmethod
    def from_dict(cls, d: dict) -> "EnvConfig":
        names = {f.name for f in fields(cls)}
        bad = [k for k in d if k not in names]
        if bad:
            raise ValueError(f"env config: unknown key(s) {bad}; valid: {sorted(names)}")
        return cls(**d)

    def to_dict(self) -> dict:
        return asdict(self)


def load_yaml(path) -> dict:
    """Read a YAML config file into a dict (``env:``, ``task:``, ``train:`` sections)."""
    import yaml
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"config: no such file {str(p)!r}")
    with p.open("r", encoding="utf-8") as fh:
        data = yaml.safe_load(fh) or {}
    if not isinstance(data, dict):
        raise ValueError(f"config: {str(p)!r} must hold a mapping at the top level")
    return data
