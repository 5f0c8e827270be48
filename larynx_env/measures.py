"""Voice measures of the muscle-controlled body-cover model (MODEL.md §10).

This module implements the analysis functions of MODEL.md §10 ("Measures", labels
M0-M13) as realised in the reference implementation, including its index quirks
(MODEL.md §12, D24 and D25), plus a few documented additions:

* :func:`f0_autocov` -- (M1) f0 by normalised-autocovariance peak picking, with the
  reference's two-sample lag offset and the 80 dB spectral sanity check. This is the
  primary f0 and defines *periodicity*.
* :func:`f0_pitch_autocorr` -- (M2) the Espinoza-Mehta autocorrelation estimator used
  inside the flow measures.
* :func:`f0_refined` -- not in the reference: an unbiased f0 estimator with
  sub-sample resolution for short (e.g. 40 ms) observation windows.
* :func:`flow_measures` -- (M3)-(M9): f0 of the flow, OQ, ClQ, SQ, AC flow, MFDR,
  H1-H2, HRF and NAQ, cycle by cycle.
* :func:`dc_flow` -- (M10) the minimum-flow definition of DC flow.
* :func:`spl` -- (M11) SPL "at the lips" of the radiated pressure.
* :func:`spl_far` -- not in the reference (D20): free-field level at a distance of
  a monopole driven by the lip volume velocity.
* :func:`lh_ratio` -- (M12) low/high (4 kHz) spectral energy ratio (D21).
* :func:`measures` -- the user-facing aggregate over an analysis segment (M0).

Units: everything is SI at the interface (s, Hz, m^2, m^3/s, Pa) except where the
spec reports in other units: flow measures work internally on flow in mL/s
(``1e6`` x m^3/s), so AC and DC flow are returned in mL/s and MFDR in L/s^2
(mL/s^2 / 1000). Levels are in dB (re 20 uPa for SPL).

Index conventions: comments that mention 1-based indices refer to the reference
(MATLAB) formulation in MODEL.md; the code uses 0-based numpy indices and converts
explicitly where the absolute index value matters (line intercepts and rounding).
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numba import njit
from scipy import fft as _sfft


class _LazyModule:
    """Import a module on first attribute access (scipy.signal costs ~0.5 s to import)."""

    def __init__(self, name: str):
        self._name = name
        self._module = None

    def __getattr__(self, attr):
        if self._module is None:
            import importlib
            self._module = importlib.import_module(self._name)
        return getattr(self._module, attr)


_sig = _LazyModule("scipy.signal")

__all__ = [
    "f0_autocov",
    "f0_pitch_autocorr",
    "f0_refined",
    "flow_measures",
    "dc_flow",
    "spl",
    "spl_far",
    "lh_ratio",
    "measures",
    "FLOW_KEYS",
    "MEASURE_KEYS",
]

#: default sampling rate (U1), Hz
FS_DEFAULT = 44100.0
#: air density (U5), kg/m^3
RHO_AIR = 1.146
#: reference sound pressure, Pa
P_REF = 2e-5
#: length of the SPL / DC-flow analysis windows (M10, M11), s
WINDOW_S = 0.05
#: default analysis segment (M0), s
SEGMENT_S = 0.2
#: split frequency of the L/H ratio (M12), Hz
LH_SPLIT_HZ = 4000.0

#: keys of the dictionary returned by :func:`flow_measures`
FLOW_KEYS = (
    "f0_flow", "oq", "clq", "sq", "ac_flow", "mfdr", "h1h2", "hrf", "naq",
    "n_cycles_valid",
)
#: keys of the dictionary returned by :func:`measures`
MEASURE_KEYS = (
    "f0", "periodic", "f0_flow", "oq", "clq", "sq", "ac_flow", "dc_flow", "mfdr",
    "h1h2", "hrf", "naq", "spl", "spl_far", "lh_ratio", "n_cycles_valid",
)


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------
def _check_fs(fs: Any, name: str = "fs") -> float:
    """Validate a sampling rate and return it as float (Hz)."""
    try:
        fs_f = float(fs)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive finite number (Hz), got {fs!r}") from None
    if not math.isfinite(fs_f) or fs_f <= 0.0:
        raise ValueError(f"{name} must be a positive finite number (Hz), got {fs!r}")
    return fs_f


def _check_signal(x: Any, name: str, min_len: int = 1) -> np.ndarray:
    """Validate a 1-D finite real signal and return it as a float64 array."""
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a 1-D array of real numbers") from None
    if arr.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got an array with shape {arr.shape}")
    if arr.size < min_len:
        raise ValueError(f"{name} must have at least {min_len} samples, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must contain only finite values (no NaN/inf)")
    return arr


def _matlab_round(v: np.ndarray | float) -> np.ndarray | float:
    """Round half away from zero (MATLAB ``round``)."""
    return np.sign(v) * np.floor(np.abs(v) + 0.5)


def _nanmean(v: np.ndarray) -> float:
    """Mean over the finite entries; NaN (silently) if there are none."""
    v = np.asarray(v, dtype=np.float64)
    ok = np.isfinite(v)
    if not np.any(ok):
        return math.nan
    return float(np.mean(v[ok]))


def _autocorr_fft(y: np.ndarray) -> np.ndarray:
    """Raw (unnormalised) autocorrelation ``sum_n y[n] y[n+l]`` for lags 0..N-1."""
    n = y.size
    nfft = _sfft.next_fast_len(2 * n - 1, real=True)
    spec = _sfft.rfft(y, nfft)
    return _sfft.irfft(spec.real**2 + spec.imag**2, nfft)[:n]


def _window_len(fs: float) -> int:
    """Samples per 50 ms window (2205 at 44.1 kHz)."""
    return max(1, int(round(WINDOW_S * fs)))


def _windows(x: np.ndarray, fs: float, name: str) -> np.ndarray:
    """Consecutive non-overlapping 50-ms windows (trailing partial window dropped).

    Returns a 2-D view of shape ``(n_windows, window_len)``.
    """
    nw = _window_len(fs)
    k = x.size // nw
    if k < 1:
        raise ValueError(
            f"{name} must be at least one 50 ms window long ({nw} samples at "
            f"fs={fs:g} Hz), got {x.size} samples"
        )
    return x[: k * nw].reshape(k, nw)


# ---------------------------------------------------------------------------
# (M1) f0 by normalised-autocovariance peak picking
# ---------------------------------------------------------------------------
def f0_autocov(x, fs: float = FS_DEFAULT, *, corrected: bool = False) -> float:
    """Fundamental frequency by autocovariance peak picking (MODEL.md M1).

    Reproduces the reference function ``measure.f0``: unbiased autocovariance,
    min-max normalisation over the lags ``ceil(fs/1000)-1 .. floor(fs/20)-1``
    (44..2204 at 44.1 kHz, i.e. 20-1000 Hz), first strict local maximum
    (MATLAB ``findpeaks``) with normalised value >= 0.7, and the reference's
    two-sample lag offset ``f0 = fs/(lag + 2)`` (biases f0 low by ~0.5 % at
    120 Hz). A spectral sanity check rejects the estimate (NaN) when the Welch PSD
    at f0 lies more than 80 dB below the PSD maximum.

    Parameters
    ----------
    x : array_like, shape (L,)
        Analysis segment, any unit (the paper uses the glottal area A_g in m^2).
    fs : float, optional
        Sampling rate in Hz (default 44100).
    corrected : bool, optional
        If True return ``fs/lag`` instead of the reference ``fs/(lag + 2)``.
        Default False (reference fidelity, D24).

    Returns
    -------
    float
        f0 in Hz, or NaN when the segment is aperiodic (no qualifying peak,
        constant signal, spectral check failed, or segment too short).

    Raises
    ------
    ValueError
        If ``x`` is not a finite 1-D array or ``fs`` is not positive.
    """
    fs = _check_fs(fs)
    x = _check_signal(x, "x")
    L = x.size
    l_inf = int(math.ceil(fs / 1000.0))
    l_sup = int(math.floor(fs / 20.0))
    if np.ptp(x) == 0.0:
        return math.nan
    # (2) unbiased autocovariance, lags 0..L-1
    xc = x - np.mean(x)
    R = _autocorr_fft(xc) / (L - np.arange(L))
    # (3) lags l_inf-1 .. l_sup-1 (truncated if the segment is shorter)
    lo = l_inf - 1
    hi = min(l_sup - 1, L - 1)
    if hi - lo + 1 < 3:
        return math.nan
    u = R[lo: hi + 1]
    umin, umax = float(np.min(u)), float(np.max(u))
    if not umax > umin:
        return math.nan
    u = (u - umin) / (umax - umin)
    # (4) strict local maxima; for flat peaks MATLAB findpeaks reports the
    # lowest index of the plateau -> scipy's ``left_edges``.
    _, props = _sig.find_peaks(u, plateau_size=1)
    peaks = props["left_edges"]
    if peaks.size == 0:
        return math.nan
    good = peaks[u[peaks] >= 0.7]
    if good.size == 0:
        return math.nan
    j = int(good[0])                 # 0-based position in u; p = j + 1
    lag = j + lo                     # lag in samples
    f0 = fs / lag if corrected else fs / (j + 1 + l_inf)   # = fs/(lag + 2)
    # (6) spectral sanity check: Welch PSD (no mean removal), symmetric Hamming
    nw = int(2 ** math.ceil(math.log2(L / 4.0)))
    nw = max(1, min(nw, L))
    f, P = _sig.welch(x, fs=fs, window=_sig.windows.hamming(nw, sym=True),
                      nperseg=nw, noverlap=nw // 2, nfft=nw, detrend=False,
                      return_onesided=True, scaling="density")
    idx = np.flatnonzero(f >= f0)
    if idx.size == 0:
        return math.nan
    H = P[idx[0]]
    pmax = np.max(P)
    if not H > 0.0 or 10.0 * math.log10(pmax / H) > 80.0:
        return math.nan
    return float(f0)


# ---------------------------------------------------------------------------
# (M2) f0 by the Espinoza-Mehta autocorrelation method
# ---------------------------------------------------------------------------
def f0_pitch_autocorr(x, fs: float = FS_DEFAULT) -> float:
    """Fundamental frequency by the autocorrelation method ``pitchAutoCorr`` (M2).

    The segment is upsampled by 4 (``scipy.signal.resample_poly(x, 4, 1)``, a
    Kaiser-windowed polyphase interpolator like MATLAB ``resample``), mean-removed
    and Tukey-windowed (taper 0.1); its autocorrelation normalised to 1 at lag 0 is
    compared with the threshold line ``0.8 - lag/(N-1)`` over 50-500 Hz, and the
    highest qualifying value gives ``f0 = 4 fs/(lag + 1)`` (the reference's one-
    sample offset at 4 fs).

    Parameters
    ----------
    x : array_like, shape (L,)
        Analysis segment (any unit; the flow measures pass ``u * hann(L)``).
    fs : float, optional
        Sampling rate in Hz (default 44100).

    Returns
    -------
    float
        f0 in Hz, or NaN if no lag exceeds the threshold line or the segment is
        constant. Note: for a slowly varying, non-oscillating segment this
        estimator returns ~500 Hz instead of NaN (MODEL.md M2 caveat); use
        :func:`f0_autocov` to decide periodicity.

    Raises
    ------
    ValueError
        If ``x`` is not a finite 1-D array or ``fs`` is not positive.
    """
    fs = _check_fs(fs)
    x = _check_signal(x, "x")
    if x.size < 2 or np.ptp(x) == 0.0:
        return math.nan
    fs4 = 4.0 * fs
    y = _sig.resample_poly(x, 4, 1)
    N = y.size
    y = y - np.mean(y)
    y = y * _sig.windows.tukey(N, 0.1, sym=True)
    r = _autocorr_fft(y)
    if not r[0] > 0.0:
        return math.nan
    r = r / r[0]
    n_min = int(math.floor(fs4 / 500.0))        # 1-based index bounds
    n_max = min(N, int(math.floor(fs4 / 50.0)))
    if n_max < n_min:
        return math.nan
    lags = np.arange(n_min - 1, n_max)          # lag = i - 1
    theta = 0.8 - lags / (N - 1)
    rc = r[lags]
    cand = rc > theta
    if not np.any(cand):
        return math.nan
    rstar = np.max(rc[cand])
    istar = int(np.flatnonzero(r == rstar)[0]) + 1   # first 1-based index
    return float(fs4 / istar)


# ---------------------------------------------------------------------------
# refined (unbiased, sub-sample) f0 for RL observations
# ---------------------------------------------------------------------------
def f0_refined(x, fs: float = FS_DEFAULT, fmin: float = 50.0, fmax: float = 1000.0,
               threshold: float = 0.5) -> tuple[float, float]:
    """Unbiased f0 with sub-sample resolution for short windows (not in REF).

    Intended for observations of reinforcement-learning environments (e.g. a
    40 ms window every 10 ms). Unlike (M1)/(M2) it has no lag offset. The
    signal is mean-removed and its *normalised cross-correlation function*

    .. math:: r[\\ell] = \\frac{\\sum_{n=0}^{L-1-\\ell} x[n]x[n+\\ell]}
              {\\sqrt{\\sum_{n=0}^{L-1-\\ell} x[n]^2\\;\\sum_{n=\\ell}^{L-1} x[n]^2}}

    is computed with FFTs and cumulative sums (each lag normalised by the energy of
    the two overlapping parts, so a periodic signal gives r = 1 at its period with
    no taper bias; ``|r| <= 1``). Among the local maxima of ``r`` at lags
    corresponding to ``fmin..fmax``, the highest value ``r_max`` is found and the
    *smallest-lag* peak with ``r >= 0.9 r_max`` is taken (robust against
    sub-harmonic/octave-down errors). Its lag is refined by parabolic
    interpolation through the three samples around the peak. A tone above
    ``fmax`` is reported at a sub-multiple of its f0 (its first period inside the
    search range); keep ``fmax`` above the highest expected f0.

    Parameters
    ----------
    x : array_like, shape (L,)
        Analysis window (any unit).
    fs : float, optional
        Sampling rate in Hz (default 44100).
    fmin, fmax : float, optional
        Search range in Hz (default 50-1000 Hz); ``0 < fmin < fmax``.
    threshold : float, optional
        Minimum voicing strength for a voiced decision (default 0.5).

    Returns
    -------
    f0 : float
        Fundamental frequency in Hz, or 0.0 if unvoiced (strength below
        ``threshold``, no peak, constant or too short signal).
    strength : float
        Voicing strength in [0, 1]: the (interpolated) normalised correlation at
        the chosen peak (0.0 for constant or too short signals).

    Raises
    ------
    ValueError
        On non-finite/non-1-D ``x``, non-positive ``fs``, or invalid ``fmin``,
        ``fmax``.
    """
    fs = _check_fs(fs)
    x = _check_signal(x, "x")
    fmin = _check_fs(fmin, "fmin")
    fmax = _check_fs(fmax, "fmax")
    if not fmin < fmax:
        raise ValueError(f"fmin must be smaller than fmax, got fmin={fmin}, fmax={fmax}")
    lag_lo, lag_hi, nfft = f0_lag_range(x.size, fs, fmin, fmax)
    f0, strength = f0_refined_row(np.ascontiguousarray(x, dtype=np.float64), fs, lag_lo, lag_hi, nfft,
                                  float(threshold))
    return float(f0), float(strength)


def fft_length(n: int) -> int:
    """A fast FFT length >= ``n``: the smallest 2^k m with m in (1, 3, 5, 9, 15, 45).

    Sizes with few factors of 3 and 5 and many of 2 are the fastest with pocketfft
    (the FFT of numpy, and of numba via rocket-fft); e.g. for the 1764-sample windows of
    the environments, 2880 takes 15 us for an rfft + irfft pair against 19 us for 2700 and
    23 us for 4096 (measured on this project's machine).
    """
    best = 1 << max(0, int(n) - 1).bit_length()
    for m in (3, 5, 9, 15, 45):
        k = 1
        while m * k < n:
            k *= 2
        best = min(best, m * k)
    return best


def f0_lag_range(n: int, fs: float, fmin: float, fmax: float) -> tuple[int, int, int]:
    """Lags searched by :func:`f0_refined` on ``n`` samples, and the FFT length it uses.

    Returns ``(lag_lo, lag_hi, nfft)``: lags ``lag_lo .. lag_hi`` (samples) are searched
    (``lag_hi - lag_lo < 2``: too short, unvoiced); ``nfft`` is a fast length (see
    :func:`fft_length`) >= ``n + lag_hi + 2``, with which the circular autocorrelation
    equals the linear one at every lag read (``lag_hi + 1`` included).
    """
    lag_lo = max(2, int(math.floor(fs / fmax)))
    lag_hi = min(int(math.ceil(fs / fmin)), n // 2)
    return lag_lo, lag_hi, fft_length(n + lag_hi + 2)


@njit(cache=True, nogil=True, error_model="numpy")
def f0_refined_row(x, fs, lag_lo, lag_hi, nfft, threshold):
    """:func:`f0_refined` of one finite signal ``x`` (compiled; lags from :func:`f0_lag_range`).

    Returns ``(f0, strength)``.
    """
    n = x.shape[0]
    if lag_hi - lag_lo < 2:
        return 0.0, 0.0
    m = 0.0
    scale = 0.0
    for i in range(n):
        m += x[i]
        scale = max(scale, abs(x[i]))
    m /= n
    xc = np.empty(n)
    cs = np.empty(n + 1)                       # cs[k] = energy of xc[0 .. k-1]
    cs[0] = 0.0
    for i in range(n):
        xc[i] = x[i] - m
        cs[i + 1] = cs[i] + xc[i] * xc[i]
    etot = cs[n]
    if etot <= 0.0 or etot <= (1e-12 * scale) ** 2 * n:
        return 0.0, 0.0                        # constant signal
    spec = np.fft.rfft(xc, nfft)
    pw = np.empty(spec.shape[0])
    for k in range(spec.shape[0]):
        pw[k] = spec[k].real * spec[k].real + spec[k].imag * spec[k].imag
    ac = np.fft.irfft(pw, nfft)               # linear autocorrelation at lags < nfft - n
    nl = lag_hi - lag_lo + 3                   # lags lag_lo - 1 .. lag_hi + 1
    r = np.empty(nl)
    for j in range(nl):
        lag = lag_lo - 1 + j
        den = math.sqrt(max(cs[n - lag], 0.0) * max(etot - cs[lag], 0.0))
        r[j] = ac[lag] / den if den > 1e-300 else 0.0
    # local maxima strictly inside (three samples around each)
    rmax = -np.inf
    mid_max = -np.inf
    for j in range(1, nl - 1):
        mid_max = max(mid_max, r[j])
        if r[j] >= r[j - 1] and r[j] > r[j + 1]:
            rmax = max(rmax, r[j])
    if rmax == -np.inf:                        # no peak: strength is the largest correlation
        return 0.0, min(1.0, max(0.0, mid_max))
    if not rmax > 0.0:                         # no positive peak: unvoiced
        return 0.0, 0.0
    sel = 1
    for j in range(1, nl - 1):                 # smallest-lag peak within 90 % of the highest
        if r[j] >= r[j - 1] and r[j] > r[j + 1] and r[j] >= 0.9 * rmax:
            sel = j
            break
    ym, y0, yp = r[sel - 1], r[sel], r[sel + 1]
    den2 = ym - 2.0 * y0 + yp
    delta = 0.5 * (ym - yp) / den2 if den2 < 0.0 else 0.0
    delta = min(0.5, max(-0.5, delta))
    st = min(1.0, max(0.0, y0 - 0.25 * (ym - yp) * delta))
    if st >= threshold:
        return fs / (lag_lo - 1 + sel + delta), st
    return 0.0, st


# ---------------------------------------------------------------------------
# (M3)-(M9) flow measures
# ---------------------------------------------------------------------------
def _nan_flow() -> dict:
    """Flow-measure dictionary for an aperiodic segment (all NaN, 0 cycles)."""
    out = {k: math.nan for k in FLOW_KEYS}
    out["n_cycles_valid"] = 0
    return out


def flow_measures(u, fs: float = FS_DEFAULT, ag=None) -> dict:
    """Cycle-by-cycle glottal-flow measures (MODEL.md M3-M9).

    Reproduces the reference ``get_flow_measures_Journal_Z_Scores`` on the flow in
    mL/s, with its quirks (D25): the peak index ``n_max`` is one sample *after*
    the window maximum, MATLAB rounding (half away from zero) of the extrapolated
    opening/closing instants, the first two and last two cycles excluded from
    SQ/OQ/ClQ, OQ capped at 100 %, H1-H2 = -H2 (H1 assumed 0 dB). Means over
    cycles ignore NaN cycles (M7). ClQ (M9, D23; not in REF) is the closing phase
    from ``n_max`` to the extrapolated closure over the period, aggregated like OQ
    (trimmed, NaN-ignoring mean, capped at 100 %).

    Parameters
    ----------
    u : array_like, shape (L,)
        Total glottal flow in m^3/s (converted to mL/s internally).
    fs : float, optional
        Sampling rate in Hz (default 44100).
    ag : array_like, optional
        Glottal area (m^2) over the same segment. If given, the measures are also
        gated on :func:`f0_autocov` of ``ag`` being periodic (recommended gate,
        D24); otherwise only the reference gate (M5: f0 of the flow >= 80 Hz).

    Returns
    -------
    dict
        ``f0_flow`` (Hz, M5), ``oq``, ``clq``, ``sq`` (%), ``ac_flow`` (mL/s),
        ``mfdr`` (L/s^2), ``h1h2`` (dB, = -H2), ``hrf`` (dB), ``naq`` (-),
        ``n_cycles_valid`` (int: cycles of the trimmed set with a finite OQ).
        Every value is NaN (and ``n_cycles_valid`` 0) when the flow is aperiodic,
        f0 < 80 Hz, ``ag`` is aperiodic, or no complete cycle fits.

    Raises
    ------
    ValueError
        If ``u`` / ``ag`` are not finite 1-D arrays or ``fs`` is not positive.
    """
    fs = _check_fs(fs)
    u = _check_signal(u, "u") * 1e6                    # mL/s
    if ag is not None:
        ag = _check_signal(ag, "ag")
    L = u.size
    if L < 4:
        return _nan_flow()
    # (M5) f0 of the Hann-windowed flow (M2)
    f0 = f0_pitch_autocorr(u * _sig.windows.hann(L, sym=True), fs)
    if not math.isfinite(f0) or f0 < 80.0:
        return _nan_flow()
    if ag is not None and not math.isfinite(f0_autocov(ag, fs)):
        return _nan_flow()
    n0 = int(_matlab_round(fs / f0))
    # (M3) derivative, last sample 0
    du = np.zeros(L)
    du[:-1] = fs * np.diff(u)
    # (M6) cycle loop; k is 1-based as in the reference
    ac_c, mfdr_c, sq_c, oq_c, clq_c = [], [], [], [], []
    k = 1
    while k <= L - 1 - n0:
        w = u[k - 1: k + n0]                           # u[k..k+n0], n0+1 samples
        ac = float(np.max(w) - np.min(w))
        ac_c.append(ac)
        mfdr_c.append(float(-np.min(du[k - 1: k + n0])))
        jstar = int(np.argmax(w)) + 1                  # 1-based position of max
        nmax = k + jstar                               # one after the max (D25)
        umax = u[nmax - 1]
        thr = umax - 0.5 * ac
        # n_out: advance while u > thr and n_out < L
        seg = u[nmax - 1: L - 1]                       # 1-based nmax .. L-1
        hit = np.flatnonzero(seg <= thr)
        nout = nmax + int(hit[0]) if hit.size else L
        # n_in: go back while u > thr and n_in > 1
        seg = u[1: nmax][::-1]                         # 1-based nmax .. 2
        hit = np.flatnonzero(seg <= thr)
        nin = nmax - int(hit[0]) if hit.size else 1
        sq = oq = clq = math.nan
        if nin != nmax and nout != nmax:
            uin, uout = u[nin - 1], u[nout - 1]
            mL = (umax - uin) / (nmax - nin)
            mR = (uout - umax) / (nout - nmax)
            if mL != 0.0 and mR != 0.0:
                qL = umax - mL * nmax
                qR = umax - mR * nmax
                lam = umax - 0.95 * ac
                nin_s = float(_matlab_round((lam - qL) / mL))
                nout_s = float(_matlab_round((lam - qR) / mR))
                if nout_s != nmax:
                    sq = 100.0 * (nmax - nin_s) / (nout_s - nmax)
                oq = 100.0 * (nout_s - nin_s) / n0
                clq = 100.0 * (nout_s - nmax) / n0
        sq_c.append(sq)
        oq_c.append(oq)
        clq_c.append(clq)
        k += n0
    if not ac_c:
        return _nan_flow()
    # (M7) aggregation
    ac_flow = float(np.mean(ac_c))
    mfdr = float(np.mean(mfdr_c))                      # mL/s^2
    trim = slice(2, len(oq_c) - 2)
    oq_t = np.asarray(oq_c[trim], dtype=float)
    oq = _nanmean(oq_t)
    oq = min(oq, 100.0) if math.isfinite(oq) else math.nan
    clq = _nanmean(np.asarray(clq_c[trim], dtype=float))
    clq = min(clq, 100.0) if math.isfinite(clq) else math.nan
    sq = _nanmean(np.asarray(sq_c[trim], dtype=float))
    n_valid = int(np.count_nonzero(np.isfinite(oq_t)))
    # (M4) spectrum for harmonics
    nw = L // 2
    nfft = max(L, 1024)
    _, P = _sig.welch(u - np.mean(u), fs=fs, window=_sig.windows.hann(nw, sym=True),
                      nperseg=nw, noverlap=0, nfft=nfft, detrend=False,
                      return_onesided=True, scaling="spectrum")
    pmax = float(np.max(P))
    if pmax > 0.0:
        with np.errstate(divide="ignore"):
            SdB = 10.0 * np.log10(P / pmax)
    else:                                              # constant flow: no spectrum
        SdB = np.full(P.shape, np.nan)
    fgrid = np.linspace(0.0, fs / 2.0, P.size)         # reference grid (M4)
    # (M8) harmonics
    bw = 0.3 * f0
    H = []
    h = 1
    while h * f0 <= fs / 2.0:
        band = (fgrid > h * f0 - bw) & (fgrid < h * f0 + bw)
        H.append(float(np.max(SdB[band])) if np.any(band) and pmax > 0.0 else math.nan)
        h += 1
    h1h2 = -H[1] if len(H) >= 2 else math.nan
    Hh = np.asarray(H[1:], dtype=float)
    Hh = Hh[np.isfinite(Hh)]
    hrf = float(10.0 * np.log10(np.sum(10.0 ** (Hh / 10.0)))) if Hh.size else math.nan
    naq = ac_flow * f0 / mfdr if mfdr != 0.0 else math.nan
    return {
        "f0_flow": float(f0),
        "oq": float(oq),
        "clq": float(clq),
        "sq": float(sq),
        "ac_flow": ac_flow,
        "mfdr": mfdr / 1000.0,                         # L/s^2
        "h1h2": float(h1h2),
        "hrf": hrf,
        "naq": float(naq),
        "n_cycles_valid": n_valid,
    }


# ---------------------------------------------------------------------------
# (M10) DC flow, (M11) SPL, far-field SPL, (M12) L/H ratio
# ---------------------------------------------------------------------------
def dc_flow(u, fs: float = FS_DEFAULT) -> float:
    """DC flow as the mean of 50-ms window minima (MODEL.md M10, ``measure.min``).

    Parameters
    ----------
    u : array_like, shape (L,)
        Glottal flow in m^3/s; at least one 50 ms window long.
    fs : float, optional
        Sampling rate in Hz (default 44100).

    Returns
    -------
    float
        DC flow in mL/s: mean over consecutive non-overlapping 50 ms windows
        (``round(0.05 fs)`` samples, trailing partial window dropped) of the window
        minimum. May be negative (flow reversal, D35).

    Raises
    ------
    ValueError
        On invalid ``u``/``fs`` or ``u`` shorter than one window.
    """
    fs = _check_fs(fs)
    u = _check_signal(u, "u")
    w = _windows(u, fs, "u")
    return float(np.mean(np.min(w, axis=1)) * 1e6)


def spl(po, fs: float = FS_DEFAULT) -> float:
    """Sound pressure level of the radiated pressure "at the lips" (M11).

    Mean over consecutive 50 ms windows of ``20 log10(rms_w(po) / 20 uPa)``
    (reference ``measures_getSPL``). No distance or calibration is applied; with
    the model's lip-radiation output this is ~30 dB above the paper's Table 3
    (D20). See :func:`spl_far` for a free-field level at a distance.

    Parameters
    ----------
    po : array_like, shape (L,)
        Pressure in Pa; at least one 50 ms window long.
    fs : float, optional
        Sampling rate in Hz (default 44100).

    Returns
    -------
    float
        SPL in dB re 20 uPa (``-inf`` for an all-zero window).

    Raises
    ------
    ValueError
        On invalid ``po``/``fs`` or ``po`` shorter than one window.
    """
    fs = _check_fs(fs)
    po = _check_signal(po, "po")
    w = _windows(po, fs, "po")
    rms = np.sqrt(np.mean(w * w, axis=1))
    with np.errstate(divide="ignore"):
        lev = 20.0 * np.log10(rms / P_REF)
    return float(np.mean(lev))


def spl_far(u_lips, fs: float = FS_DEFAULT, distance: float = 0.3) -> float:
    """Free-field SPL at ``distance`` of a monopole driven by the lip flow.

    The lips are modelled as a simple (monopole) source of volume velocity
    ``U(t)`` radiating into free space, whose pressure at distance ``r`` is

    .. math:: p(t) = \\frac{\\rho}{4\\pi r}\\,\\frac{dU}{dt}(t - r/c),

    with rho = 1.146 kg/m^3 (U5); the propagation delay is irrelevant for a level.
    dU/dt is computed by central differences (``numpy.gradient``, one-sided at the
    ends) times ``fs``; the level is then the 50-ms-window SPL of :func:`spl`.

    This is the far-field level that tasks (e.g. RL targets) should aim at: it is
    comparable in magnitude with measured SPL at a microphone distance (the paper's
    Table 3), unlike (M11) "at the lips". It is *not* part of the reference
    implementation (MODEL.md §12, D20).

    Parameters
    ----------
    u_lips : array_like, shape (L,)
        Volume velocity at the lips in m^3/s; at least one 50 ms window long.
    fs : float, optional
        Sampling rate in Hz (default 44100).
    distance : float, optional
        Source-receiver distance in m (default 0.3).

    Returns
    -------
    float
        SPL in dB re 20 uPa at ``distance``.

    Raises
    ------
    ValueError
        On invalid ``u_lips``, ``fs`` or ``distance`` (must be positive).
    """
    fs = _check_fs(fs)
    distance = _check_fs(distance, "distance")
    u = _check_signal(u_lips, "u_lips", min_len=2)
    _windows(u, fs, "u_lips")                          # length check
    dudt = np.gradient(u) * fs
    p = RHO_AIR / (4.0 * math.pi * distance) * dudt
    return spl(p, fs)


def lh_ratio(po, fs: float = FS_DEFAULT) -> float:
    """Low/high spectral energy ratio of the radiated pressure (M12, D21).

    Ratio, in dB, of the energy below 4 kHz to the energy from 4 kHz up to fs/2,
    from a Welch power spectrum (periodic Hann window of 2048 samples, or the whole
    signal if shorter, 50 % overlap, per-segment mean removal), DC bin excluded.
    Not in the reference implementation (a documented choice).

    Parameters
    ----------
    po : array_like, shape (L,)
        Pressure in Pa (any unit works: the ratio is scale-free).
    fs : float, optional
        Sampling rate in Hz (default 44100); must exceed 8 kHz.

    Returns
    -------
    float
        L/H ratio in dB (``inf`` if there is no energy above 4 kHz, NaN for a
        constant signal).

    Raises
    ------
    ValueError
        On invalid ``po``/``fs`` (``fs <= 8000`` leaves no high band).
    """
    fs = _check_fs(fs)
    if fs <= 2.0 * LH_SPLIT_HZ:
        raise ValueError(f"fs must exceed {2 * LH_SPLIT_HZ:g} Hz for the L/H ratio, got {fs:g}")
    po = _check_signal(po, "po", min_len=8)
    nper = min(2048, po.size)
    f, P = _sig.welch(po, fs=fs, window="hann", nperseg=nper, noverlap=nper // 2,
                      detrend="constant", scaling="spectrum")
    low = float(np.sum(P[(f > 0.0) & (f < LH_SPLIT_HZ)]))
    high = float(np.sum(P[f >= LH_SPLIT_HZ]))
    if low <= 0.0 and high <= 0.0:
        return math.nan
    if high <= 0.0:
        return math.inf
    if low <= 0.0:
        return -math.inf
    return float(10.0 * math.log10(low / high))


# ---------------------------------------------------------------------------
# aggregate
# ---------------------------------------------------------------------------
def _get(result: Any, name: str, required: bool = True):
    if isinstance(result, Mapping):
        val = result.get(name, None)
    else:
        val = getattr(result, name, None)
    if val is None and required:
        raise ValueError(f"result must provide the per-sample array '{name}'")
    return val


def measures(result: Any, start: float | None = None, end: float | None = None) -> dict:
    """All voice measures of a simulation over an analysis segment (M0-M12).

    Parameters
    ----------
    result : object or mapping
        Anything with per-sample 1-D arrays (attributes or mapping keys) ``t`` (s),
        ``ag`` (glottal area, m^2), ``ug`` (total glottal flow, m^3/s), ``po``
        (radiated pressure, Pa), optionally ``u_lips`` (lip volume velocity,
        m^3/s), and ``fs`` (Hz; 44100 if missing). If ``t`` is missing it is
        taken as ``arange(L)/fs``.
    start, end : float, optional
        Segment bounds in s. Samples with ``start < t <= end`` are analysed (to
        the nearest sample). Default: the last 200 ms (M0; the reference uses
        samples 17641-26460 of a 600 ms run, i.e. ``t`` in (0.4, 0.6] s), or the
        whole signal if it is shorter than 200 ms. The segment must hold at
        least 50 ms.

    Returns
    -------
    dict
        ``f0`` (Hz, M1 on ``ag``; NaN when aperiodic), ``periodic`` (bool),
        ``f0_flow`` (Hz, M5), ``oq``, ``clq``, ``sq`` (%), ``ac_flow`` (mL/s),
        ``dc_flow`` (mL/s, M10), ``mfdr`` (L/s^2), ``h1h2`` (dB), ``hrf`` (dB),
        ``naq`` (-), ``spl`` (dB, M11 on ``po``, "at the lips"), ``spl_far`` (dB
        at 0.3 m from ``u_lips``, NaN if absent; see :func:`spl_far`),
        ``lh_ratio`` (dB, M12), ``n_cycles_valid`` (int). Flow measures are NaN
        when the segment is not periodic.

    Raises
    ------
    ValueError
        On missing/invalid arrays (non-finite, not 1-D, mismatched lengths),
        ``fs <= 0``, ``start``/``end`` outside the signal, ``start >= end``, or
        a segment shorter than 50 ms.
    """
    fs_attr = _get(result, "fs", required=False)
    fs = _check_fs(FS_DEFAULT if fs_attr is None else fs_attr)
    ag = _check_signal(_get(result, "ag"), "ag")
    n = ag.size
    ug = _check_signal(_get(result, "ug"), "ug")
    po = _check_signal(_get(result, "po"), "po")
    ul = _get(result, "u_lips", required=False)
    ul = None if ul is None else _check_signal(ul, "u_lips")
    t = _get(result, "t", required=False)
    t = np.arange(n) / fs if t is None else _check_signal(t, "t")
    for name, arr in (("t", t), ("ug", ug), ("po", po), ("u_lips", ul)):
        if arr is not None and arr.size != n:
            raise ValueError(f"{name} must have the same length as ag ({n}), got {arr.size}")
    if n > 1 and np.any(np.diff(t) <= 0.0):
        raise ValueError("t must be strictly increasing")
    dt = 1.0 / fs
    t_lo, t_hi = float(t[0]) - dt, float(t[-1])        # valid range of start/end
    tol = 0.5 * dt
    if end is None:
        end = t_hi
    if start is None:
        start = max(t_lo, float(end) - SEGMENT_S)
    start, end = float(start), float(end)
    for name, val in (("start", start), ("end", end)):
        if not math.isfinite(val) or val < t_lo - tol or val > t_hi + tol:
            raise ValueError(
                f"{name} must be within the signal, [{t_lo:.6g}, {t_hi:.6g}] s, got {val!r}"
            )
    if not start < end:
        raise ValueError(f"start must be smaller than end, got start={start}, end={end}")
    i0 = int(np.searchsorted(t, start + tol, side="left"))
    i1 = int(np.searchsorted(t, end + tol, side="left"))
    nmin = _window_len(fs)
    if i1 - i0 < nmin:
        raise ValueError(
            f"segment [start, end] = [{start:.6g}, {end:.6g}] s holds {i1 - i0} samples; "
            f"it must be at least 50 ms ({nmin} samples at fs={fs:g} Hz)"
        )
    sl = slice(i0, i1)
    ag_s, ug_s, po_s = ag[sl], ug[sl], po[sl]
    f0 = f0_autocov(ag_s, fs)
    periodic = math.isfinite(f0)
    if periodic:
        fm = flow_measures(ug_s, fs, ag=ag_s)
    else:
        fm = _nan_flow()
    out = {
        "f0": f0,
        "periodic": bool(periodic),
        "f0_flow": fm["f0_flow"],
        "oq": fm["oq"],
        "clq": fm["clq"],
        "sq": fm["sq"],
        "ac_flow": fm["ac_flow"],
        "dc_flow": dc_flow(ug_s, fs),
        "mfdr": fm["mfdr"],
        "h1h2": fm["h1h2"],
        "hrf": fm["hrf"],
        "naq": fm["naq"],
        "spl": spl(po_s, fs),
        "spl_far": spl_far(ul[sl], fs) if ul is not None else math.nan,
        "lh_ratio": lh_ratio(po_s, fs),
        "n_cycles_valid": fm["n_cycles_valid"],
    }
    return out
