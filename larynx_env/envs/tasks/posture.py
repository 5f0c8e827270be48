"""Larynx/Posture-v0, -v1: reach a target vocal-process distance and strain (posture model only)."""
from __future__ import annotations

from dataclasses import dataclass

from numba import njit

from ...posture import posture
from ..features import Feature
from ..rewards import SIGMOID_CODES, SIGMOIDS, tolerance_of
from .base import CompiledTask, RewardTerm
from .common import check_number, check_range, effort_of, input_of, reward_and_success

@njit(cache=True, error_model="numpy")
def _scores(values, targets, cols, action, strain_tol, strain_margin, vp_tol, vp_margin, kind, weights, out):
    """Posture's scores of each env: rows strain, vp_distance, effort, reward, success
    (inputs strain, target_strain, vp_distance, target_vp_distance; ``kind``: the sigmoid's code)."""
    for i in range(values.shape[0]):
        strain_err = abs(input_of(values, targets, cols, i, 0) - input_of(values, targets, cols, i, 1))
        vp_err = abs(input_of(values, targets, cols, i, 2) - input_of(values, targets, cols, i, 3))
        out[0, i] = tolerance_of(strain_err, 0.0, strain_tol, strain_margin, kind, 0.1)
        out[1, i] = tolerance_of(vp_err, 0.0, vp_tol, vp_margin, kind, 0.1)
        out[2, i] = effort_of(action, i, 0)
        reward_and_success(out, i, weights, strain_err <= strain_tol and vp_err <= vp_tol)


class PostureTask(CompiledTask):
    """Reach a posture drawn per episode (no phonation: fast, for quick RL tests).

    Only the posture model runs (no vocal-fold oscillation, no sound; a step is 440
    samples = 88 posture steps). Targets are the steady-state VP distance and strain of a
    random activation vector (uniform in [0, 1]^5, 1 s of the posture model), so every
    target is reachable.

    | term | weight | value |
    |---|---|---|
    | strain | 0.5 | tolerance(\\|strain error\\|, bounds (0, ``strain_tol`` = 1) %, margin ``strain_margin`` = 10 %, ``sigmoid`` = gaussian) |
    | vp_distance | 0.5 | tolerance(\\|VP-distance error\\|, bounds (0, ``vp_tol`` = 5) %, margin ``vp_margin`` = 40 %, gaussian) |
    | effort | −0.05 | mean squared activation of the five muscles |

    Success: both errors within tolerance. Observation: strain, vp_distance, a_pgo, x02,
    y02, the activations, ``target_strain`` and ``target_vp_distance`` (%); in v1 (task
    option ``error_features``) also the signed errors ``strain_error`` = strain −
    target_strain and ``vp_distance_error`` = vp_distance − target_vp_distance
    (percentage points).

    The margins and the sigmoid are options (defaults as above) so that a training recipe
    can sharpen the reward near the target (``larynx_env/configs/benchmark/posture_ppo.yaml``); the
    registered task and every evaluation use the defaults.

    Target oversampling (training-time options, off by default): with probability
    ``high_strain_prob`` (in [0, 1], default 0) an episode's target activation draws CT
    uniform in ``high_strain_ct`` (default [0.5, 1]) and TA uniform in ``high_strain_ta``
    (default [0, 0.2]); with probability ``low_strain_prob`` (default 0; the two sum to at
    most 1) CT in ``low_strain_ct`` (default [0, 0.15]) and TA in ``low_strain_ta``
    (default [0.6, 1]); the other three muscles uniform in [0, 1] as always. The corners
    hold the extreme targets: under the uniform draw about 3 % of targets have a strain
    above 17 % and 3 % below −40 % (median −0.3 %); in the high-strain corner 36 % are above
    17 % (median 15 %), in the low-strain corner 51 % below −40 % (median −40 %). With both
    probabilities 0 the draws are exactly the registered task's (no extra random number is
    drawn); otherwise each reset draws one more uniform number first, which picks the
    corner (below ``high_strain_prob``: high; below their sum: low; else uniform).

    ## Version History

    * v1: v0 with ``error_features=True``: the strain and VP-distance errors observed after
      the targets (14 entries instead of 12); dynamics, rewards and success as v0.
    * v0: initial version (larynx-env 0.1.0); options ``strain_margin``, ``vp_margin`` and
      ``sigmoid`` added in 0.2.0 (defaults unchanged).
    * all versions: options ``high_strain_prob``, ``high_strain_ct``, ``high_strain_ta``,
      ``low_strain_prob``, ``low_strain_ct`` and ``low_strain_ta`` (training-time target
      oversampling) added in 0.2.0 (default off: v0 and v1 unchanged).
    """

    name = "Posture"
    phonation = False
    target_features = (
        Feature("target_strain", "%", -60.0, 40.0, "target VF strain"),
        Feature("target_vp_distance", "%", -20.0, 200.0, "target VP distance relative to rest"),
    )
    inputs = ("strain", "target_strain", "vp_distance", "target_vp_distance")

    @dataclass
    class Config(CompiledTask.Config):
        initial_activation: tuple = (0.2, 0.2, 0.1, 0.2, 0.2)
        strain_tol: float = 1.0       # % strain
        vp_tol: float = 5.0           # % VP distance
        strain_margin: float = 10.0   # % strain beyond strain_tol at which the term falls to 0.1
        vp_margin: float = 40.0       # % VP distance beyond vp_tol at which the term falls to 0.1
        sigmoid: str = "gaussian"     # shape of both terms outside their bounds (rewards.SIGMOIDS)
        high_strain_prob: float = 0.0         # probability of a target from the high-strain corner
        high_strain_ct: tuple = (0.5, 1.0)    # CT activation range of a high-strain corner target
        high_strain_ta: tuple = (0.0, 0.2)    # TA activation range of a high-strain corner target
        low_strain_prob: float = 0.0          # probability of a target from the low-strain corner
        low_strain_ct: tuple = (0.0, 0.15)    # CT activation range of a low-strain corner target
        low_strain_ta: tuple = (0.6, 1.0)     # TA activation range of a low-strain corner target

    @classmethod
    def reward_terms(cls):
        return (RewardTerm("strain", 0.5, "tolerance of the strain error (1 % bounds, 10 % margin)"),
                RewardTerm("vp_distance", 0.5, "tolerance of the VP-distance error (5 % bounds, 40 % margin)"),
                RewardTerm("effort", -0.05, "mean squared activation"))

    def validate(self):
        super().validate()
        c = self.config
        c.strain_tol = check_number("strain_tol", c.strain_tol, 0.0, 100.0)
        c.vp_tol = check_number("vp_tol", c.vp_tol, 0.0, 200.0)
        c.strain_margin = check_number("strain_margin", c.strain_margin, 0.0, 100.0, lo_open=True)
        c.vp_margin = check_number("vp_margin", c.vp_margin, 0.0, 400.0, lo_open=True)
        if c.sigmoid not in SIGMOIDS:
            raise ValueError(f"sigmoid: must be one of {', '.join(SIGMOIDS)}, got {c.sigmoid!r}")
        c.high_strain_prob = check_number("high_strain_prob", c.high_strain_prob, 0.0, 1.0)
        c.high_strain_ct = check_range("high_strain_ct", c.high_strain_ct, 0.0, 1.0)
        c.high_strain_ta = check_range("high_strain_ta", c.high_strain_ta, 0.0, 1.0)
        c.low_strain_prob = check_number("low_strain_prob", c.low_strain_prob, 0.0, 1.0)
        c.low_strain_ct = check_range("low_strain_ct", c.low_strain_ct, 0.0, 1.0)
        c.low_strain_ta = check_range("low_strain_ta", c.low_strain_ta, 0.0, 1.0)
        if c.high_strain_prob + c.low_strain_prob > 1.0:
            raise ValueError(f"low_strain_prob: high_strain_prob + low_strain_prob must be at most 1, got "
                             f"{c.high_strain_prob} + {c.low_strain_prob}")

    def draw_targets(self, rng, context):
        c = self.config
        corner = None
        if c.high_strain_prob > 0.0 or c.low_strain_prob > 0.0:
            u = rng.uniform()
            if u < c.high_strain_prob:
                corner = (c.high_strain_ct, c.high_strain_ta)
            elif u < c.high_strain_prob + c.low_strain_prob:
                corner = (c.low_strain_ct, c.low_strain_ta)
        a = rng.uniform(0.0, 1.0, 5)
        if corner is not None:        # order LCA, IA, PCA, CT, TA
            (ct0, ct1), (ta0, ta1) = corner
            a[3] = ct0 + (ct1 - ct0) * a[3]
            a[4] = ta0 + (ta1 - ta0) * a[4]
        p = posture(a, duration=1.0, params=context.params)
        return {"target_strain": 100.0 * p.strain, "target_vp_distance": p.vp_distance_pct}

    def fill(self, values, targets, cols, action, weights, lung_pressure, out):
        c = self.config
        _scores(values, targets, cols, action, c.strain_tol, c.strain_margin, c.vp_tol, c.vp_margin,
                SIGMOID_CODES[c.sigmoid], weights, out)
