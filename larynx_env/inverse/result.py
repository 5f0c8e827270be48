"""Results of an inversion: posterior draws with their intervals, and tracks over time."""
from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from .prior import HIGH, LOW, NAMES, UNITS, cocontraction_terms

__all__ = ["InverseResult", "TrackResult", "central_interval"]


def central_interval(samples: np.ndarray, level: float, axis: int = 0) -> np.ndarray:
    """Central ``level`` interval of ``samples`` along ``axis``: lower and upper bounds
    stacked on a new first axis."""
    if not 0.0 < float(level) < 1.0:
        raise ValueError(f"level: must be in (0, 1), got {level!r}")
    a = 0.5 * (1.0 - float(level))
    return np.quantile(samples, [a, 1.0 - a], axis=axis)


@dataclass
class InverseResult:
    """Posterior of (LCA, IA, PCA, CT, TA, ps) given one voice.

    Attributes
    ----------
    names : the parameter names (ps in Pa)
    samples : (n, 6) posterior draws
    features : the observed feature vector; feature_names : its names
    vowel : the vowel conditioned on; calibrated : whether the level (spl) was used
    check : the posterior predictive check (:class:`larynx_env.inverse.check.PredictiveCheck`)
        or None when it was not run
    derived : derived quantities as ``{name: samples}`` (co-contraction terms from the
        draws; contact pressure, mean and DC flow from the predictive simulations)
    n_segments : analysis segments of the recording the draws pool
    clipped_fraction : fraction of the draws clipped to the prior box because the flow put
        (almost) all its mass outside it for a segment (see :func:`larynx_env.inverse.sampling.sample_in_box`); a large
        value means the voice lies outside what the posterior was trained on
    """

    samples: np.ndarray
    features: np.ndarray
    feature_names: tuple
    vowel: str
    calibrated: bool
    check: object = None
    derived: dict = field(default_factory=dict)
    n_segments: int = 1
    clipped_fraction: float = 0.0
    names: tuple = NAMES

    @property
    def mean(self) -> np.ndarray:
        """Posterior mean of each parameter (6,)."""
        return self.samples.mean(axis=0)

    @property
    def sd(self) -> np.ndarray:
        """Posterior standard deviation of each parameter (6,)."""
        return self.samples.std(axis=0, ddof=1)

    def interval(self, level: float = 0.9) -> np.ndarray:
        """Central ``level`` interval per parameter: array (2, 6) (lower row, upper row)."""
        return central_interval(self.samples, level)

    def derived_summary(self, level: float = 0.9) -> dict:
        """Mean and central interval of each derived quantity: ``{name: (mean, lo, hi)}``."""
        out = {}
        for k, v in {**{f"cocontraction_{k}": v for k, v in cocontraction_terms(self.samples).items()},
                     **self.derived}.items():
            v = np.asarray(v, dtype=float)
            v = v[np.isfinite(v)]
            if v.size:
                lo, hi = central_interval(v[:, None], level)[:, 0]
                out[k] = (float(np.mean(v)), float(lo), float(hi))
        return out

    def summary(self, level: float = 0.9) -> str:
        """A table of the posterior means, SDs and central intervals, the derived quantities and the check."""
        iv = self.interval(level)
        pct = f"{100 * level:g} %"
        lines = [f"posterior given vowel /{self.vowel}/ ({'calibrated: level used' if self.calibrated else 'level-free'}"
                 f", {len(self.samples)} draws, {self.n_segments} segment(s))",
                 f"{'parameter':<24}{'mean':>9}{'sd':>9}{pct + ' interval':>22}   prior range"]
        for j, (nm, u) in enumerate(zip(self.names, UNITS)):
            scale = 1.0
            label = nm if u == "-" else f"{nm} [{u}]"
            lines.append(f"{label:<24}{self.mean[j] * scale:>9.3g}{self.sd[j] * scale:>9.3g}"
                         f"{f'[{iv[0, j]:.3g}, {iv[1, j]:.3g}]':>22}   [{LOW[j]:g}, {HIGH[j]:g}]")
        ds = self.derived_summary(level)
        if ds:
            lines.append("derived quantities")
            for k, (m, lo, hi) in ds.items():
                lines.append(f"  {k:<22}{m:>9.3g}{'':>9}{f'[{lo:.3g}, {hi:.3g}]':>22}")
        if self.clipped_fraction > 0:
            lines.append(f"warning: {100 * self.clipped_fraction:.0f} % of the draws lay outside the prior box "
                         f"(the flow's leakage) and were clipped to it: the voice is outside the training range")
        if self.check is not None:
            lines.append(self.check.message)
        return "\n".join(lines)

    def to_dict(self, level: float = 0.9) -> dict:
        """A JSON-ready summary (means, SDs, intervals, derived quantities, the check)."""
        iv = self.interval(level)
        return {"vowel": self.vowel, "calibrated": self.calibrated, "n_samples": int(len(self.samples)),
                "n_segments": int(self.n_segments), "level": level,
                "clipped_fraction": float(self.clipped_fraction),
                "parameters": {nm: {"mean": float(self.mean[j]), "sd": float(self.sd[j]),
                                    "lower": float(iv[0, j]), "upper": float(iv[1, j])}
                               for j, nm in enumerate(self.names)},
                "features": dict(zip(self.feature_names, map(float, self.features))),
                "derived": {k: dict(zip(("mean", "lower", "upper"), v)) for k, v in self.derived_summary(level).items()},
                "check": None if self.check is None else self.check.to_dict()}

    def to_json(self, path, level: float = 0.9) -> None:
        with open(path, "w") as fh:
            json.dump(self.to_dict(level), fh, indent=1)
            fh.write("\n")


@dataclass
class TrackResult:
    """Posterior summaries per analysis window of a time-varying voice.

    Attributes
    ----------
    times : (m,) window centres, s; names : the parameter names
    mean : (m, 6) posterior means; lower, upper : (m, 6) central 90 % bounds
    voiced : (m,) whether each window passed the voicing check (rows of unvoiced windows are NaN)
    problems : per window, the reason it was skipped (or None)
    """

    times: np.ndarray
    mean: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    voiced: np.ndarray
    problems: list
    vowel: str
    calibrated: bool
    names: tuple = NAMES

    def to_dict(self) -> dict:
        def rows(a):
            return [[None if not np.isfinite(v) else float(v) for v in r] for r in a]
        return {"vowel": self.vowel, "calibrated": self.calibrated, "names": list(self.names),
                "times": self.times.tolist(), "mean": rows(self.mean), "lower": rows(self.lower),
                "upper": rows(self.upper), "voiced": self.voiced.tolist(), "problems": self.problems}
