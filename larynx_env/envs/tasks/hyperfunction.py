"""Larynx/Hyperfunction-v0: reach f0 and SPL targets without vocal hyperfunction."""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .base import RewardTerm
from .common import effort
from .loudness import PitchLoudnessTask


@lru_cache(maxsize=16)
def pressure_for_spl_curve(activation: tuple, vowel: str, params, distance: float):
    """Far-field SPL (dB) against lung pressure (Pa) at a reference posture (cached).

    Noise-free 0.4 s runs at 13 pressures in 300–2500 Pa; SPL over the last 100 ms.
    Returns (ps, spl) arrays with spl made non-decreasing.
    """
    from ...measures import spl_far
    from ...simulate import simulate
    ps = np.linspace(300.0, 2500.0, 13)
    spl = []
    for p in ps:
        r = simulate(activation, ps=p, vowel=vowel, duration=0.4, noise=False, params=params)
        spl.append(spl_far(r.u_lips[-4410:], distance=distance))
    spl = np.maximum.accumulate(np.nan_to_num(np.array(spl), nan=0.0, neginf=0.0))
    return ps, spl


class HyperfunctionTask(PitchLoudnessTask):
    """Reach f0 and SPL targets while penalising hyperfunctional strategies.

    Goal terms as PitchLoudness-v0; penalty terms (each in [0, 1], negative weight):

    | term | weight | value |
    |---|---|---|
    | pitch, pitch_coarse, loudness, loudness_coarse | 0.3, 0.2, 0.3, 0.2 | as PitchLoudness-v0 |
    | cocontraction_ct_ta | −0.1 | min(a_CT, a_TA): antagonistic CT/TA co-contraction |
    | cocontraction_pca_add | −0.1 | min(a_PCA, (a_LCA + a_IA) / 2): abductor vs adductors |
    | effort | −0.1 | mean squared activation |
    | excess_pressure | −0.1 | (P_L − P_needed) / 1 kPa, clipped to [0, 1]; P_needed is the lung pressure giving the target SPL at the task's reference posture (a cached calibration sweep) |
    | collision | −0.1 | peak contact pressure / ``contact_ref`` (default 10 kPa), clipped |
    | incomplete_closure | −0.1 | DC flow / ``dc_ref`` (default 200 mL/s), clipped to [0, 1] |
    """

    name = "Hyperfunction"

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
            RewardTerm("excess_pressure", -0.1, "lung pressure above what the target SPL needs"),
            RewardTerm("collision", -0.1, "peak contact pressure of the folds"),
            RewardTerm("incomplete_closure", -0.1, "DC (minimum) glottal flow"),
        )

    def draw_targets(self, rng, env):
        t = super().draw_targets(rng, env)
        ps, spl = pressure_for_spl_curve(tuple(float(x) for x in self.config.reference_activation),
                                         env.cfg.vowel, env.cfg.params, float(env.cfg.spl_distance))
        self._p_needed = float(np.interp(t["target_spl"], spl, ps))
        return t

    def penalties(self, feats, action, lung_pressure) -> dict:
        a = np.asarray(action[:5], dtype=float)
        c = self.config
        return {
            "cocontraction_ct_ta": float(min(a[3], a[4])),
            "cocontraction_pca_add": float(min(a[2], 0.5 * (a[0] + a[1]))),
            "effort": effort(a),
            "excess_pressure": float(np.clip((lung_pressure - getattr(self, "_p_needed", 0.0)) / c.pressure_ref, 0.0, 1.0)),
            "collision": float(np.clip(feats["contact_pressure"] / c.contact_ref, 0.0, 1.0)),
            "incomplete_closure": float(np.clip(feats["dc_flow"] / c.dc_ref, 0.0, 1.0)),
        }

    def terms(self, feats, targets, action, lung_pressure):
        t = self.goal_terms(feats, targets)
        t.update(self.penalties(feats, action, lung_pressure))
        return t
