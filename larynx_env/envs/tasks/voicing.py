"""Larynx/VoicingGesture-v0: voice and devoice on a schedule (the /hi-hi-hi/ gesture)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..features import Feature
from ..rewards import tolerance
from .base import RewardTerm, Task
from .common import effort


class VoicingGestureTask(Task):
    """Alternate voiceless /h/ and voiced /i/ segments on a schedule drawn per episode.

    The schedule starts voiceless and alternates ``n_syllables`` times between an /h/
    segment (``h_duration`` s) and a vowel (``vowel_duration`` s), each duration
    jittered by ±``jitter``. Observations hold the current target (1 voiced, 0
    voiceless) and the time to the next switch.

    | term | weight | value |
    |---|---|---|
    | voicing_match | 0.8 | voiced target: voicing strength with f0 > 0; voiceless: tolerance(voicing, (0, 0.3), margin 0.4) |
    | abduction | 0.2 | voiceless target only: tolerance of the minimum area A_g,min above 5 mm² (an open glottis) |
    | effort | −0.05 | mean squared activation |

    Success: the voicing decision (voicing ≥ 0.5 and f0 > 0) equals the target.
    """

    name = "VoicingGesture"
    default_episode_length = 1.2
    target_features = (
        Feature("target_voiced", "-", 0.0, 1.0, "1 when the schedule asks for voice"),
        Feature("time_to_switch", "s", 0.0, 2.0, "time until the target changes"),
    )

    @dataclass
    class Config(Task.Config):
        lung_pressure: float = 800.0
        initial_activation: tuple = (0.0, 0.0, 0.0, 0.1, 0.2)
        h_duration: float = 0.15
        vowel_duration: float = 0.25
        n_syllables: int = 3
        jitter: float = 0.3

    @classmethod
    def reward_terms(cls):
        return (RewardTerm("voicing_match", 0.8, "voicing decision follows the schedule"),
                RewardTerm("abduction", 0.2, "glottis open during the voiceless segments"),
                RewardTerm("effort", -0.05, "mean squared activation"))

    def draw_targets(self, rng, env):
        c = self.config
        edges, voiced, t = [0.0], [], 0.0
        for _ in range(int(c.n_syllables)):
            for dur, v in ((c.h_duration, 0.0), (c.vowel_duration, 1.0)):
                t += dur * (1.0 + c.jitter * rng.uniform(-1.0, 1.0))
                edges.append(t)
                voiced.append(v)
        self._edges = np.array(edges)
        self._voiced = np.array(voiced)
        return self.current_targets(0.0)

    def current_targets(self, t):
        k = int(np.searchsorted(self._edges, t, side="right")) - 1
        if k >= len(self._voiced):
            return {"target_voiced": float(self._voiced[-1]), "time_to_switch": 0.0}
        k = max(k, 0)
        return {"target_voiced": float(self._voiced[k]), "time_to_switch": float(min(2.0, self._edges[k + 1] - t))}

    @staticmethod
    def is_voiced(feats) -> bool:
        return feats["f0"] > 0.0 and feats["voicing"] >= 0.5

    def terms(self, feats, targets, action, lung_pressure):
        if targets["target_voiced"] > 0.5:
            match = feats["voicing"] if feats["f0"] > 0 else 0.0
            abd = 0.0
        else:
            match = tolerance(feats["voicing"] if feats["f0"] > 0 else 0.0, (0.0, 0.3), 0.4)
            abd = tolerance(-feats["ag_min"], (-1e9, -5.0), 5.0)
        return {"voicing_match": float(match), "abduction": float(abd), "effort": effort(action)}

    def success(self, feats, targets):
        return self.is_voiced(feats) == (targets["target_voiced"] > 0.5)
