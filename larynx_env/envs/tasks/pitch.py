"""Larynx/PitchTarget-v0 and Larynx/PitchContour-v0: control f0 at a fixed lung pressure."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..features import Feature
from ..rewards import semitones
from .base import RewardTerm, Task
from .common import check_range, effort, log_uniform, pitch_terms

_F0 = Feature("target_f0", "Hz", 0.0, 1000.0, "target fundamental frequency")


class PitchTargetTask(Task):
    """Reach and hold a target f0, drawn log-uniformly per episode, at a fixed lung pressure.

    The default range 90–250 Hz at 1.4 kPa lies inside what the model reaches (Fig. 7
    maps: roughly 70–320 Hz at 0.8–2 kPa for /ɑ/).

    | term | weight | value |
    |---|---|---|
    | pitch | 0.6 | tolerance(abs f0 error in semitones, (0, tol_st), margin 1.5 st) |
    | pitch_coarse | 0.4 | the same with margin 8 st (a wide basin) |
    | effort | −0.05 | mean squared activation |

    Unvoiced steps count as an error of 48 st. Success: abs error < 1 semitone.
    """

    name = "PitchTarget"
    target_features = (_F0,)

    @dataclass
    class Config(Task.Config):
        initial_activation: tuple = (0.5, 0.5, 0.0, 0.2, 0.3)
        f0_range: tuple = (90.0, 250.0)   # Hz
        tol_st: float = 0.25
        success_st: float = 1.0

    @classmethod
    def reward_terms(cls):
        return (RewardTerm("pitch", 0.6, "f0 within a fraction of a semitone of the target"),
                RewardTerm("pitch_coarse", 0.4, "f0 within several semitones of the target"),
                RewardTerm("effort", -0.05, "mean squared activation"))

    def __init__(self, **options):
        super().__init__(**options)
        self.config.f0_range = check_range("f0_range", self.config.f0_range, 30.0, 1000.0)

    def draw_targets(self, rng, env):
        return {"target_f0": log_uniform(rng, *self.config.f0_range)}

    def terms(self, feats, targets, action, lung_pressure):
        t = pitch_terms(feats["f0"], targets["target_f0"], self.config.tol_st, 1.5, 8.0)
        t["effort"] = effort(action)
        return t

    def success(self, feats, targets):
        return abs(semitones(feats["f0"], targets["target_f0"])) < self.config.success_st


CONTOURS = ("glide_up", "glide_down", "rise_fall", "fall_rise")


class PitchContourTask(PitchTargetTask):
    """Follow a time-varying f0 contour (glides, rise-fall, fall-rise) drawn per episode.

    The contour starts at f_a and moves to f_b (glides) or to f_b and back (rise-fall,
    fall-rise) over the episode, with f_a, f_b log-uniform in ``f0_range`` and at least
    ``min_span_st`` apart. Observations hold the current target and the target
    ``lookahead`` seconds ahead. Reward terms as PitchTarget-v0.
    """

    name = "PitchContour"
    target_features = (_F0, Feature("target_f0_next", "Hz", 0.0, 1000.0, "target f0 one lookahead ahead"))

    @dataclass
    class Config(PitchTargetTask.Config):
        contours: tuple = CONTOURS
        min_span_st: float = 3.0
        lookahead: float = 0.05       # s
        duration: float | None = None  # s over which the contour is laid out (default: episode length)

    def __init__(self, **options):
        super().__init__(**options)
        bad = [c for c in self.config.contours if c not in CONTOURS]
        if bad or not self.config.contours:
            raise ValueError(f"contours: unknown {bad}; valid: {CONTOURS}")
        self._kind, self._fa, self._fb = "glide_up", 120.0, 180.0

    def draw_targets(self, rng, env):
        kind = self.config.contours[int(rng.integers(len(self.config.contours)))]
        lo, hi = self.config.f0_range
        span = self.config.min_span_st
        for _ in range(100):
            fa, fb = log_uniform(rng, lo, hi), log_uniform(rng, lo, hi)
            if abs(12 * math.log2(fb / fa)) >= span:
                break
        if kind in ("glide_up", "rise_fall") and fb < fa or kind in ("glide_down", "fall_rise") and fb > fa:
            fa, fb = fb, fa
        self._kind, self._fa, self._fb = kind, fa, fb
        self._duration = float(self.config.duration or env.episode_length)
        return self._at(0.0)

    def _f0(self, t: float) -> float:
        x = min(max(t / self._duration, 0.0), 1.0)
        if self._kind in ("rise_fall", "fall_rise"):
            x = 1.0 - abs(2.0 * x - 1.0)
        la, lb = math.log(self._fa), math.log(self._fb)
        return math.exp(la + (lb - la) * x)

    def _at(self, t):
        return {"target_f0": self._f0(t), "target_f0_next": self._f0(t + self.config.lookahead)}

    def current_targets(self, t):
        return self._at(t)
