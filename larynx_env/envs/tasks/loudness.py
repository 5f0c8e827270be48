"""Larynx/LoudnessTarget-v0 and Larynx/PitchLoudness-v0: targets with breathing control."""
from __future__ import annotations

from dataclasses import dataclass

from numba import njit

from ..features import Feature
from .base import CompiledTask, RewardTerm
from .common import (check_number, check_range, effort_of, input_of, log_uniform, loudness_pair, pitch_met,
                     pitch_pair, reward_and_success)

SPL_TARGET = Feature("target_spl", "dB", 0.0, 150.0, "target far-field SPL")
F0_TARGET = Feature("target_f0", "Hz", 0.0, 1000.0, "target fundamental frequency")

#: the inputs of the pitch-and-loudness goal, the first four of each task's that has it (:func:`goal_of`)
GOAL_INPUTS = ("f0", "target_f0", "spl", "target_spl")


@njit(inline="always", error_model="numpy")
def loud_enough(spl, target, success_db):
    """Whether one env sounds (SPL > 0 dB) within ``success_db`` of its target SPL (an
    inlined block)."""
    return spl > 0.0 and abs(spl - target) < success_db


@njit(cache=True, error_model="numpy")
def _loudness_scores(values, targets, cols, action, tol_db, margin_db, coarse_margin_db, success_db, weights, out):
    """LoudnessTarget's scores of each env: rows loudness, loudness_coarse, effort, reward,
    success (inputs spl, target_spl)."""
    for i in range(values.shape[0]):
        spl = input_of(values, targets, cols, i, 0)
        target = input_of(values, targets, cols, i, 1)
        out[0, i], out[1, i] = loudness_pair(spl, target, tol_db, margin_db, coarse_margin_db)
        out[2, i] = effort_of(action, i, 0)
        reward_and_success(out, i, weights, loud_enough(spl, target, success_db))


@njit(inline="always", error_model="numpy")
def goal_of(values, targets, cols, i):
    """Env ``i``'s inputs of the goal: f0, target_f0, spl, target_spl (inputs 0-3; an
    inlined block)."""
    return (input_of(values, targets, cols, i, 0), input_of(values, targets, cols, i, 1),
            input_of(values, targets, cols, i, 2), input_of(values, targets, cols, i, 3))


@njit(inline="always", error_model="numpy")
def goal_block(out, i, f0, target_f0, spl, target_spl, tol_st, margin_st, coarse_margin_st, tol_db, margin_db,
               coarse_margin_db):
    """Rows 0-3 of env ``i``'s terms: pitch, pitch_coarse, loudness, loudness_coarse (an
    inlined block of the pitch-and-loudness tasks' terms)."""
    out[0, i], out[1, i] = pitch_pair(f0, target_f0, tol_st, margin_st, coarse_margin_st)
    out[2, i], out[3, i] = loudness_pair(spl, target_spl, tol_db, margin_db, coarse_margin_db)


@njit(inline="always", error_model="numpy")
def goal_met(f0, target_f0, spl, target_spl, success_st, success_db):
    """Whether one env's f0 is within ``success_st`` semitones and its SPL within
    ``success_db`` of their targets (an inlined block)."""
    return pitch_met(f0, target_f0, success_st) and loud_enough(spl, target_spl, success_db)


@njit(cache=True, error_model="numpy")
def _pitch_loudness_scores(values, targets, cols, action, tol_st, margin_st, coarse_margin_st, tol_db, margin_db,
                           coarse_margin_db, success_st, success_db, weights, out):
    """PitchLoudness' scores of each env: the goal rows (:func:`goal_block`), effort, reward,
    success (inputs :data:`GOAL_INPUTS`)."""
    for i in range(values.shape[0]):
        f0, target_f0, spl, target_spl = goal_of(values, targets, cols, i)
        goal_block(out, i, f0, target_f0, spl, target_spl, tol_st, margin_st, coarse_margin_st, tol_db, margin_db,
                   coarse_margin_db)
        out[4, i] = effort_of(action, i, 0)
        reward_and_success(out, i, weights, goal_met(f0, target_f0, spl, target_spl, success_st, success_db))


class LoudnessTargetTask(CompiledTask):
    """Reach a target far-field SPL (dB at ``spl_distance``) with the lung pressure as 6th action.

    The target is uniform in ``spl_range`` (70–95 dB at 0.3 m). At the initial posture
    (LCA, IA, PCA, CT, TA = 0.5, 0.5, 0, 0.2, 0.3; vowel /ɑ/) the model gives 58.5 dB at
    0.3 kPa, 77 dB at 0.5 kPa, 86 dB at 0.8 kPa, 92 dB at 1.4 kPa, 95.8 dB at 2.2 kPa
    and 97.5 dB at 2.5 kPa (the default maximum), so the whole range is reachable by the
    lung pressure alone; the muscles change SPL too (e.g. more CT/TA: 82 dB at 1.4 kPa).

    | term | weight | value |
    |---|---|---|
    | loudness | 0.6 | tolerance(\\|SPL error\\| in dB, bounds (0, ``tol_db`` = 0.5), margin ``margin_db`` = 4 dB, gaussian) |
    | loudness_coarse | 0.4 | the same with margin ``coarse_margin_db`` = 15 dB |
    | effort | −0.05 | mean squared activation of the five muscles |

    A silent step (SPL ≤ 0 dB) counts as an error of 100 dB. Success: \\|SPL error\\| <
    ``success_db`` = 2 dB. Observation: the phonation features plus ``target_spl`` (dB);
    in v1 also ``spl_error`` = spl − target_spl (dB, clipped to ±40; −40 when silent).

    ## Version History

    * v1: the observation also holds the signed SPL error ``spl_error`` (task option
      ``error_features``, true in v1). With ``spl`` and ``target_spl`` as separate inputs
      (each with a standard deviation of 7–10 dB after observation normalisation) a 0.1 dB
      error is a ~0.01 difference of two large inputs; given the error itself, PPO
      (benchmark recipe, 300k steps, 50 held-out episodes) reached 0.09 dB on its best seed
      of three instead of 0.20 dB (mean 0.18 ± 0.11 dB against 0.21 ± 0.02 dB; feedback
      controller 0.12 dB), 100 % success throughout. Rewards, dynamics and the other
      observation entries are v0's bit for bit.
    * v0: initial version (larynx-env 0.1.0).
    """

    name = "LoudnessTarget"
    controls_breathing = True
    target_features = (SPL_TARGET,)
    inputs = ("spl", "target_spl")

    @dataclass
    class Config(CompiledTask.Config):
        initial_activation: tuple = (0.5, 0.5, 0.0, 0.2, 0.3)
        spl_range: tuple = (70.0, 95.0)   # dB
        tol_db: float = 0.5
        margin_db: float = 4.0
        coarse_margin_db: float = 15.0
        success_db: float = 2.0

    @classmethod
    def reward_terms(cls):
        return (RewardTerm("loudness", 0.6, "tolerance of the SPL error: 1 within tol_db (0.5 dB), 0.1 at 4 dB more"),
                RewardTerm("loudness_coarse", 0.4, "the same with a 15 dB margin"),
                RewardTerm("effort", -0.05, "mean squared activation"))

    def validate(self):
        super().validate()
        c = self.config
        c.spl_range = check_range("spl_range", c.spl_range, 0.0, 150.0)
        c.tol_db = check_number("tol_db", c.tol_db, 0.0, 100.0)
        c.margin_db = check_number("margin_db", c.margin_db, 0.0, 100.0, lo_open=True)
        c.coarse_margin_db = check_number("coarse_margin_db", c.coarse_margin_db, 0.0, 100.0, lo_open=True)
        c.success_db = check_number("success_db", c.success_db, 0.0, 100.0, lo_open=True)

    def draw_targets(self, rng, context):
        return {"target_spl": float(rng.uniform(*self.config.spl_range))}

    def fill(self, values, targets, cols, action, weights, lung_pressure, out):
        c = self.config
        _loudness_scores(values, targets, cols, action, c.tol_db, c.margin_db, c.coarse_margin_db, c.success_db,
                         weights, out)


class PitchLoudnessTask(CompiledTask):
    """Reach a target f0 and a target far-field SPL together (lung pressure is the 6th action).

    Targets: f0 log-uniform in ``f0_range`` (100–220 Hz), SPL uniform in ``spl_range``
    (75–92 dB at 0.3 m). Every combination is reachable with LCA = IA = 0.5 by some
    CT/TA and lung pressure in 0.4–2.5 kPa (checked on a grid of CT, TA in steps of 0.1
    and 8 pressures: the nearest grid point is within 0.3 st and 0.5 dB of each corner
    of the target box).

    | term | weight | value |
    |---|---|---|
    | pitch | 0.3 | tolerance(\\|f0 error\\| in semitones, bounds (0, 0.25), margin 1.5 st) |
    | pitch_coarse | 0.2 | the same with margin 8 st |
    | loudness | 0.3 | tolerance(\\|SPL error\\| in dB, bounds (0, 0.5), margin 4 dB) |
    | loudness_coarse | 0.2 | the same with margin 15 dB |
    | effort | −0.05 | mean squared activation of the five muscles |

    Success: f0 within ``success_st`` = 1 semitone and SPL within ``success_db`` = 2 dB.
    Observation: the phonation features plus ``target_f0`` (Hz) and ``target_spl`` (dB).

    ## Version History

    * v0: initial version (larynx-env 0.1.0).
    """

    name = "PitchLoudness"
    controls_breathing = True
    target_features = (F0_TARGET, SPL_TARGET)
    inputs = GOAL_INPUTS

    @dataclass
    class Config(CompiledTask.Config):
        initial_activation: tuple = (0.5, 0.5, 0.0, 0.2, 0.3)
        f0_range: tuple = (100.0, 220.0)
        spl_range: tuple = (75.0, 92.0)
        tol_st: float = 0.25
        margin_st: float = 1.5
        coarse_margin_st: float = 8.0
        tol_db: float = 0.5
        margin_db: float = 4.0
        coarse_margin_db: float = 15.0
        success_st: float = 1.0
        success_db: float = 2.0

    @classmethod
    def reward_terms(cls):
        return (RewardTerm("pitch", 0.3, "tolerance of the f0 error (0.25 st bounds, 1.5 st margin)"),
                RewardTerm("pitch_coarse", 0.2, "the same with an 8 st margin"),
                RewardTerm("loudness", 0.3, "tolerance of the SPL error (0.5 dB bounds, 4 dB margin)"),
                RewardTerm("loudness_coarse", 0.2, "the same with a 15 dB margin"),
                RewardTerm("effort", -0.05, "mean squared activation"))

    def validate(self):
        super().validate()
        c = self.config
        c.f0_range = check_range("f0_range", c.f0_range, 30.0, 1000.0)
        c.spl_range = check_range("spl_range", c.spl_range, 0.0, 150.0)
        c.tol_st = check_number("tol_st", c.tol_st, 0.0, 48.0)
        c.margin_st = check_number("margin_st", c.margin_st, 0.0, 48.0, lo_open=True)
        c.coarse_margin_st = check_number("coarse_margin_st", c.coarse_margin_st, 0.0, 48.0, lo_open=True)
        c.tol_db = check_number("tol_db", c.tol_db, 0.0, 100.0)
        c.margin_db = check_number("margin_db", c.margin_db, 0.0, 100.0, lo_open=True)
        c.coarse_margin_db = check_number("coarse_margin_db", c.coarse_margin_db, 0.0, 100.0, lo_open=True)
        c.success_st = check_number("success_st", c.success_st, 0.0, 48.0, lo_open=True)
        c.success_db = check_number("success_db", c.success_db, 0.0, 100.0, lo_open=True)

    def draw_targets(self, rng, context):
        return {"target_f0": log_uniform(rng, *self.config.f0_range),
                "target_spl": float(rng.uniform(*self.config.spl_range))}

    def goal_options(self) -> tuple:
        """The options of :func:`goal_block`: the pitch, then the loudness tolerances and margins."""
        c = self.config
        return c.tol_st, c.margin_st, c.coarse_margin_st, c.tol_db, c.margin_db, c.coarse_margin_db

    def fill(self, values, targets, cols, action, weights, lung_pressure, out):
        c = self.config
        _pitch_loudness_scores(values, targets, cols, action, *self.goal_options(), c.success_st, c.success_db,
                               weights, out)
