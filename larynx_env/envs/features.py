"""Observation features computed from the last analysis window of simulator output.

Every feature has a name, a unit and finite bounds (the observation space); values are
clipped to their bounds and NaN is replaced by the documented "absent" value (0), so
observations are always finite.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .. import layout as L
from ..constants import FS, RHO
from ..measures import f0_refined_batch

P_REF = 2.0e-5          # Pa
VOICING_THRESHOLD = 0.5
#: A_g peak-to-peak (mm²) below which the window does not count as oscillating: the
#: voicing strength is multiplied by a gate rising linearly from 0 at ``AG_PP_GATE[0]``
#: to 1 at ``AG_PP_GATE[1]``. With aspiration noise on, a non-oscillating glottis jitters
#: at the folds' resonance with A_g peak-to-peak up to ~0.8 mm² and a normalised
#: autocorrelation of 0.5-0.9 (it would pass for voice); self-sustained oscillation has
#: peak-to-peak >= ~1.8 mm² even at 300 Pa (see docs/environments.md).
AG_PP_GATE = (0.6, 1.2)


@dataclass(frozen=True)
class Feature:
    name: str
    unit: str
    low: float
    high: float
    description: str


#: phonation features, in observation order
PHONATION_FEATURES = (
    Feature("ag_max", "mm^2", 0.0, 120.0, "maximum glottal area A_g over the window"),
    Feature("ag_min", "mm^2", 0.0, 120.0, "minimum glottal area over the window"),
    Feature("ag_mean", "mm^2", 0.0, 120.0, "mean glottal area over the window"),
    Feature("a_pgo", "mm^2", 0.0, 60.0, "posterior glottal opening area (end of window)"),
    Feature("dc_flow", "mL/s", -1000.0, 10000.0, "minimum glottal flow over the window"),
    Feature("ac_flow", "mL/s", 0.0, 10000.0, "peak-to-peak glottal flow over the window"),
    Feature("mfdr", "L/s^2", 0.0, 20000.0, "maximum flow declination rate, max(-dU/dt)"),
    Feature("f0", "Hz", 0.0, 1000.0, "fundamental frequency of A_g (0 when unvoiced); normalised "
            "autocorrelation peak refined by parabolic interpolation"),
    Feature("voicing", "-", 0.0, 1.0, "voicing strength: normalised autocorrelation of A_g at the f0 peak, "
            "gated to 0 when A_g peak-to-peak < 0.6 mm^2 (full above 1.2 mm^2); voiced when >= 0.5"),
    Feature("spl", "dB", 0.0, 150.0, "far-field SPL (free-field monopole from the lip flow) at the "
            "configured distance (default 0.3 m)"),
    Feature("h1h2", "dB", -40.0, 60.0, "H1-H2 of the glottal flow spectrum (0 when unvoiced)"),
    Feature("lh_ratio", "dB", -40.0, 80.0, "energy of P_o below 4 kHz over energy above 4 kHz"),
    Feature("strain", "%", -60.0, 40.0, "vocal-fold strain"),
    Feature("vp_distance", "%", -20.0, 200.0, "vocal-process distance relative to the zero-activation rest"),
    Feature("contact_pressure", "kPa", 0.0, 100.0, "peak mean contact pressure of the cover masses"),
)

#: posture-only features (Posture-v0)
POSTURE_FEATURES = (
    Feature("strain", "%", -60.0, 40.0, "vocal-fold strain"),
    Feature("vp_distance", "%", -20.0, 200.0, "vocal-process distance relative to the zero-activation rest"),
    Feature("a_pgo", "mm^2", 0.0, 60.0, "posterior glottal opening area"),
    Feature("x02", "mm", -2.0, 10.0, "vocal-process half-width"),
    Feature("y02", "mm", -10.0, 25.0, "vocal-process y coordinate (anterior positive)"),
)

ACTIVATION_FEATURES = tuple(
    Feature(f"a_{m}", "-", 0.0, 1.0, f"current {m} activation") for m in ("LCA", "IA", "PCA", "CT", "TA"))
LUNG_FEATURE = Feature("lung_pressure", "kPa", 0.0, 10.0, "current lung pressure P_L")


@lru_cache(maxsize=8)
def _hann(n: int) -> np.ndarray:
    w = np.hanning(n)
    w.flags.writeable = False
    return w


@lru_cache(maxsize=8)
def _nfft(n: int) -> int:
    return 1 << (2 * n - 1).bit_length()        # power of two >= 2n (fastest with numpy's FFT)


def _peak(su: np.ndarray, fc: float, bw: float, df: float) -> float:
    """Largest magnitude of ``su`` within fc ± bw, refined by parabolic interpolation in log magnitude."""
    lo = int(max(1, math.floor((fc - bw) / df)))
    hi = int(min(su.size - 2, math.ceil((fc + bw) / df)))
    if hi < lo:
        return 0.0
    k = lo + int(np.argmax(su[lo:hi + 1]))
    a, b, c = float(su[k - 1]), float(su[k]), float(su[k + 1])
    if a > 0.0 and b > 0.0 and c > 0.0:
        la, lb, lc = math.log(a), math.log(b), math.log(c)
        d = la - 2.0 * lb + lc
        if d < 0.0:
            # vertex of the parabola through the three log magnitudes, kept within half a
            # bin (it lies there whenever b is a local maximum; at a band edge it may not)
            p = min(0.5, max(-0.5, 0.5 * (la - lc) / d))
            return math.exp(lb + 0.5 * p * (lc - la) + 0.5 * p * p * d)
    return b


def phonation_features(win: np.ndarray, x02_rest: float, distance: float = 0.3, fs: float = FS) -> dict:
    """Phonation features of an output window (rows = samples, columns ``layout.OUT_*``).

    Returns a dict name -> float in the units of :data:`PHONATION_FEATURES`, before clipping.
    Equal to ``phonation_features_batch(win[None], ...)[0]`` (it is computed that way).
    """
    return phonation_features_batch(win[None], x02_rest, distance, fs)[0]


#: the output columns the phonation features read (a batched env slides only these)
WINDOW_COLUMNS = (L.OUT_AG, L.OUT_U, L.OUT_PO, L.OUT_ULIPS, L.OUT_PCOL, L.OUT_APGO, L.OUT_STRAIN, L.OUT_X02)


def _column(wins: np.ndarray, j: int) -> np.ndarray:
    return np.ascontiguousarray(wins[:, :, j])


def phonation_features_batch(wins: np.ndarray, x02_rest: float, distance: float = 0.3, fs: float = FS) -> list:
    """:func:`phonation_features` of every window of ``wins`` (B, W, N_OUT) at once.

    Row-wise reductions and FFTs give each row exactly the values of a batch of one, so a
    batched environment observes what separate environments observe.
    """
    ag = _column(wins, L.OUT_AG)
    ug = _column(wins, L.OUT_U)
    po = _column(wins, L.OUT_PO)
    b, n = ag.shape
    f0, voicing = f0_refined_batch(ag, fs, fmin=50.0, fmax=1000.0, threshold=VOICING_THRESHOLD)
    # high correlation but no periodicity peak: a slow drift, not voice
    voicing[(f0 == 0.0) & (voicing >= VOICING_THRESHOLD)] = 0.0
    ag_max = np.max(ag, axis=1)
    ag_min = np.min(ag, axis=1)
    lo, hi = AG_PP_GATE
    gate = np.minimum(1.0, np.maximum(0.0, ((ag_max - ag_min) * 1e6 - lo) / (hi - lo)))
    gated = gate < 1.0                     # noise-driven jitter of a non-oscillating glottis is not voice
    voicing[gated] *= gate[gated]
    f0[gated & (voicing < VOICING_THRESHOLD)] = 0.0
    dudt = np.diff(_column(wins, L.OUT_ULIPS), axis=1) * fs
    p_far = RHO / (4.0 * math.pi * distance) * dudt
    rms = np.sqrt(np.mean(p_far * p_far, axis=1))
    # spectra of the flow and the radiated pressure (H1-H2, L/H), all rows in one FFT call
    w = _hann(n)
    nfft = _nfft(n)
    spec = np.fft.rfft(np.concatenate(((ug - np.mean(ug, axis=1, keepdims=True)) * w,
                                       (po - np.mean(po, axis=1, keepdims=True)) * w)), nfft, axis=1)
    su = np.abs(spec[:b])
    spo = spec[b:]
    sp = spo.real ** 2 + spo.imag ** 2
    df = fs / nfft
    k4 = int(round(4000.0 / df))
    lo_e = np.sum(sp[:, 1:k4], axis=1)
    hi_e = np.sum(sp[:, k4:], axis=1)
    ug_min = np.min(ug, axis=1)
    ug_max = np.max(ug, axis=1)
    mfdr = np.max(-np.diff(ug, axis=1), axis=1) * fs * 1e3
    ag_mean = np.mean(ag, axis=1)
    p_col = np.max(_column(wins, L.OUT_PCOL), axis=1)
    out = []
    for i in range(b):
        h1h2 = 0.0
        if f0[i] > 0.0:
            bw = max(0.3 * f0[i], 2 * df)
            h1, h2 = _peak(su[i], f0[i], bw, df), _peak(su[i], 2 * f0[i], bw, df)
            if h1 > 0 and h2 > 0:
                h1h2 = 20.0 * math.log10(h1 / h2)
        lh = 10.0 * math.log10(lo_e[i] / hi_e[i]) if lo_e[i] > 0 and hi_e[i] > 0 else 0.0
        out.append({
            "ag_max": float(ag_max[i]) * 1e6,
            "ag_min": float(ag_min[i]) * 1e6,
            "ag_mean": float(ag_mean[i]) * 1e6,
            "a_pgo": float(wins[i, -1, L.OUT_APGO]) * 1e6,
            "dc_flow": float(ug_min[i]) * 1e6,
            "ac_flow": float(ug_max[i] - ug_min[i]) * 1e6,
            "mfdr": max(0.0, float(mfdr[i])),
            "f0": float(f0[i]),
            "voicing": float(voicing[i]),
            "spl": 20.0 * math.log10(rms[i] / P_REF) if rms[i] > 0 else 0.0,
            "h1h2": h1h2,
            "lh_ratio": lh,
            "strain": float(wins[i, -1, L.OUT_STRAIN]) * 100.0,
            "vp_distance": 100.0 * float(wins[i, -1, L.OUT_X02]) / x02_rest,
            "contact_pressure": max(0.0, float(p_col[i])) * 1e-3,
        })
    return out


def posture_features(state: np.ndarray, x02_rest: float) -> dict:
    """Posture-only features of a simulator state."""
    return {
        "strain": 100.0 * float(state[L.STRAIN]),
        "vp_distance": 100.0 * float(state[L.X02]) / x02_rest,
        "a_pgo": 1e6 * float(state[L.A_PGO]),
        "x02": 1e3 * float(state[L.X02]),
        "y02": 1e3 * float(state[L.Y02]),
    }


class Packer:
    """Packs feature dicts into float32 observation vectors of a fixed feature list."""

    def __init__(self, features):
        self.names = tuple(f.name for f in features)
        self.low = np.array([f.low for f in features], dtype=np.float64)
        self.high = np.array([f.high for f in features], dtype=np.float64)

    def __call__(self, *dicts) -> np.ndarray:
        """Values looked up in ``dicts`` in turn (missing -> 0), NaN -> 0, clipped to the bounds."""
        def get(k):
            for d in dicts:
                if k in d:
                    return d[k]
            return 0.0
        v = np.array([get(k) for k in self.names], dtype=np.float64)
        v[~np.isfinite(v)] = 0.0
        return np.minimum(np.maximum(v, self.low), self.high).astype(np.float32)

