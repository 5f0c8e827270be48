"""Larynx/Hyperfunction-v0 and -v1: reach f0 and SPL targets without vocal hyperfunction."""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit

from ...measures import spl_far
from ...simulate import simulate
from ..rewards import as_float_vector, clip01, minimum
from .base import RewardTerm
from .common import (check_activation, check_number, column_of, effort_of, env_actions, env_vector, env_vectors,
                     input_of, reward_and_success)
from .loudness import GOAL_INPUTS, PitchLoudnessTask, goal_block, goal_met, goal_of

_PENALTY_INPUTS = ("lung_pressure", "pressure_needed", "contact_pressure", "dc_flow")


@njit(inline="always", error_model="numpy")
def penalty_block(out, r, i, action, lung_pressure, pressure_needed, contact_pressure, dc_flow, pressure_ref,
                  contact_ref, dc_ref):
    """Rows ``r`` to ``r + 5`` of env ``i``'s terms: the six penalties of Hyperfunction (an
    inlined block)."""
    out[r, i] = minimum(action[i, 3], action[i, 4])                                 # CT against TA
    out[r + 1, i] = minimum(action[i, 2], 0.5 * (action[i, 0] + action[i, 1]))      # PCA against LCA, IA
    out[r + 2, i] = effort_of(action, i, 0)
    out[r + 3, i] = clip01((lung_pressure - pressure_needed) / pressure_ref)
    out[r + 4, i] = clip01(contact_pressure / contact_ref)
    out[r + 5, i] = clip01(dc_flow / dc_ref)


@njit(cache=True, error_model="numpy")
def _scores(values, targets, cols, action, lung_pressure, pressure_needed, tol_st, margin_st, coarse_margin_st,
            tol_db, margin_db, coarse_margin_db, success_st, success_db, pressure_ref, contact_ref, dc_ref, weights,
            out):
    """Hyperfunction's scores of each env: the goal rows (:func:`goal_block`), the
    penalties, reward, success (inputs :data:`GOAL_INPUTS`, contact_pressure, dc_flow)."""
    for i in range(values.shape[0]):
        f0, target_f0, spl, target_spl = goal_of(values, targets, cols, i)
        goal_block(out, i, f0, target_f0, spl, target_spl, tol_st, margin_st, coarse_margin_st, tol_db, margin_db,
                   coarse_margin_db)
        penalty_block(out, 4, i, action, lung_pressure[i], pressure_needed[i], input_of(values, targets, cols, i, 4),
                      input_of(values, targets, cols, i, 5), pressure_ref, contact_ref, dc_ref)
        reward_and_success(out, i, weights, goal_met(f0, target_f0, spl, target_spl, success_st, success_db))


@njit(cache=True, error_model="numpy")
def _penalties(action, lung_pressure, pressure_needed, contact_pressure, dc_flow, pressure_ref, contact_ref,
               dc_ref, out):
    for i in range(action.shape[0]):
        penalty_block(out, 0, i, action, lung_pressure[i], pressure_needed[i], contact_pressure[i], dc_flow[i],
                      pressure_ref, contact_ref, dc_ref)


@lru_cache(maxsize=16)
def pressure_for_spl_curve(activation: tuple, vowel: str, params, distance: float):
    """Far-field SPL (dB) against lung pressure (Pa) at a reference posture (cached).

    Noise-free 0.4 s runs at 13 pressures in 300–2500 Pa; SPL over the last 100 ms.
    Returns (ps, spl) arrays with spl made non-decreasing.
    """
    ps = np.linspace(300.0, 2500.0, 13)
    spl = []
    for p in ps:
        r = simulate(activation, ps=p, vowel=vowel, duration=0.4, noise=False, params=params)
        spl.append(spl_far(r.u_lips[-4410:], distance=distance))
    spl = np.maximum.accumulate(np.nan_to_num(np.array(spl), nan=0.0, neginf=0.0))
    return ps, spl


class HyperfunctionTask(PitchLoudnessTask):
    """Reach f0 and SPL targets while penalising hyperfunctional strategies.

    Targets, actions (5 muscles + lung pressure) and goal terms as PitchLoudness-v0
    (f0 100–220 Hz, SPL 75–92 dB); penalty terms, each in [0, 1] with a negative weight:

    | term | weight | value |
    |---|---|---|
    | pitch | 0.3 | tolerance(\\|f0 error\\| in semitones, bounds (0, 0.25), margin 1.5 st) |
    | pitch_coarse | 0.2 | the same with margin 8 st |
    | loudness | 0.3 | tolerance(\\|SPL error\\| in dB, bounds (0, 0.5), margin 4 dB) |
    | loudness_coarse | 0.2 | the same with margin 15 dB |
    | cocontraction_ct_ta | −0.1 | min(a_CT, a_TA): antagonistic CT/TA co-contraction |
    | cocontraction_pca_add | −0.1 | min(a_PCA, (a_LCA + a_IA) / 2): abductor against adductors |
    | effort | −0.1 | mean squared activation of the five muscles |
    | excess_pressure | −0.1 | (P_L − P_needed) / ``pressure_ref`` (1 kPa), clipped to [0, 1]; P_needed is the lung pressure giving the target SPL at ``reference_activation`` (a cached noise-free calibration sweep over 0.3–2.5 kPa) |
    | collision | −0.1 | peak contact pressure / ``contact_ref`` (10 kPa), clipped to [0, 1] |
    | incomplete_closure | −0.1 | minimum glottal flow (DC flow) / ``dc_ref`` (200 mL/s), clipped to [0, 1] |

    Normalisers, checked on 250 random plausible actions (LCA ≈ IA in 0.3–1, PCA 0–0.2,
    CT, TA 0–1, P_L 0.5–2.5 kPa; 69 % voiced): the contact pressure of voiced steps
    spans 0–12.7 kPa (median 2.9 kPa, 90th percentile 7.7 kPa), so ``collision`` spreads
    over [0, 1]; the DC flow is ≈ 0 when the glottis closes, 10–430 mL/s for breathy
    (incompletely closing) voice and 200–1500 mL/s for an open, non-vibrating glottis, so
    ``incomplete_closure`` grades breathy voice and saturates for no closure. At equal
    f0, more CT+TA co-contraction (e.g. CT/TA 0.6/0.8 instead of 0.3/0.3, both ≈ 215 Hz
    at 1.4 kPa) raises ``cocontraction_ct_ta`` and ``effort`` and lowers the reward.
    Success as PitchLoudness-v0.

    ## Version History

    * v1: the observation also holds the signed errors ``f0_error`` (st) and ``spl_error``
      (dB) after the targets (task option ``error_features``, true in v1), as in
      LoudnessTarget-v1: PPO (benchmark recipe, 400k steps, seed 0, 50 held-out episodes)
      reached 100 % success, 0.10 st and 0.31 dB with penalty sum 0.077, against v0's 98 %,
      0.15 st, 0.46 dB and 0.057 (feedback controller: 92 %, 0.37 st, 0.27 dB, 0.083).
      Rewards, dynamics and v0's observation entries are unchanged.
    * v0: initial version (larynx-env 0.1.0).
    """

    name = "Hyperfunction"
    inputs = GOAL_INPUTS + ("contact_pressure", "dc_flow")

    @dataclass
    class Config(PitchLoudnessTask.Config):
        contact_ref: float = 10.0      # kPa
        dc_ref: float = 200.0          # mL/s
        pressure_ref: float = 1000.0   # Pa
        reference_activation: tuple = (0.5, 0.5, 0.0, 0.2, 0.3)

    PENALTIES = ("cocontraction_ct_ta", "cocontraction_pca_add", "effort", "excess_pressure",
                 "collision", "incomplete_closure")

    @classmethod
    def reward_terms(cls):
        goal = [t for t in PitchLoudnessTask.reward_terms() if t.name != "effort"]
        return tuple(goal) + (
            RewardTerm("cocontraction_ct_ta", -0.1, "min(a_CT, a_TA)"),
            RewardTerm("cocontraction_pca_add", -0.1, "min(a_PCA, mean(a_LCA, a_IA))"),
            RewardTerm("effort", -0.1, "mean squared activation"),
            RewardTerm("excess_pressure", -0.1, "lung pressure above what the target SPL needs, / 1 kPa"),
            RewardTerm("collision", -0.1, "peak contact pressure / 10 kPa"),
            RewardTerm("incomplete_closure", -0.1, "DC (minimum) glottal flow / 200 mL/s"),
        )

    def __init__(self, **options):
        super().__init__(**options)
        self._curve = None
        self._needed = None          # (curve, targets key, pressure_needed) of the last call

    def validate(self):
        super().validate()
        c = self.config
        c.contact_ref = check_number("contact_ref", c.contact_ref, 0.0, 1000.0, lo_open=True)
        c.dc_ref = check_number("dc_ref", c.dc_ref, 0.0, 10000.0, lo_open=True)
        c.pressure_ref = check_number("pressure_ref", c.pressure_ref, 0.0, 10000.0, lo_open=True)
        c.reference_activation = check_activation("reference_activation", c.reference_activation)

    def draw_targets(self, rng, context):
        t = super().draw_targets(rng, context)
        self._curve = pressure_for_spl_curve(tuple(float(x) for x in self.config.reference_activation),
                                             context.vowel, context.params, float(context.spl_distance))
        return t

    def pressure_needed(self, target_spl):
        """Lung pressure (Pa) giving ``target_spl`` (dB; a float or an array over envs) at the
        reference posture (0 before the first reset)."""
        if self._curve is None:
            return np.zeros_like(np.asarray(target_spl, dtype=np.float64))
        ps, spl = self._curve
        if type(target_spl) is not np.ndarray:
            return np.interp(target_spl, spl, ps)
        # the targets are constant over an episode: the last interpolation while they are unchanged
        key = (target_spl.dtype, target_spl.shape, target_spl.tobytes())
        last = self._needed
        if last is None or last[0] is not self._curve or last[1] != key:
            last = self._needed = (self._curve, key, np.interp(target_spl, spl, ps))
        return last[2].copy()

    def _penalty_vectors(self, readout, lung_pressure, targets) -> tuple:
        return ((lung_pressure, self.pressure_needed(targets["target_spl"]), readout["contact_pressure"],
                 readout["dc_flow"]))

    def penalties(self, readout, action, lung_pressure, targets) -> dict:
        """The penalty terms, in [0, 1] (arrays over envs; arguments as :meth:`terms`)."""
        c = self.config
        ps, needed, contact, dc = env_vectors(_PENALTY_INPUTS, *self._penalty_vectors(readout, lung_pressure, targets))
        out = np.empty((len(self.PENALTIES), ps.shape[0]))
        _penalties(env_actions(action, ps.shape[0], 5), ps, needed, contact, dc, c.pressure_ref, c.contact_ref,
                   c.dc_ref, out)
        return dict(zip(self.PENALTIES, out))

    def fill(self, values, targets, cols, action, weights, lung_pressure, out):
        c = self.config
        ps = env_vector("lung_pressure", lung_pressure, values.shape[0])
        needed = as_float_vector(self.pressure_needed(column_of(values, targets, cols, 3)))    # of target_spl
        _scores(values, targets, cols, action, ps, needed, *self.goal_options(), c.success_st, c.success_db,
                c.pressure_ref, c.contact_ref, c.dc_ref, weights, out)
