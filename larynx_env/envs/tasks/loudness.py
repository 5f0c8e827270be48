"""Larynx/LoudnessTarget-v0 and Larynx/PitchLoudness-v0: targets with breathing control."""
from __future__ import annotations

from dataclasses import dataclass

from ..features import Feature
from ..rewards import semitones
from .base import RewardTerm, Task
from .common import check_range, effort, log_uniform, loudness_terms, pitch_terms

SPL_TARGET = Feature("target_spl", "dB", 0.0, 150.0, "target far-field SPL")
F0_TARGET = Feature("target_f0", "Hz", 0.0, 1000.0, "target fundamental frequency")


class LoudnessTargetTask(Task):
    """Reach a target far-field SPL (dB at ``spl_distance``) with the lung pressure as 6th action.

    The default range 70–95 dB at 0.3 m is what the model reaches over 0.5–2.5 kPa for
    moderate adduction (e.g. a_I at /ɑ/: 79 dB at 0.8 kPa, 95 dB at 2.5 kPa).

    | term | weight | value |
    |---|---|---|
    | loudness | 0.6 | tolerance(abs SPL error, (0, tol_db), margin 4 dB) |
    | loudness_coarse | 0.4 | the same with margin 15 dB |
    | effort | −0.05 | mean squared activation |

    Success: abs SPL error < 2 dB.
    """

    name = "LoudnessTarget"
    controls_breathing = True
    target_features = (SPL_TARGET,)

    @dataclass
    class Config(Task.Config):
        initial_activation: tuple = (0.5, 0.5, 0.0, 0.2, 0.3)
        spl_range: tuple = (70.0, 95.0)   # dB
        tol_db: float = 0.5
        success_db: float = 2.0

    @classmethod
    def reward_terms(cls):
        return (RewardTerm("loudness", 0.6, "SPL within a fraction of a dB of the target"),
                RewardTerm("loudness_coarse", 0.4, "SPL within several dB of the target"),
                RewardTerm("effort", -0.05, "mean squared activation"))

    def __init__(self, **options):
        super().__init__(**options)
        self.config.spl_range = check_range("spl_range", self.config.spl_range, 0.0, 150.0)

    def draw_targets(self, rng, env):
        return {"target_spl": float(rng.uniform(*self.config.spl_range))}

    def terms(self, feats, targets, action, lung_pressure):
        t = loudness_terms(feats["spl"], targets["target_spl"], self.config.tol_db, 4.0, 15.0)
        t["effort"] = effort(action)
        return t

    def success(self, feats, targets):
        return feats["spl"] > 0 and abs(feats["spl"] - targets["target_spl"]) < self.config.success_db


class PitchLoudnessTask(Task):
    """Reach a target f0 and a target far-field SPL together (lung pressure is the 6th action).

    | term | weight | value |
    |---|---|---|
    | pitch | 0.3 | f0 error tolerance, margin 1.5 st |
    | pitch_coarse | 0.2 | f0 error tolerance, margin 8 st |
    | loudness | 0.3 | SPL error tolerance, margin 4 dB |
    | loudness_coarse | 0.2 | SPL error tolerance, margin 15 dB |
    | effort | −0.05 | mean squared activation |

    Success: f0 within 1 semitone and SPL within 2 dB.
    """

    name = "PitchLoudness"
    controls_breathing = True
    target_features = (F0_TARGET, SPL_TARGET)

    @dataclass
    class Config(Task.Config):
        initial_activation: tuple = (0.5, 0.5, 0.0, 0.2, 0.3)
        f0_range: tuple = (100.0, 220.0)
        spl_range: tuple = (75.0, 92.0)
        tol_st: float = 0.25
        tol_db: float = 0.5
        success_st: float = 1.0
        success_db: float = 2.0

    @classmethod
    def reward_terms(cls):
        return (RewardTerm("pitch", 0.3, "f0 within a fraction of a semitone of the target"),
                RewardTerm("pitch_coarse", 0.2, "f0 within several semitones"),
                RewardTerm("loudness", 0.3, "SPL within a fraction of a dB"),
                RewardTerm("loudness_coarse", 0.2, "SPL within several dB"),
                RewardTerm("effort", -0.05, "mean squared activation"))

    def __init__(self, **options):
        super().__init__(**options)
        self.config.f0_range = check_range("f0_range", self.config.f0_range, 30.0, 1000.0)
        self.config.spl_range = check_range("spl_range", self.config.spl_range, 0.0, 150.0)

    def draw_targets(self, rng, env):
        return {"target_f0": log_uniform(rng, *self.config.f0_range),
                "target_spl": float(rng.uniform(*self.config.spl_range))}

    def goal_terms(self, feats, targets):
        t = pitch_terms(feats["f0"], targets["target_f0"], self.config.tol_st, 1.5, 8.0)
        t.update(loudness_terms(feats["spl"], targets["target_spl"], self.config.tol_db, 4.0, 15.0))
        return t

    def terms(self, feats, targets, action, lung_pressure):
        t = self.goal_terms(feats, targets)
        t["effort"] = effort(action)
        return t

    def success(self, feats, targets):
        return (abs(semitones(feats["f0"], targets["target_f0"])) < self.config.success_st
                and feats["spl"] > 0 and abs(feats["spl"] - targets["target_spl"]) < self.config.success_db)
