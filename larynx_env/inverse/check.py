"""Posterior predictive check and derived quantities from posterior draws.

:func:`predictive_check` simulates ``n`` posterior draws the way the training voices were
simulated (:mod:`larynx_env.inverse.simulation`) and compares their features with the
observed ones:

* per feature, the **robust z**: the observed value's distance from the predictive
  median in units of the predictive spread (interquartile range / 1.349, the SD of a
  normal distribution), floored at :data:`SCALE_FLOOR` of the feature's training range so
  that a feature the posterior pins down tightly does not flag round-off; a feature with
  ``|z| >`` :data:`Z_MAX` lies outside what the posterior's voices produce and is named;
* the **distance** of the observed feature vector from the predictive features, the
  Mahalanobis distance under the predictive mean and covariance (Ledoit-Wolf-like
  shrinkage towards the diagonal, 10 %);
* its **p-value**: the fraction of the predictive voices whose own distance (leave-one-out
  mean and covariance) is at least as large; a recording the model reproduces lies among its
  predictive voices (p is uniform), one the model cannot produce lies far outside (p ~ 0);
* the **phonating fraction** of the predictive draws;
* whether the observed features lie within the training range (the central 99.8 % of
  the training voices' features for the vowel).

The check fails (``ok`` False, a message starting "OUTSIDE THE MODEL'S RANGE") when a
feature's ``|z|`` exceeds :data:`Z_MAX`, p < :data:`P_MIN`, fewer than
:data:`PHONATING_MIN` of the draws phonate, or a feature lies outside the training range;
the message names the features outside and how far.

Calibration of :data:`Z_MAX` (measured with the posterior shipped at commit 708e43a, 100
predictive simulations, 1 s voices of /A/ with typical variability): on 30 held-out male
voices of the prior's phonating region the check flags 3 (10 %; 17 % with Z_MAX = 4, 13 %
with 5); of 30 voices of the female larynx and tract (random phonating activations and
pressures) it flags 21 (70 %; the rules without the z test flag 40 %). Recheck both
rates when the posterior is retrained.

The same simulations give the derived quantities (:data:`larynx_env.inverse.simulation.DERIVED`):
contact pressure, mean and DC flow, as distributions over the posterior.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .features import FEATURES
from .simulation import DERIVED, SimConfig, simulate_features

__all__ = ["PredictiveCheck", "predictive_check", "assess", "robust_z", "P_MIN", "PHONATING_MIN", "Z_MAX", "SCALE_FLOOR"]

#: p-value below which the recording is declared outside the model's range
P_MIN = 0.01
#: fraction of the posterior draws that must phonate
PHONATING_MIN = 0.5
#: robust z beyond which a feature is outside the posterior's predictive voices
Z_MAX = 6.0
#: floor of a feature's predictive scale, as a fraction of its training range (central 99.8 %)
SCALE_FLOOR = 0.01
_SHRINK = 0.1


@dataclass
class PredictiveCheck:
    """Outcome of :func:`predictive_check` (see the module docstring)."""

    ok: bool
    p_value: float
    distance: float
    phonating_fraction: float
    z: dict
    out_of_range: list
    outside: list
    message: str
    n: int

    def to_dict(self) -> dict:
        return {"ok": self.ok, "p_value": self.p_value, "distance": self.distance,
                "phonating_fraction": self.phonating_fraction, "z": self.z, "outside": self.outside,
                "out_of_range": self.out_of_range,
                "message": self.message, "n_simulations": self.n}


def _maha(x: np.ndarray, ref: np.ndarray) -> float:
    mu = ref.mean(axis=0)
    c = np.cov(ref, rowvar=False)
    c = (1 - _SHRINK) * c + _SHRINK * np.diag(np.diag(c)) + 1e-9 * np.eye(len(mu))
    d = x - mu
    return float(np.sqrt(d @ np.linalg.solve(c, d)))


def robust_z(observed: np.ndarray, predictive: np.ndarray, floor=None) -> np.ndarray:
    """Per feature, (observed - predictive median) / (predictive IQR / 1.349), the scale
    floored at ``floor`` (array per feature, or None)."""
    med = np.median(predictive, axis=0)
    q1, q3 = np.quantile(predictive, [0.25, 0.75], axis=0)
    scale = (q3 - q1) / 1.349
    if floor is not None:
        scale = np.maximum(scale, floor)
    return (np.asarray(observed, dtype=float) - med) / np.maximum(scale, 1e-12)


def predictive_check(samples, observed, feature_names, vowel: str, sim_config: dict | None = None,
                     feature_range=None, n: int = 100, seed: int = 0):
    """Simulate ``n`` of the posterior ``samples`` and check the ``observed`` features.

    Returns ``(PredictiveCheck, derived)`` with ``derived`` = ``{name: values}`` of the
    :data:`DERIVED` quantities over the phonating predictive draws.
    """
    cfg = SimConfig(**(sim_config or {}))
    rng = np.random.default_rng(seed)
    samples = np.asarray(samples, dtype=float)
    idx = rng.choice(len(samples), size=min(int(n), len(samples)), replace=False)
    cols = [FEATURES.index(f) for f in feature_names]
    xs, ds = [], []
    for i in idx:
        x, _, d = simulate_features(samples[i], vowel, int(rng.integers(2 ** 31 - 1)), cfg, derived=True)
        if x is not None:
            xs.append(x[cols])
            ds.append(d)
    m = len(idx)
    derived = {k: np.array([d[j] for d in ds]) for j, k in enumerate(DERIVED)}
    X = np.array(xs) if xs else np.zeros((0, len(cols)))
    return assess(observed, X, feature_names, m, feature_range=feature_range), derived


def assess(observed, predictive, feature_names, n_simulated: int, feature_range=None, z_max: float = Z_MAX,
           p_min: float = P_MIN) -> PredictiveCheck:
    """The check's verdict from the observed features and those of the phonating predictive
    voices ``predictive`` (k, n_features) out of ``n_simulated`` simulated draws."""
    obs = np.asarray(observed, dtype=float)
    X = np.asarray(predictive, dtype=float).reshape(-1, obs.size)
    m = int(n_simulated)
    frac = len(X) / m if m else 0.0
    out_of_range, floor = [], None
    if feature_range is not None:
        lo, hi = (np.asarray(r, dtype=float) for r in feature_range)
        out_of_range = [f"{nm} = {v:.3g} (training range {a:.3g} to {b:.3g})"
                        for nm, v, a, b in zip(feature_names, obs, lo, hi) if not a <= v <= b]
        floor = SCALE_FLOOR * (hi - lo)
    if len(X) < 10:
        msg = (f"OUTSIDE THE MODEL'S RANGE: only {len(X)} of {m} posterior draws phonate when simulated; "
               f"the posterior is not a description of this voice")
        return PredictiveCheck(False, 0.0, float("nan"), frac, {}, out_of_range, [], msg, m)
    dist = _maha(obs, X)
    own = np.array([_maha(X[k], np.delete(X, k, axis=0)) for k in range(len(X))])
    p = float((1 + np.sum(own >= dist)) / (1 + len(own)))
    zv = robust_z(obs, X, floor)
    z = dict(zip(feature_names, map(float, zv)))
    lo_p, hi_p = np.quantile(X, [0.01, 0.99], axis=0)
    order = np.argsort(-np.abs(zv))
    outside = [f"{feature_names[j]} = {obs[j]:.3g} (z = {zv[j]:+.1f}; the posterior's voices give "
               f"{lo_p[j]:.3g} to {hi_p[j]:.3g})" for j in order if abs(zv[j]) > z_max]
    ok = not outside and p >= p_min and frac >= PHONATING_MIN and not out_of_range
    head = "predictive check passed" if ok else "OUTSIDE THE MODEL'S RANGE"
    reasons = []
    if outside:
        reasons.append(f"features the posterior's simulated voices do not produce (|z| > {z_max:g}): "
                       + "; ".join(outside))
    if p < p_min:
        reasons.append(f"the simulated voices of the posterior do not reproduce the features jointly "
                       f"(p = {p:.3f} < {p_min})")
    if frac < PHONATING_MIN:
        reasons.append(f"only {100 * frac:.0f} % of the posterior draws phonate")
    if out_of_range:
        reasons.append("features outside every training voice: " + "; ".join(out_of_range))
    detail = ", ".join(f"{feature_names[j]} z = {zv[j]:+.1f}" for j in order[:3])
    msg = (f"{head}: p = {p:.2f} over {len(X)} predictive simulations ({100 * frac:.0f} % phonate); "
           f"farthest features: {detail}")
    if reasons:
        msg += ". " + "; ".join(reasons) + ". Do not read the posterior as this voice's muscles"
    return PredictiveCheck(ok, p, dist, frac, z, out_of_range, outside, msg, m)
