"""Larynx/ParalysisCompensation-v0 and -v1: phonate at f0 and SPL targets despite a unilateral
recurrent-laryngeal-nerve paralysis, with closure and without straining the healthy side."""
from __future__ import annotations

from dataclasses import dataclass, replace

from numba import njit

from ...presets import make_lesion
from ..features import Feature
from ..rewards import clip01, minimum
from .base import RewardTerm
from .common import check_range, effort_of, input_of, reward_and_success
from .hyperfunction import HyperfunctionTask
from .loudness import GOAL_INPUTS, PitchLoudnessTask, goal_block, goal_met, goal_of

LESION_SIDE = Feature("lesion_side", "-", -1.0, 1.0, "side of this episode's paralysis: -1 left, +1 right")
RLN_MUSCLES = ("LCA", "IA", "PCA", "TA")

@njit(cache=True, error_model="numpy")
def _scores(values, targets, cols, action, tol_st, margin_st, coarse_margin_st, tol_db, margin_db, coarse_margin_db,
            success_st, success_db, dc_ref, effort_free, contact_ref, dc_success, weights, out):
    """ParalysisCompensation's scores of each env: the goal rows (:func:`goal_block`), then
    closure, the healthy side's effort and co-contraction, collision, the effort of both
    sides, reward, success (inputs :data:`GOAL_INPUTS`, lesion_side, dc_flow, contact_pressure)."""
    for i in range(values.shape[0]):
        f0, target_f0, spl, target_spl = goal_of(values, targets, cols, i)
        dc_flow = input_of(values, targets, cols, i, 5)
        goal_block(out, i, f0, target_f0, spl, target_spl, tol_st, margin_st, coarse_margin_st, tol_db, margin_db,
                   coarse_margin_db)
        h = 5 if input_of(values, targets, cols, i, 4) < 0.0 else 0    # healthy side: right if the left is lesioned
        out[4, i] = clip01(dc_flow / dc_ref)
        out[5, i] = clip01((effort_of(action, i, h) - effort_free) / (1.0 - effort_free))
        out[6, i] = minimum(action[i, h + 3], action[i, h + 4])
        out[7, i] = clip01(input_of(values, targets, cols, i, 6) / contact_ref)
        out[8, i] = 0.5 * (effort_of(action, i, 0) + effort_of(action, i, 5))
        reward_and_success(out, i, weights,
                           goal_met(f0, target_f0, spl, target_spl, success_st, success_db) and dc_flow < dc_success)


class ParalysisCompensationTask(PitchLoudnessTask):
    """Reach f0 and SPL targets with a unilateral RLN paralysis drawn per episode.

    The env is bilateral (10 muscle actions, left LCA..TA then right LCA..TA, plus the lung
    pressure). At each reset the task draws the paralysed side (left or right, equally
    likely) and the residual strength ``r`` of its RLN muscles (LCA, IA, PCA, TA) uniformly
    in ``residual_range``; those muscles then receive ``r`` times the agent's command (CT,
    on the superior laryngeal nerve, is spared). ``info["lesion_side"]`` and the
    observation entry ``lesion_side`` give the side (−1 left, +1 right),
    ``info["lesion_residual"]`` the residual strength, ``info["lesion_id"]`` the lesion's
    number (1 left_rln, 2 right_rln: :func:`larynx_env.presets.lesion_id`; with the env
    option ``text_info=True`` also ``info["lesion"]``, its name, and
    ``info["lesioned_muscles"]``).

    With a complete paralysis (``residual_range=(0, 0)``) the paralysed vocal process stays
    near its cadaveric position (≈ 4 mm from the midline) and, since each arytenoid of the
    model collides with the midline rather than with the other one (ASYMMETRY.md A2), the
    healthy side cannot close the gap: the model does not phonate (checked at 1.4 and
    2.5 kPa with the healthy side fully adducted). The default residual 0.4–0.7 (paresis)
    leaves compensation possible: e.g. residual 0.5, command [0.9, 0.9, 0, 0.3, 0.5] on both
    sides, 1.4 kPa: f0 186 Hz, 90 dB at 30 cm, closure (DC flow ≈ 0), phase L−R 20°.

    | term | weight | value |
    |---|---|---|
    | pitch | 0.3 | tolerance(\\|f0 error\\| in semitones, bounds (0, 0.25), margin 1.5 st) |
    | pitch_coarse | 0.2 | the same with margin 8 st |
    | loudness | 0.3 | tolerance(\\|SPL error\\| in dB, bounds (0, 0.5), margin 4 dB) |
    | loudness_coarse | 0.2 | the same with margin 15 dB |
    | incomplete_closure | −0.2 | minimum glottal flow (DC flow) / ``dc_ref`` (200 mL/s), clipped to [0, 1] |
    | healthy_hyperfunction | −0.1 | mean squared activation of the healthy side above ``effort_free`` (0.36), / (1 − 0.36), in [0, 1] |
    | healthy_cocontraction | −0.1 | min(a_CT, a_TA) of the healthy side |
    | collision | −0.1 | peak contact pressure / ``contact_ref`` (10 kPa), clipped to [0, 1] |
    | effort | −0.05 | mean squared commanded activation of all ten muscles |

    Targets as PitchLoudness-v0 but f0 100–200 Hz, SPL 75–90 dB. Success: f0 within 1
    semitone, SPL within 2 dB and DC flow below ``dc_success`` (50 mL/s).

    ## Version History

    * v1: the observation also holds the signed errors ``f0_error`` (st) and ``spl_error``
      (dB) after the targets (task option ``error_features``, true in v1), as in
      Hyperfunction-v1. Rewards, dynamics and v0's observation entries are unchanged.
    * v0: initial version (larynx-env 0.2.0).
    * all versions: the lesion is numbered in ``info["lesion_id"]``; the text entries
      ``lesion`` and ``lesioned_muscles`` need the env option ``text_info=True``;
      ``info["reward_terms"]`` holds every term (0) at ``reset`` too (info only:
      observations, rewards and dynamics unchanged).
    """

    name = "ParalysisCompensation"
    bilateral = True
    target_features = PitchLoudnessTask.target_features + (LESION_SIDE,)
    inputs = GOAL_INPUTS + ("lesion_side", "dc_flow", "contact_pressure")
    action_width = 10

    @dataclass
    class Config(PitchLoudnessTask.Config):
        initial_activation: tuple = (0.5, 0.5, 0.0, 0.2, 0.3)
        f0_range: tuple = (100.0, 200.0)
        spl_range: tuple = (75.0, 90.0)
        residual_range: tuple = (0.4, 0.7)
        dc_ref: float = 200.0          # mL/s
        dc_success: float = 50.0       # mL/s
        contact_ref: float = 10.0      # kPa
        effort_free: float = 0.36      # mean squared activation regarded as normal effort

    fixed_targets = False

    @classmethod
    def reward_terms(cls):
        shared = {t.name: t for t in HyperfunctionTask.reward_terms()}
        goal = [shared[k] for k in ("pitch", "pitch_coarse", "loudness", "loudness_coarse")]
        return tuple(goal) + (
            replace(shared["incomplete_closure"], weight=-0.2),
            RewardTerm("healthy_hyperfunction", -0.1, "healthy-side mean squared activation above 0.36"),
            RewardTerm("healthy_cocontraction", -0.1, "min(a_CT, a_TA) of the healthy side"),
            shared["collision"],
            RewardTerm("effort", -0.05, "mean squared commanded activation of the ten muscles"),
        )

    def validate(self):
        super().validate()
        c = self.config
        lo, hi = (float(x) for x in c.residual_range) if len(tuple(c.residual_range)) == 2 else (-1.0, -1.0)
        if not (0.0 <= lo <= hi <= 1.0):
            raise ValueError(f"residual_range: expected [low, high] with 0 <= low <= high <= 1, got {c.residual_range!r}")
        c.residual_range = (lo, hi)
        for name in ("dc_ref", "dc_success", "contact_ref"):
            v = float(getattr(c, name))
            if not v > 0:
                raise ValueError(f"{name}: expected a number > 0, got {getattr(c, name)!r}")
            setattr(c, name, v)
        if not 0.0 <= float(c.effort_free) < 1.0:
            raise ValueError(f"effort_free: expected a number in [0, 1), got {c.effort_free!r}")
        c.effort_free = float(c.effort_free)
        check_range("f0_range", c.f0_range, 30.0, 1000.0)

    def draw_targets(self, rng, context):
        t = super().draw_targets(rng, context)
        side = "left" if rng.uniform() < 0.5 else "right"
        lo, hi = self.config.residual_range
        self.residual = float(rng.uniform(lo, hi)) if hi > lo else lo
        self.lesion = make_lesion(side, RLN_MUSCLES, self.residual, name=f"{side}_rln")
        t["lesion_side"] = -1.0 if side == "left" else 1.0
        return t

    def fill(self, values, targets, cols, action, weights, lung_pressure, out):
        c = self.config
        _scores(values, targets, cols, action, *self.goal_options(), c.success_st, c.success_db, c.dc_ref,
                c.effort_free, c.contact_ref, c.dc_success, weights, out)
