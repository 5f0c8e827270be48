"""Larynx/PitchTarget-v0 and Larynx/PitchContour-v0: control f0 at a fixed lung pressure."""
from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from ..features import Feature
from .base import CompiledTask, RewardTerm
from .common import (check_number, check_range, effort_of, input_of, log_uniform, pitch_met, pitch_pair,
                     reward_and_success)

_F0 = Feature("target_f0", "Hz", 0.0, 1000.0, "target fundamental frequency")


@njit(cache=True, error_model="numpy")
def _scores(values, targets, cols, action, tol_st, margin_st, coarse_margin_st, success_st, weights, out):
    """PitchTarget's scores of each env: rows pitch, pitch_coarse, effort, reward, success
    (inputs f0, target_f0)."""
    for i in range(values.shape[0]):
        f0 = input_of(values, targets, cols, i, 0)
        target = input_of(values, targets, cols, i, 1)
        out[0, i], out[1, i] = pitch_pair(f0, target, tol_st, margin_st, coarse_margin_st)
        out[2, i] = effort_of(action, i, 0)
        reward_and_success(out, i, weights, pitch_met(f0, target, success_st))


class PitchTargetTask(CompiledTask):
    """Reach and hold a target f0, drawn log-uniformly per episode, at a fixed lung pressure.

    Five muscle activations; the lung pressure is held at ``lung_pressure`` (1.4 kPa).
    The default range 90–250 Hz is well inside what constant activations reach at
    1.4 kPa with LCA = IA = 0.5 and vowel /ɑ/ (CT/TA swept 0–1: voiced f0 from 82 to
    335 Hz; e.g. CT/TA 0.1/0.6 → 89 Hz, 0.2/0.3 → 186 Hz, 0.5/0.2 → 258 Hz).

    | term | weight | value |
    |---|---|---|
    | pitch | 0.6 | tolerance(\\|f0 error\\| in semitones, bounds (0, ``tol_st`` = 0.25), margin ``margin_st`` = 1.5 st, gaussian) |
    | pitch_coarse | 0.4 | the same with margin ``coarse_margin_st`` = 8 st (a wide basin) |
    | effort | −0.05 | mean squared activation of the five muscles |

    Unvoiced steps count as an error of 48 st. Success: \\|error\\| < ``success_st`` = 1 st.
    Observation: the phonation features plus ``target_f0`` (Hz).

    ## Version History

    * v0: initial version (larynx-env 0.1.0).
    """

    name = "PitchTarget"
    target_features = (_F0,)
    inputs = ("f0", "target_f0")

    @dataclass
    class Config(CompiledTask.Config):
        initial_activation: tuple = (0.5, 0.5, 0.0, 0.2, 0.3)
        f0_range: tuple = (90.0, 250.0)   # Hz
        tol_st: float = 0.25
        margin_st: float = 1.5
        coarse_margin_st: float = 8.0
        success_st: float = 1.0

    @classmethod
    def reward_terms(cls):
        return (RewardTerm("pitch", 0.6, "tolerance of the f0 error: 1 within tol_st (0.25 st), 0.1 at 1.5 st more"),
                RewardTerm("pitch_coarse", 0.4, "the same with an 8 st margin (wide basin)"),
                RewardTerm("effort", -0.05, "mean squared activation"))

    def validate(self):
        super().validate()
        c = self.config
        c.f0_range = check_range("f0_range", c.f0_range, 30.0, 1000.0)
        c.tol_st = check_number("tol_st", c.tol_st, 0.0, 48.0)
        c.margin_st = check_number("margin_st", c.margin_st, 0.0, 48.0, lo_open=True)
        c.coarse_margin_st = check_number("coarse_margin_st", c.coarse_margin_st, 0.0, 48.0, lo_open=True)
        c.success_st = check_number("success_st", c.success_st, 0.0, 48.0, lo_open=True)

    def draw_targets(self, rng, context):
        return {"target_f0": log_uniform(rng, *self.config.f0_range)}

    def fill(self, values, targets, cols, action, weights, lung_pressure, out):
        c = self.config
        _scores(values, targets, cols, action, c.tol_st, c.margin_st, c.coarse_margin_st, c.success_st, weights, out)


CONTOURS = ("glide_up", "glide_down", "rise_fall", "fall_rise")


class PitchContourTask(PitchTargetTask):
    """Follow a time-varying f0 contour (glides, rise-fall, fall-rise) drawn per episode.

    The contour starts at f_a and moves to f_b (glides) or to f_b and back (rise-fall,
    fall-rise) over ``duration`` (default: the episode), log-linearly in time, with f_a,
    f_b log-uniform in ``f0_range`` (90–250 Hz) and at least ``min_span_st`` (3 st) apart.
    Observations hold the current target ``target_f0`` and the target ``lookahead``
    (50 ms) ahead, ``target_f0_next``. Lung pressure fixed at 1.4 kPa.

    | term | weight | value |
    |---|---|---|
    | pitch | 0.6 | tolerance(\\|f0 − current target\\| in semitones, bounds (0, 0.25), margin 1.5 st) |
    | pitch_coarse | 0.4 | the same with margin 8 st |
    | effort | −0.05 | mean squared activation |

    Success: \\|error\\| < 1 st at the step.

    ## Version History

    * v0: initial version (larynx-env 0.1.0).
    """

    name = "PitchContour"
    fixed_targets = False
    target_features = (_F0, Feature("target_f0_next", "Hz", 0.0, 1000.0, "target f0 one lookahead ahead"))

    @dataclass
    class Config(PitchTargetTask.Config):
        contours: tuple = CONTOURS
        min_span_st: float = 3.0
        lookahead: float = 0.05       # s
        duration: float | None = None  # s over which the contour is laid out (default: episode length)

    def __init__(self, **options):
        super().__init__(**options)
        self._kind, self._fa, self._fb, self._duration = "glide_up", 120.0, 180.0, 0.5

    def validate(self):
        super().validate()
        c = self.config
        contours = [c.contours] if isinstance(c.contours, str) else c.contours
        try:
            contours = tuple(contours)
        except TypeError:
            contours = ()
        bad = [k for k in contours if k not in CONTOURS]
        if bad or not contours:
            raise ValueError(f"contours: expected a non-empty list of {CONTOURS}, got {c.contours!r}")
        c.contours = contours
        span = 12.0 * math.log2(c.f0_range[1] / c.f0_range[0])
        c.min_span_st = check_number("min_span_st", c.min_span_st, 0.0, span)
        c.lookahead = check_number("lookahead", c.lookahead, 0.0, 10.0)
        if c.duration is not None:
            c.duration = check_number("duration", c.duration, 0.0, 100.0, lo_open=True)

    def draw_targets(self, rng, context):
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
        self._duration = float(self.config.duration or context.episode_length)
        return self._at(0.0)

    @property
    def contour(self) -> tuple[str, float, float]:
        """(kind, f_a, f_b) of the current episode."""
        return self._kind, self._fa, self._fb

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
