"""Reward-term helpers shared by the tasks (on arrays over envs) and option checks."""
from __future__ import annotations

import math

import numpy as np

from ..rewards import semitones, tolerance


def pitch_terms(f0, target, tol_st: float, margin_st: float, coarse_margin_st: float) -> dict:
    """'pitch' (precise) and 'pitch_coarse' (wide basin) tolerance terms of the f0 error in
    semitones (float64 arrays over envs)."""
    err = np.abs(semitones(f0, target))
    return {
        "pitch": tolerance(err, (0.0, tol_st), margin_st, "gaussian"),
        "pitch_coarse": tolerance(err, (0.0, tol_st), coarse_margin_st, "gaussian"),
    }


def loudness_terms(spl, target, tol_db: float, margin_db: float, coarse_margin_db: float) -> dict:
    """'loudness' and 'loudness_coarse' tolerance terms of the SPL error in dB (arrays over
    envs; a silent env, SPL <= 0 dB, counts as an error of 100 dB)."""
    spl = np.asarray(spl, dtype=np.float64)
    err = np.where(spl > 0, np.abs(spl - target), 100.0)
    return {
        "loudness": tolerance(err, (0.0, tol_db), margin_db, "gaussian"),
        "loudness_coarse": tolerance(err, (0.0, tol_db), coarse_margin_db, "gaussian"),
    }


def effort(action) -> np.ndarray:
    """Mean squared activation of the first five muscles of each row of ``action``
    (float64[n, >= 5]), in [0, 1]: float64[n], summed in muscle order."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape[0] == 1:              # one env: the same arithmetic on its five floats
        return np.array([_mean_square(*a[0, :5].tolist())])
    return _mean_square(*a[:, :5].T)


def _mean_square(a0, a1, a2, a3, a4):
    """(a0² + a1² + a2² + a3² + a4²) / 5, summed left to right (floats or arrays alike)."""
    return ((((a0 * a0 + a1 * a1) + a2 * a2) + a3 * a3) + a4 * a4) / 5.0


def clip01(x) -> np.ndarray:
    """``x`` clipped to [0, 1] (float64 array)."""
    return np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)


def log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def check_number(name: str, value, lo: float | None = None, hi: float | None = None, *,
                 lo_open: bool = False, integer: bool = False) -> float:
    """A finite number (optionally an integer) in [lo, hi] (``(lo, hi]`` with ``lo_open``)."""
    kind = "an integer" if integer else "a number"
    rng = ("" if lo is None and hi is None else
           f" in {'(' if lo_open else '['}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}]")
    ok = _is_number(value) and math.isfinite(float(value))
    if ok and integer:
        ok = float(value) == int(value)
    if ok:
        v = float(value)
        ok = (lo is None or (v > lo if lo_open else v >= lo)) and (hi is None or v <= hi)
    if not ok:
        raise ValueError(f"{name}: expected {kind}{rng}, got {value!r}")
    return int(value) if integer else float(value)


def check_range(name: str, value, lo: float, hi: float):
    """A [low, high] pair with lo <= low < high <= hi."""
    try:
        v = tuple(float(x) for x in value) if not isinstance(value, (str, bytes)) else ()
    except (TypeError, ValueError):
        v = ()
    if len(v) != 2 or not all(math.isfinite(x) for x in v) or not (lo <= v[0] < v[1] <= hi):
        raise ValueError(f"{name}: expected [low, high] with {lo} <= low < high <= {hi}, got {value!r}")
    return v


def check_activation(name: str, value) -> tuple:
    """Five activations in [0, 1] (LCA, IA, PCA, CT, TA)."""
    try:
        a = np.asarray(value, dtype=float) if not isinstance(value, (str, bytes)) else np.zeros(0)
    except (TypeError, ValueError):
        a = np.zeros(0)
    if a.shape != (5,) or np.any(~np.isfinite(a)) or np.any(a < 0) or np.any(a > 1):
        raise ValueError(f"{name}: expected 5 numbers in [0, 1] (LCA, IA, PCA, CT, TA), got {value!r}")
    return tuple(float(x) for x in a)
