"""Bounded, smooth reward shaping in the manner of dm_control's ``rewards.tolerance``.

All reward terms of the tasks are built from :func:`tolerance`: 1 inside ``bounds``,
decaying smoothly to ``value_at_margin`` at a distance ``margin`` outside them.
"""
from __future__ import annotations

import math

SIGMOIDS = ("gaussian", "linear", "quadratic", "long_tail", "reciprocal")


def _sigmoid(x: float, value_at_1: float, kind: str) -> float:
    if kind == "gaussian":
        scale = math.sqrt(-2.0 * math.log(value_at_1))
        return math.exp(-0.5 * (x * scale) ** 2)
    if kind == "long_tail":
        scale = math.sqrt(1.0 / value_at_1 - 1.0)
        return 1.0 / ((x * scale) ** 2 + 1.0)
    if kind == "reciprocal":
        scale = 1.0 / value_at_1 - 1.0
        return 1.0 / (abs(x) * scale + 1.0)
    if kind == "linear":
        scale = 1.0 - value_at_1
        s = x * scale
        return 1.0 - s if abs(s) < 1.0 else 0.0
    if kind == "quadratic":
        scale = math.sqrt(1.0 - value_at_1)
        s = x * scale
        return 1.0 - s * s if abs(s) < 1.0 else 0.0
    raise ValueError(f"sigmoid: unknown {kind!r}; valid: {', '.join(SIGMOIDS)}")


def tolerance(x: float, bounds=(0.0, 0.0), margin: float = 0.0, sigmoid: str = "gaussian",
              value_at_margin: float = 0.1) -> float:
    """1 when ``bounds[0] <= x <= bounds[1]``, else a sigmoid of the distance / margin.

    Parameters
    ----------
    x : float
        The quantity (e.g. an error in semitones).
    bounds : (float, float)
        Interval of full reward.
    margin : float
        Distance outside the bounds at which the reward falls to ``value_at_margin``;
        0 gives a step.
    sigmoid : str
        Shape outside the bounds (see :data:`SIGMOIDS`).
    value_at_margin : float
        Reward at ``margin`` from the bounds, in (0, 1).

    Returns
    -------
    float in [0, 1]; a non-finite ``x`` gives 0.
    """
    lo, hi = bounds
    if lo > hi:
        raise ValueError(f"bounds: lower bound {lo} exceeds upper bound {hi}")
    if margin < 0:
        raise ValueError(f"margin: must be >= 0, got {margin}")
    if not math.isfinite(x):
        return 0.0
    if lo <= x <= hi:
        return 1.0
    if margin == 0.0:
        return 0.0
    d = (lo - x if x < lo else x - hi) / margin
    return float(_sigmoid(d, value_at_margin, sigmoid))


def semitones(f: float, f_ref: float) -> float:
    """Signed interval from ``f_ref`` to ``f`` in semitones; -inf-like 48 st when f <= 0."""
    if f <= 0.0 or f_ref <= 0.0 or not math.isfinite(f):
        return -48.0
    return 12.0 * math.log2(f / f_ref)
