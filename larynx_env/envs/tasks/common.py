"""Reward-term helpers shared by the tasks."""
from __future__ import annotations

import math

import numpy as np

from ..rewards import semitones, tolerance


def pitch_terms(f0: float, target: float, tol_st: float, margin_st: float, coarse_margin_st: float) -> dict:
    """'pitch' (precise) and 'pitch_coarse' (wide basin) tolerance terms of the f0 error in semitones."""
    err = abs(semitones(f0, target))
    return {
        "pitch": tolerance(err, (0.0, tol_st), margin_st, "gaussian"),
        "pitch_coarse": tolerance(err, (0.0, tol_st), coarse_margin_st, "gaussian"),
    }


def loudness_terms(spl: float, target: float, tol_db: float, margin_db: float, coarse_margin_db: float) -> dict:
    """'loudness' and 'loudness_coarse' tolerance terms of the SPL error in dB."""
    err = abs(spl - target) if spl > 0 else 100.0
    return {
        "loudness": tolerance(err, (0.0, tol_db), margin_db, "gaussian"),
        "loudness_coarse": tolerance(err, (0.0, tol_db), coarse_margin_db, "gaussian"),
    }


def effort(action: np.ndarray) -> float:
    """Mean squared activation of the five muscles, in [0, 1]."""
    a = np.asarray(action[:5], dtype=float)
    return float(np.mean(a * a))


def log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def check_range(name: str, value, lo: float, hi: float):
    v = tuple(float(x) for x in value)
    if len(v) != 2 or not (lo <= v[0] < v[1] <= hi):
        raise ValueError(f"{name}: expected [low, high] with {lo} <= low < high <= {hi}, got {value!r}")
    return v
