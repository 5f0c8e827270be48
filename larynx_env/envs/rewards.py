"""Bounded, smooth reward shaping in the manner of dm_control's ``rewards.tolerance``.

All reward terms of the tasks are built from :func:`tolerance`: 1 inside ``bounds``,
decaying smoothly to ``value_at_margin`` at a distance ``margin`` outside them.

Each function has one implementation, over arrays (a compiled loop that calls libm per
element, so that a value is the same whether it is computed alone or in a batch of any
size); like dm_control's, a scalar argument gives a Python float.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

SIGMOIDS = ("gaussian", "linear", "quadratic", "long_tail", "reciprocal")
#: the sigmoids by code (the ``kind`` of :func:`tolerance_of`)
SIGMOID_CODES = {k: i for i, k in enumerate(SIGMOIDS)}
#: the code of the gaussian sigmoid in :func:`tolerance_of`
GAUSSIAN = SIGMOID_CODES["gaussian"]
_FLOAT64 = np.dtype(np.float64)


@njit(inline="always", error_model="numpy")
def tolerance_of(v, lo, hi, margin, kind, value_at_1):
    """:func:`tolerance` of one float, ``kind`` the code of the sigmoid (its index in
    :data:`SIGMOIDS`; an inlined block of the compiled loops)."""
    if not math.isfinite(v):
        return 0.0
    if lo <= v <= hi:
        return 1.0
    if margin == 0.0:
        return 0.0
    d = (lo - v if v < lo else v - hi) / margin
    if kind == 0:                                    # gaussian
        scale = math.sqrt(-2.0 * math.log(value_at_1))
        s = d * scale
        return math.exp(-0.5 * (s * s))
    if kind == 1:                                    # linear
        s = d * (1.0 - value_at_1)
        return 1.0 - s if abs(s) < 1.0 else 0.0
    if kind == 2:                                    # quadratic
        s = d * math.sqrt(1.0 - value_at_1)
        return 1.0 - s * s if abs(s) < 1.0 else 0.0
    if kind == 3:                                    # long_tail
        scale = math.sqrt(1.0 / value_at_1 - 1.0)
        s = d * scale
        return 1.0 / (s * s + 1.0)
    return 1.0 / (abs(d) * (1.0 / value_at_1 - 1.0) + 1.0)     # reciprocal


@njit(cache=True, error_model="numpy")
def _tolerance_loop(x, lo, hi, margin, kind, value_at_1, out):
    for i in range(x.shape[0]):
        out[i] = tolerance_of(x[i], lo, hi, margin, kind, value_at_1)


def tolerance(x, bounds=(0.0, 0.0), margin: float = 0.0, sigmoid: str = "gaussian",
              value_at_margin: float = 0.1):
    """1 when ``bounds[0] <= x <= bounds[1]``, else a sigmoid of the distance / margin.

    Parameters
    ----------
    x : float or array_like
        The quantity (e.g. an error in semitones), element by element.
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
    float in [0, 1] for a scalar ``x`` (as dm_control's), else a float64 array of the shape
    of ``x``; a non-finite element gives 0.
    """
    lo, hi = bounds
    if lo > hi:
        raise ValueError(f"bounds: lower bound {lo} exceeds upper bound {hi}")
    if margin < 0:
        raise ValueError(f"margin: must be >= 0, got {margin}")
    kind = SIGMOID_CODES.get(sigmoid)
    if kind is None:
        raise ValueError(f"sigmoid: unknown {sigmoid!r}; valid: {', '.join(SIGMOIDS)}")
    if is_float_vector(x):                        # the common case: float64[n], contiguous
        out = np.empty(x.shape[0])
        _tolerance_loop(x, float(lo), float(hi), float(margin), kind, float(value_at_margin), out)
        return out
    a = np.asarray(x, dtype=np.float64)
    flat = np.ascontiguousarray(a.reshape(-1))
    out = np.empty(flat.shape[0])
    _tolerance_loop(flat, float(lo), float(hi), float(margin), kind, float(value_at_margin), out)
    return float(out[0]) if a.ndim == 0 else out.reshape(a.shape)


def is_float_vector(x) -> bool:
    """Whether ``x`` is a C-contiguous 1-D float64 array (what the compiled loops take as is)."""
    return type(x) is np.ndarray and x.dtype is _FLOAT64 and x.ndim == 1 and x.flags.c_contiguous


def as_float_vector(x) -> np.ndarray:
    """``x`` as a C-contiguous 1-D float64 array (``x`` itself if it is one; a scalar gives
    one element)."""
    if is_float_vector(x):
        return x
    return np.ascontiguousarray(np.asarray(x, dtype=np.float64).reshape(-1))


@njit(inline="always", error_model="numpy")
def bounded(v, lo, hi):
    """``np.minimum(np.maximum(v, lo), hi)`` of a float that is not NaN: on a tie (-0.0
    against +0.0) the bound, the second operand, as NumPy's ufuncs give (an inlined block of
    the compiled loops)."""
    v = v if v > lo else lo
    return v if v < hi else hi


@njit(inline="always", error_model="numpy")
def minimum(a, b):
    """``np.minimum`` of two floats: NaN if either is NaN, else the smaller; on a tie
    (-0.0 against +0.0) the second operand, as NumPy's (an inlined block)."""
    if a != a:
        return a
    return a if a < b else b


@njit(inline="always", error_model="numpy")
def clip01(v):
    """``np.clip(v, 0.0, 1.0)`` of a float: NaN and -0.0 stay as they are, as NumPy's (an
    inlined block)."""
    if v < 0.0:
        return 0.0
    return 1.0 if v > 1.0 else v


@njit(inline="always", error_model="numpy")
def semitone(f, f_ref):
    """12 log2(f / f_ref) of two floats; -48 st where f <= 0, f_ref <= 0 or f is not finite
    (the element of :func:`semitones`; an inlined block of the compiled loops)."""
    if f <= 0.0 or f_ref <= 0.0 or not math.isfinite(f):
        return -48.0
    return 12.0 * math.log2(f / f_ref)


@njit(cache=True, error_model="numpy")
def _semitones_loop(f, f_ref, out):
    for i in range(f.shape[0]):
        out[i] = semitone(f[i], f_ref[i])


def semitones(f, f_ref):
    """Signed interval from ``f_ref`` to ``f`` in semitones, 12 log2(f / f_ref), element by element;
    -48 st (a floor) where f <= 0, f_ref <= 0 or f is not finite.

    A scalar pair gives a Python float, arrays (broadcast together) a float64 array.
    """
    if is_float_vector(f) and is_float_vector(f_ref) and f.shape == f_ref.shape:     # the common case
        out = np.empty(f.shape[0])
        _semitones_loop(f, f_ref, out)
        return out
    f = np.asarray(f, dtype=np.float64)
    f_ref = np.asarray(f_ref, dtype=np.float64)
    if f.shape != f_ref.shape:
        f, f_ref = np.broadcast_arrays(f, f_ref)
    out = np.empty(f.size)
    _semitones_loop(np.ascontiguousarray(f.reshape(-1)), np.ascontiguousarray(f_ref.reshape(-1)), out)
    return float(out[0]) if f.ndim == 0 else out.reshape(f.shape)
