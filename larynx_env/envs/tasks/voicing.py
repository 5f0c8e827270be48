"""Larynx/VoicingGesture-v0, -v1 and -v2: voice and devoice on a schedule (the /hi-hi-hi/ gesture)."""
from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass

import numpy as np
from numba import njit

from ...clinical import rff
from ..features import Feature
from ..rewards import GAUSSIAN, tolerance_of
from .base import CompiledTask, RewardTerm
from .common import check_number, effort_of, input_of, reward_and_success

#: upper bound of ``time_to_switch`` (s): its observation bound and the default of the
#: ``max_time_to_switch`` option (v0, v1); v1 reports it when no switch lies ahead
MAX_TIME_TO_SWITCH = 2.0


@njit(inline="always", error_model="numpy")
def voiced_decision(f0, voicing):
    """The voicing decision of one env: f0 > 0 and voicing >= 0.5 (an inlined block)."""
    return f0 > 0.0 and voicing >= 0.5


@njit(cache=True, error_model="numpy")
def _scores(values, targets, cols, action, weights, out):
    """VoicingGesture's scores of each env: rows voicing_match, abduction, effort,
    voicing_decision, reward, success (inputs f0, voicing, ag_min, target_voiced)."""
    for i in range(values.shape[0]):
        f0 = input_of(values, targets, cols, i, 0)
        voicing = input_of(values, targets, cols, i, 1)
        ag_min = input_of(values, targets, cols, i, 2)
        voiced = input_of(values, targets, cols, i, 3) > 0.5
        strength = voicing if f0 > 0.0 else 0.0          # 0 when unvoiced
        out[0, i] = strength if voiced else tolerance_of(strength, 0.0, 0.3, 0.4, GAUSSIAN, 0.1)
        out[1, i] = 0.0 if voiced else tolerance_of(-ag_min, -1e9, -5.0, 5.0, GAUSSIAN, 0.1)
        out[2, i] = effort_of(action, i, 0)
        right = voiced_decision(f0, voicing) == voiced                   # the decision is right
        out[3, i] = 1.0 if right else 0.0
        reward_and_success(out, i, weights, right)


class VoicingGestureTask(CompiledTask):
    """Alternate voiceless /h/ and voiced vowel segments on a schedule drawn per episode.

    The schedule starts voiceless and alternates ``n_syllables`` (3) times between an /h/
    segment (``h_duration`` = 0.15 s) and a vowel (``vowel_duration`` = 0.25 s), each
    duration jittered by ±``jitter`` (30 %); after the schedule the last target holds.
    Five muscle activations; the lung pressure is fixed at 0.8 kPa (as in the paper's
    /hi-hi-hi/ gesture, Fig. 8). The vowel is the env's (default /ɑ/; ``vowel="i"`` for
    the paper's). Observations hold the current target ``target_voiced`` (1 voiced, 0
    voiceless) and ``time_to_switch`` (s until the target changes, at most 2 s). In -v0
    (``final_no_switch`` false) it counts down to the schedule's last edge in the final
    vowel, although the target holds after it, and reads 0 after that edge; in -v1
    (``final_no_switch`` true) it reads 2 s, "no switch ahead", from the start of the final
    segment on. ``max_time_to_switch`` (2 s in v0 and v1, 0.5 s in -v2) caps the countdown
    and is the value read when no switch lies ahead.

    At 0.8 kPa with CT/TA = 0.1/0.2 the folds vibrate for LCA = IA ≥ 0.45 and stay
    apart (A_g,min > 20 mm², voicing 0) for LCA = IA ≤ 0.4, so the task is a timed
    adduction/abduction gesture.

    | term | weight | value |
    |---|---|---|
    | voicing_match | 0.8 | voiced target: the voicing strength (0 when f0 = 0); voiceless: tolerance(voicing, bounds (0, 0.3), margin 0.4) |
    | abduction | 0.2 | voiceless target only: tolerance(A_g,min, at least 5 mm², margin 5 mm²) (an open glottis); 0 in voiced segments |
    | effort | −0.05 | mean squared activation of the five muscles |
    | voicing_decision | 0 | 1 when the voicing decision (below) equals the target, else 0 |

    Task option ``rff_info`` (default false): at an episode's last step, ``info["rff"]`` holds
    the relative fundamental frequency of each vowel - /h/ - vowel of the schedule, from the
    glottal area and from the sound (:meth:`episode_info`), to score a devoicing strategy
    clinically; it costs about a second per episode and is not available in the batched
    vector env.

    ``voicing_decision`` has weight 0 in every registered version: it is reported in
    ``info["reward_terms"]`` and is there for training recipes that reward the decision
    itself, which is what the voicing error counts (task option ``weights``).

    Success: the voicing decision (voicing ≥ 0.5 and f0 > 0) equals the target.

    ## Version History

    * v2: ``time_to_switch`` is capped at 0.5 s (task option ``max_time_to_switch``: 0.5),
      the value it reads when no switch lies ahead (v1: 2 s). Segments last at most 0.325 s
      with the default durations and jitter, so the countdown itself is unchanged and 0.5 s
      still means "no switch ahead"; only the final segment's reading changes. With 2 s, the
      final segment dominated the running observation normalisation of training (std of
      ``time_to_switch`` about 0.78 s), so that the 10 ms that decide a switch's timing were
      0.013 normalised units; with 0.5 s about 4.5 times more. Dynamics, rewards and the
      other observations are v1's.
    * v1: ``time_to_switch`` is 2 s (its upper bound: no switch ahead) in the final segment
      and after the schedule, where v0 counted down to the schedule's last edge and then
      read 0 although the target never changes there (task option ``final_no_switch``:
      true). A PPO agent on v0 devoiced in anticipation of that non-existent switch (return
      95.8, voicing error 5.8 %, but 46 % success at the last step). Dynamics, rewards and
      the other observations are v0's.
    * v0: initial version (larynx-env 0.1.0).
    """

    name = "VoicingGesture"
    fixed_targets = False
    inputs = ("f0", "voicing", "ag_min", "target_voiced")
    default_episode_length = 1.2
    target_features = (
        Feature("target_voiced", "-", 0.0, 1.0, "1 when the schedule asks for voice"),
        Feature("time_to_switch", "s", 0.0, MAX_TIME_TO_SWITCH,
                "time until the target changes (v0: until the schedule's last edge; v1: 2 s in the last "
                "segment; v2: at most 0.5 s, 0.5 s in the last segment)"),
    )

    @dataclass
    class Config(CompiledTask.Config):
        lung_pressure: float = 800.0
        initial_activation: tuple = (0.0, 0.0, 0.0, 0.1, 0.2)
        h_duration: float = 0.15
        vowel_duration: float = 0.25
        n_syllables: int = 3
        jitter: float = 0.3
        final_no_switch: bool = False   # True (v1): time_to_switch = 2 s in the last segment and after
        max_time_to_switch: float = MAX_TIME_TO_SWITCH   # s, cap of time_to_switch (v2: 0.5)
        rff_info: bool = False          # info["rff"] at the episode's end (slow: ~1 s per episode)

    @classmethod
    def reward_terms(cls):
        return (RewardTerm("voicing_match", 0.8, "voicing strength follows the voiced/voiceless schedule"),
                RewardTerm("abduction", 0.2, "glottis open (A_g,min >= 5 mm^2) in the voiceless segments"),
                RewardTerm("effort", -0.05, "mean squared activation"),
                RewardTerm("voicing_decision", 0.0, "voicing decision (voicing >= 0.5 and f0 > 0) equals the target "
                           "(0 or 1); weight 0: a training-time shaping term (option weights)"))

    def __init__(self, **options):
        super().__init__(**options)
        self._edges, self._voiced = [0.0, 1.0], [0.0]      # the schedule: segment edges (s), voiced (1.0) or not

    def validate(self):
        super().validate()
        c = self.config
        c.h_duration = check_number("h_duration", c.h_duration, 0.0, 10.0, lo_open=True)
        c.vowel_duration = check_number("vowel_duration", c.vowel_duration, 0.0, 10.0, lo_open=True)
        c.n_syllables = check_number("n_syllables", c.n_syllables, 1, 100, integer=True)
        c.jitter = check_number("jitter", c.jitter, 0.0, 0.9)
        if not isinstance(c.final_no_switch, (bool, np.bool_)):
            raise ValueError(f"final_no_switch: expected true or false, got {c.final_no_switch!r}")
        c.final_no_switch = bool(c.final_no_switch)
        c.max_time_to_switch = check_number("max_time_to_switch", c.max_time_to_switch, 0.0, MAX_TIME_TO_SWITCH,
                                            lo_open=True)
        if not isinstance(c.rff_info, (bool, np.bool_)):
            raise ValueError(f"rff_info: expected true or false, got {c.rff_info!r}")
        c.rff_info = bool(c.rff_info)

    def draw_targets(self, rng, context):
        c = self.config
        edges, voiced, t = [0.0], [], 0.0
        for _ in range(int(c.n_syllables)):
            for dur, v in ((c.h_duration, 0.0), (c.vowel_duration, 1.0)):
                t += dur * (1.0 + c.jitter * rng.uniform(-1.0, 1.0))
                edges.append(t)
                voiced.append(v)
        self._edges, self._voiced = edges, voiced
        return self.current_targets(0.0)

    def current_targets(self, t):
        k = bisect_right(self._edges, t) - 1                # the segment of t
        last = len(self._voiced) - 1
        cap = self.config.max_time_to_switch
        if self.config.final_no_switch and k >= last:      # v1, v2: the last target holds, no switch ahead
            return {"target_voiced": float(self._voiced[-1]), "time_to_switch": float(cap)}
        if k > last:
            return {"target_voiced": float(self._voiced[-1]), "time_to_switch": 0.0}
        k = max(k, 0)
        return {"target_voiced": float(self._voiced[k]),
                "time_to_switch": float(min(cap, self._edges[k + 1] - t))}

    def fill(self, values, targets, cols, action, weights, lung_pressure, out):
        _scores(values, targets, cols, action, weights, out)

    def wants_episode_output(self) -> bool:
        return self.config.rff_info

    def episode_info(self, result) -> dict:
        """``info["rff"]``: per /h/ of the schedule between two vowels that the episode reached,
        the RFF of the vowel - /h/ - vowel (:func:`larynx_env.clinical.rff`) from the glottal
        area and from the radiated pressure, over the schedule's previous vowel, the /h/ and the
        next vowel: a list of {``h_start``, ``h_end`` (s), ``area``, ``acoustic``}, each
        measure {``offset``, ``onset`` (10 st each) or None, ``error`` (None or the reason)}."""
        fs = float(result.fs)
        n = result.ag.size
        out = []
        for k in range(1, len(self._voiced) - 1):
            if self._voiced[k] > 0.5 or self._voiced[k - 1] < 0.5 or self._voiced[k + 1] < 0.5:
                continue
            i0, i1 = int(round(self._edges[k - 1] * fs)), int(round(self._edges[k + 2] * fs))
            if i1 > n:
                break
            entry = {"h_start": float(self._edges[k]), "h_end": float(self._edges[k + 1])}
            for name, x, signal in (("area", result.ag, "area"), ("acoustic", result.po, "acoustic")):
                try:
                    q = rff(x[i0:i1], fs, signal=signal)
                    entry[name] = {"offset": q["offset"].tolist(), "onset": q["onset"].tolist(), "error": None}
                except ValueError as exc:
                    entry[name] = {"offset": None, "onset": None, "error": str(exc)}
            out.append(entry)
        return {"rff": out}
