"""Task interface: targets, reward terms and episode end (the simulator knows none of them)."""
from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from ..features import Feature


@dataclass(frozen=True)
class RewardTerm:
    """One reward term: its name, weight and what it measures (for docs and ``info``)."""

    name: str
    weight: float
    description: str


class Task:
    """Base class of the larynx tasks.

    A task owns its targets (drawn from the env's ``np_random`` at reset), the reward
    terms and weights, the lung-pressure policy and the episode end. Subclasses set the
    class attributes and implement :meth:`draw_targets` and :meth:`terms`.

    Class attributes
    ----------------
    name : str
        Registered name (``Larynx/<name>-v0``).
    phonation : bool
        False for posture-only tasks (no vocal-fold oscillation is simulated).
    controls_breathing : bool
        True when the 6th action entry sets the lung pressure.
    target_features : tuple of Feature
        Targets appended to the observation.
    """

    name = "Task"
    default_episode_length = 0.5
    phonation = True
    controls_breathing = False
    target_features: tuple = ()

    @dataclass
    class Config:
        """Task options (settable from YAML under ``task:``)."""

        lung_pressure: float = 1400.0           # Pa, when the task does not control breathing
        initial_activation: tuple = (0.5, 0.5, 0.0, 0.3, 0.4)
        initial_lung_pressure: float = 1400.0   # Pa, warm-up pressure with breathing control
        weights: dict = field(default_factory=dict)

    def __init__(self, **options):
        names = {f.name for f in fields(self.Config)}
        bad = [k for k in options if k not in names]
        if bad:
            raise ValueError(f"task option(s) {bad} not understood by {self.name}; valid: {sorted(names)}")
        self.config = self.Config(**options)
        w = dict(self.default_weights())
        unknown = [k for k in self.config.weights if k not in w]
        if unknown:
            raise ValueError(f"weights: unknown reward term(s) {unknown} for {self.name}; valid: {sorted(w)}")
        w.update({k: float(v) for k, v in self.config.weights.items()})
        self.weights = w
        a0 = np.asarray(self.config.initial_activation, dtype=float)
        if a0.shape != (5,) or np.any(~np.isfinite(a0)) or np.any(a0 < 0) or np.any(a0 > 1):
            raise ValueError("initial_activation: expected 5 numbers in [0, 1] (LCA, IA, PCA, CT, TA)")
        self.targets: dict[str, float] = {}

    # ------------------------------------------------------------------ interface
    @classmethod
    def reward_terms(cls) -> tuple[RewardTerm, ...]:
        """The reward terms with their default weights (documentation and ``info``)."""
        return ()

    @classmethod
    def default_weights(cls) -> dict[str, float]:
        return {t.name: t.weight for t in cls.reward_terms()}

    def initial_activation(self) -> np.ndarray:
        return np.asarray(self.config.initial_activation, dtype=float)

    def lung_pressure(self) -> float:
        """Lung pressure for the warm-up, and for every step if breathing is not controlled (Pa)."""
        return self.config.initial_lung_pressure if self.controls_breathing else self.config.lung_pressure

    def draw_targets(self, rng: np.random.Generator, env) -> dict[str, float]:
        """Draw the episode's targets; ``env`` gives access to the model if needed."""
        return {}

    def current_targets(self, t: float) -> dict[str, float]:
        """Targets at episode time ``t`` (s); constant by default."""
        return dict(self.targets)

    def terms(self, feats: dict, targets: dict, action: np.ndarray, lung_pressure: float) -> dict[str, float]:
        """Reward term values (each bounded, in [0, 1]) for this step."""
        return {}

    def reward(self, terms: dict[str, float]) -> float:
        return float(sum(self.weights[k] * v for k, v in terms.items()))

    def success(self, feats: dict, targets: dict) -> bool:
        """Whether the step meets the task's goal (for evaluation)."""
        return False

    def reset(self, rng: np.random.Generator, env) -> None:
        self.targets = self.draw_targets(rng, env)
