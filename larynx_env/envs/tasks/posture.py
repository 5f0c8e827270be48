"""Larynx/Posture-v0: reach a target vocal-process distance and strain (posture model only)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...posture import posture
from ..features import Feature
from ..rewards import tolerance
from .base import RewardTerm, Task
from .common import effort


class PostureTask(Task):
    """Reach a posture drawn per episode (no phonation: fast, for quick RL tests).

    Targets are the steady-state VP distance and strain of a random activation vector
    (uniform in [0, 1]^5), so every target is reachable.

    | term | weight | value |
    |---|---|---|
    | strain | 0.5 | tolerance(abs strain error, (0, strain_tol) %, margin 10 %) |
    | vp_distance | 0.5 | tolerance(abs VP-distance error, (0, vp_tol) %, margin 40 %) |
    | effort | −0.05 | mean squared activation |

    Success: both errors within tolerance.
    """

    name = "Posture"
    phonation = False
    target_features = (
        Feature("target_strain", "%", -60.0, 40.0, "target VF strain"),
        Feature("target_vp_distance", "%", -20.0, 200.0, "target VP distance relative to rest"),
    )

    @dataclass
    class Config(Task.Config):
        initial_activation: tuple = (0.2, 0.2, 0.1, 0.2, 0.2)
        strain_tol: float = 1.0       # % strain
        vp_tol: float = 5.0           # % VP distance

    @classmethod
    def reward_terms(cls):
        return (RewardTerm("strain", 0.5, "closeness of VF strain to its target"),
                RewardTerm("vp_distance", 0.5, "closeness of VP distance to its target"),
                RewardTerm("effort", -0.05, "mean squared activation"))

    def draw_targets(self, rng, env):
        a = rng.uniform(0.0, 1.0, 5)
        p = posture(a, duration=1.0, params=env.cfg.params)
        return {"target_strain": 100.0 * p.strain, "target_vp_distance": p.vp_distance_pct}

    def terms(self, feats, targets, action, lung_pressure):
        c = self.config
        return {
            "strain": tolerance(abs(feats["strain"] - targets["target_strain"]), (0.0, c.strain_tol), 10.0),
            "vp_distance": tolerance(abs(feats["vp_distance"] - targets["target_vp_distance"]), (0.0, c.vp_tol), 40.0),
            "effort": effort(action),
        }

    def success(self, feats, targets):
        c = self.config
        return (abs(feats["strain"] - targets["target_strain"]) <= c.strain_tol
                and abs(feats["vp_distance"] - targets["target_vp_distance"]) <= c.vp_tol)
