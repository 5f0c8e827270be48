"""Blocks of the tasks' compiled reward terms, the arrays they take, and option checks."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..rewards import GAUSSIAN, as_float_vector, semitone, tolerance_of


@njit(inline="always", error_model="numpy")
def pitch_pair(f0, target, tol_st, margin_st, coarse_margin_st):
    """'pitch' (precise) and 'pitch_coarse' (wide basin) of one env: gaussian tolerances of
    the f0 error in semitones, bounds (0, ``tol_st``), margins ``margin_st`` and
    ``coarse_margin_st`` (an inlined block of the tasks' compiled terms)."""
    err = abs(semitone(f0, target))
    return (tolerance_of(err, 0.0, tol_st, margin_st, GAUSSIAN, 0.1),
            tolerance_of(err, 0.0, tol_st, coarse_margin_st, GAUSSIAN, 0.1))


@njit(inline="always", error_model="numpy")
def pitch_met(f0, target, success_st):
    """Whether one env's f0 is within ``success_st`` semitones of its target (an inlined block)."""
    return abs(semitone(f0, target)) < success_st


@njit(inline="always", error_model="numpy")
def loudness_pair(spl, target, tol_db, margin_db, coarse_margin_db):
    """'loudness' and 'loudness_coarse' of one env: gaussian tolerances of the SPL error in
    dB (a silent env, SPL <= 0 dB, counts as an error of 100 dB; an inlined block)."""
    err = abs(spl - target) if spl > 0.0 else 100.0
    return (tolerance_of(err, 0.0, tol_db, margin_db, GAUSSIAN, 0.1),
            tolerance_of(err, 0.0, tol_db, coarse_margin_db, GAUSSIAN, 0.1))


@njit(inline="always", error_model="numpy")
def effort_of(action, i, j):
    """Mean squared activation of the five muscles ``action[i, j:j + 5]``, in [0, 1], summed
    in muscle order (an inlined block)."""
    a0, a1, a2, a3, a4 = action[i, j], action[i, j + 1], action[i, j + 2], action[i, j + 3], action[i, j + 4]
    return ((((a0 * a0 + a1 * a1) + a2 * a2) + a3 * a3) + a4 * a4) / 5.0


@njit(inline="always", error_model="numpy")
def input_of(values, targets, cols, i, k):
    """Input ``k`` of env ``i`` of a task's compiled loop: column ``cols[k]`` of ``values``
    (the env's features) if it is >= 0, else column ``-1 - cols[k]`` of ``targets`` (an
    inlined block; :meth:`larynx_env.envs.tasks.base.CompiledTask.columns`)."""
    c = cols[k]
    return values[i, c] if c >= 0 else targets[i, -1 - c]


@njit(inline="always", error_model="numpy")
def reward_and_success(out, i, weights, met):
    """The last two rows of env ``i``'s scores: the reward, the weighted sum of the terms in
    rows ``0 .. len(weights) - 1`` summed in their order, and 1.0 if ``met`` (success) else
    0.0 (an inlined block closing each task's loop)."""
    k = weights.shape[0]
    r = 0.0
    for j in range(k):
        r = r + weights[j] * out[j, i]
    out[k, i] = r
    out[k + 1, i] = 1.0 if met else 0.0


def column_of(values: np.ndarray, targets: np.ndarray, cols: np.ndarray, k: int) -> np.ndarray:
    """Input ``k`` of every env as :func:`input_of` reads it (float64[n], a view)."""
    c = int(cols[k])
    return values[:, c] if c >= 0 else targets[:, -1 - c]


def env_vector(name: str, x, n: int) -> np.ndarray:
    """``x`` (one value per env) as a C-contiguous float64[n]; ``ValueError`` naming ``name``
    if it has another length."""
    v = as_float_vector(x)
    if v.shape[0] != n:
        raise ValueError(f"{name}: expected {n} values (one per env), got {v.shape[0]}")
    return v


def env_vectors(names: tuple, *xs) -> list:
    """``xs`` (one value per env each) as C-contiguous float64[n] arrays of one length ``n``,
    what the compiled terms take; ``ValueError`` naming the entry (``names``) whose length
    differs from the first's."""
    out = [as_float_vector(x) for x in xs]
    n = out[0].shape
    if any([x.shape != n for x in out]):
        name, x = next((k, x) for k, x in zip(names, out) if x.shape != n)
        raise ValueError(f"{name}: expected {n[0]} values (one per env, as {names[0]}), got {x.shape[0]}")
    return out


def env_actions(action, n: int, width: int) -> np.ndarray:
    """``action`` as C-contiguous float64[n, >= width] (one row of activations per env);
    ``ValueError`` naming ``action`` otherwise."""
    a = np.ascontiguousarray(action, dtype=np.float64)         # ``action`` itself if it is one
    if a.ndim != 2 or a.shape[0] != n or a.shape[1] < width:
        raise ValueError(f"action: expected float64[{n}, >= {width}] (a row of activations per env), got shape "
                         f"{a.shape}")
    return a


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
