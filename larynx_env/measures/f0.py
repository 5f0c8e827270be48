"""Fundamental-frequency estimators (docs/model.md M1, M2) and the refined f0 of the observations.

* :func:`f0_autocov` -- (M1) autocovariance peak picking with the reference's two-sample
  lag offset and the 80 dB spectral sanity check; defines *periodicity*.
* :func:`f0_pitch_autocorr` -- (M2) the Espinoza-Mehta estimator used by the flow measures.
* :func:`f0_refined` -- not in the reference: unbiased, sub-sample f0 for short windows,
  with its compiled row kernel :func:`f0_refined_row` and lag helpers.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._common import FS_DEFAULT, _autocorr_fft, _check_fs, _check_signal, _sig

__all__ = ["f0_autocov", "f0_pitch_autocorr", "f0_refined", "fft_length", "f0_lag_range",
           "f0_refined_row", "f0_centred_row", "f0_searchable", "f0_from_autocorrelation"]


# ---------------------------------------------------------------------------
# (M1) f0 by normalised-autocovariance peak picking
# ---------------------------------------------------------------------------
def f0_autocov(x, fs: float = FS_DEFAULT, *, corrected: bool = False) -> float:
    """Fundamental frequency by autocovariance peak picking (docs/model.md M1).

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
        estimator returns ~500 Hz instead of NaN (docs/model.md M2 caveat); use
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
    acc = 0.0                                  # carried in a register (same additions, same order)
    for i in range(n):
        d = x[i] - m
        xc[i] = d
        acc += d * d
        cs[i + 1] = acc
    return f0_centred_row(xc, cs, scale, fs, lag_lo, lag_hi, nfft, threshold)


@njit(cache=True, nogil=True, error_model="numpy")
def f0_centred_row(xc, cs, scale, fs, lag_lo, lag_hi, nfft, threshold):
    """The rest of :func:`f0_refined_row` from the centred signal ``xc`` = x - mean(x),
    its running energy ``cs`` (``cs[k]`` = sum of ``xc[:k]**2``, ``cs[0]`` = 0) and
    ``scale`` = max |x| (for callers that compute these in loops of their own)."""
    if not f0_searchable(cs, scale, lag_lo, lag_hi):
        return 0.0, 0.0
    spec = np.fft.rfft(xc, nfft)
    pw = np.empty(spec.shape[0])
    for k in range(spec.shape[0]):
        pw[k] = spec[k].real * spec[k].real + spec[k].imag * spec[k].imag
    ac = np.fft.irfft(pw, nfft)               # linear autocorrelation at lags < nfft - n
    return f0_from_autocorrelation(ac, cs, fs, lag_lo, lag_hi, threshold)


@njit(cache=True, nogil=True, error_model="numpy")
def f0_searchable(cs, scale, lag_lo, lag_hi):
    """Whether :func:`f0_centred_row` searches the lags at all: False (f0 and strength 0)
    when the lag range is too short or the signal constant (``cs``, ``scale`` as there)."""
    n = cs.shape[0] - 1
    etot = cs[n]
    return lag_hi - lag_lo >= 2 and not (etot <= 0.0 or etot <= (1e-12 * scale) ** 2 * n)


@njit(cache=True, nogil=True, error_model="numpy")
def f0_from_autocorrelation(ac, cs, fs, lag_lo, lag_hi, threshold):
    """f0 and strength from the linear autocorrelation ``ac`` (lags 0 .. ``lag_hi + 1`` at
    least) of a centred signal with running energy ``cs`` (:func:`f0_centred_row` after
    its transforms; the signal :func:`f0_searchable`)."""
    n = cs.shape[0] - 1
    etot = cs[n]
    nl = lag_hi - lag_lo + 3                   # lags lag_lo - 1 .. lag_hi + 1
    l0 = lag_lo - 1
    # r[j] = ac[lag] / sqrt(cs[n - lag] * (etot - cs[lag])) at lag = l0 + j, read through
    # slices with non-negative indices and the quotient selected, so that the loop runs in
    # vector registers (the same IEEE operations per lag as element by element)
    head = cs[l0:l0 + nl]
    tail = cs[n - l0 - nl + 1:n - l0 + 1]      # tail[nl - 1 - j] = cs[n - l0 - j]
    acl = ac[l0:l0 + nl]
    r = np.empty(nl)
    for j in range(nl):
        den = math.sqrt(max(tail[nl - 1 - j], 0.0) * max(etot - head[j], 0.0))
        q = acl[j] / den
        r[j] = q if den > 1e-300 else 0.0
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
