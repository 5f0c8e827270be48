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
from scipy import fft as _sfft

from .. import layout as L
from ..constants import FS, RHO
from ..measures import f0_refined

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
    return int(_sfft.next_fast_len(2 * n, real=True))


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
            p = 0.5 * (la - lc) / d
            return math.exp(lb - 0.25 * (la - lc) * p)
    return b


def spectrum_features(ug: np.ndarray, po: np.ndarray, f0: float, fs: float = FS):
    """H1-H2 (dB) of the flow and the 4 kHz L/H ratio (dB) of P_o over one window.

    Hann-windowed spectra zero-padded to about twice the window; H1 and H2 are the
    largest magnitudes within ±30 % of f0 and 2 f0, refined by parabolic interpolation
    of the log magnitude (within ~0.1 dB of a 4x-padded peak search).
    """
    n = ug.size
    w = _hann(n)
    nfft = _nfft(n)
    h1h2 = 0.0
    if f0 > 0.0:        # both spectra in one FFT call
        spec = _sfft.rfft(np.stack(((ug - ug.mean()) * w, (po - po.mean()) * w)), nfft, axis=1)
        su = np.abs(spec[0])
        spo = spec[1]
        df = fs / nfft
        bw = max(0.3 * f0, 2 * df)
        h1, h2 = _peak(su, f0, bw, df), _peak(su, 2 * f0, bw, df)
        if h1 > 0 and h2 > 0:
            h1h2 = 20.0 * math.log10(h1 / h2)
    else:
        spo = _sfft.rfft((po - po.mean()) * w, nfft)
    sp = spo.real ** 2 + spo.imag ** 2
    k4 = int(round(4000.0 / (fs / nfft)))
    lo_e = float(np.sum(sp[1:k4]))
    hi_e = float(np.sum(sp[k4:]))
    lh = 10.0 * math.log10(lo_e / hi_e) if lo_e > 0 and hi_e > 0 else 0.0
    return h1h2, lh


def phonation_features(win: np.ndarray, x02_rest: float, distance: float = 0.3, fs: float = FS) -> dict:
    """Phonation features of an output window (rows = samples, columns ``layout.OUT_*``).

    Returns a dict name -> float in the units of :data:`PHONATION_FEATURES`, before clipping.
    """
    ag = win[:, L.OUT_AG]
    ug = win[:, L.OUT_U]
    po = win[:, L.OUT_PO]
    f0, voicing = f0_refined(ag, fs, fmin=50.0, fmax=1000.0, threshold=VOICING_THRESHOLD)
    if f0 == 0.0 and voicing >= VOICING_THRESHOLD:
        voicing = 0.0          # high correlation but no periodicity peak: a slow drift, not voice
    ag_max, ag_min = float(ag.max()), float(ag.min())
    lo, hi = AG_PP_GATE
    gate = min(1.0, max(0.0, ((ag_max - ag_min) * 1e6 - lo) / (hi - lo)))
    if gate < 1.0:
        voicing *= gate        # noise-driven jitter of a non-oscillating glottis is not voice
        if voicing < VOICING_THRESHOLD:
            f0 = 0.0
    dudt = np.diff(win[:, L.OUT_ULIPS]) * fs
    p_far = RHO / (4.0 * math.pi * distance) * dudt
    rms = math.sqrt(float(np.mean(p_far * p_far)))
    spl = 20.0 * math.log10(rms / P_REF) if rms > 0 else 0.0
    h1h2, lh = spectrum_features(ug, po, f0, fs)
    return {
        "ag_max": ag_max * 1e6,
        "ag_min": ag_min * 1e6,
        "ag_mean": float(ag.mean()) * 1e6,
        "a_pgo": float(win[-1, L.OUT_APGO]) * 1e6,
        "dc_flow": float(ug.min()) * 1e6,
        "ac_flow": float(ug.max() - ug.min()) * 1e6,
        "mfdr": max(0.0, float(np.max(-np.diff(ug))) * fs * 1e3),
        "f0": f0,
        "voicing": voicing,
        "spl": spl,
        "h1h2": h1h2,
        "lh_ratio": lh,
        "strain": float(win[-1, L.OUT_STRAIN]) * 100.0,
        "vp_distance": 100.0 * float(win[-1, L.OUT_X02]) / x02_rest,
        "contact_pressure": max(0.0, float(np.max(win[:, L.OUT_PCOL]))) * 1e-3,
    }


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


def pack(values: dict, features) -> np.ndarray:
    """float32 observation vector of ``features`` from ``values`` (clipped, NaN -> 0)."""
    return Packer(features)(values)
