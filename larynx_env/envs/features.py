"""Observation features computed from the last analysis window of simulator output.

Every feature has a name, a unit and finite bounds (the observation space); values are
clipped to their bounds and NaN is replaced by the documented "absent" value (0), so
observations are always finite.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import layout as L
from ..constants import FS, RHO
from ..measures import f0_refined

P_REF = 2.0e-5          # Pa
VOICING_THRESHOLD = 0.5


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
    Feature("voicing", "-", 0.0, 1.0, "voicing strength: normalised autocorrelation at the f0 peak"),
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


def _clip(v: float, f: Feature) -> float:
    if not math.isfinite(v):
        v = 0.0
    return min(max(v, f.low), f.high)


def spectrum_features(ug: np.ndarray, po: np.ndarray, f0: float, fs: float = FS):
    """H1-H2 (dB) of the flow and the 4 kHz L/H ratio (dB) of P_o over one window."""
    n = ug.size
    w = np.hanning(n)
    nfft = 1 << int(math.ceil(math.log2(4 * n)))
    h1h2 = 0.0
    if f0 > 0.0:
        su = np.abs(np.fft.rfft((ug - ug.mean()) * w, nfft))
        df = fs / nfft
        bw = max(0.3 * f0, 2 * df)

        def peak(fc):
            lo = int(max(1, math.floor((fc - bw) / df)))
            hi = int(min(su.size - 1, math.ceil((fc + bw) / df)))
            return float(np.max(su[lo:hi + 1])) if hi >= lo else 0.0
        h1, h2 = peak(f0), peak(2 * f0)
        if h1 > 0 and h2 > 0:
            h1h2 = 20.0 * math.log10(h1 / h2)
    sp = np.abs(np.fft.rfft((po - po.mean()) * w, nfft)) ** 2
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
    dudt = np.diff(win[:, L.OUT_ULIPS]) * fs
    p_far = RHO / (4.0 * math.pi * distance) * dudt
    rms = math.sqrt(float(np.mean(p_far * p_far)))
    spl = 20.0 * math.log10(rms / P_REF) if rms > 0 else 0.0
    h1h2, lh = spectrum_features(ug, po, f0, fs)
    return {
        "ag_max": float(ag.max()) * 1e6,
        "ag_min": float(ag.min()) * 1e6,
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


def pack(values: dict, features) -> np.ndarray:
    """float32 observation vector of ``features`` from ``values`` (clipped, NaN -> 0)."""
    return np.array([_clip(float(values.get(f.name, 0.0)), f) for f in features], dtype=np.float32)
